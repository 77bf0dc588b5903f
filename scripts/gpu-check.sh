#!/usr/bin/env bash
# The device check (BENCHMARKS.md, "GPU engine"): builds, lists the adapters, compares the GPU
# engine with the CPU reference on 4096 trials of the default experiment, times both engines
# over batch sizes, and writes the figures as one markdown table.
#
#   scripts/gpu-check.sh            # writes gpu-check/ here
#   OUT=/somewhere scripts/gpu-check.sh
#
# GPU_MEMORY (MiB, default 16384) is the chunk budget of the GPU runs; TRIALS overrides the
# batch sizes. Exit code: the GPU tests' when one fails, else validate's (1 when an agreement
# check fails), else 0.
set -uo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-.}/gpu-check"
mkdir -p "$out"
trials="${TRIALS:-1,16,256,4096,65536,262144}"
memory="${GPU_MEMORY:-16384}"

cargo build --release --locked 2>&1 | tail -n 3 || exit 1
bin=target/release/swarmplc

"$bin" adapters | tee "$out/adapters.txt"
# The GPU tests on this adapter, each printing the adapter and its contract (bytes where the
# adapter computes on the CPU, validate's tolerances on a hardware GPU); CI=true: none skips.
CI=true cargo test --release --locked --test gpu --test engine -- gpu 2>&1 | tee "$out/tests.txt"
tested=${PIPESTATUS[0]}
"$bin" validate --trials 4096 --gpu-memory "$memory" | tee "$out/validate.txt"
valid=${PIPESTATUS[0]}
"$bin" bench --backend both --trials "$trials" --repeat 3 --gpu-memory "$memory" | tee "$out/bench.txt"

# One row per batch size: each engine's robot-steps/s, the GPU's kernel time, and the ratio
# of the GPU to the SIMD CPU engine (above 1: the GPU is faster).
{
    echo "Device: $(grep -m1 '^GPU ' "$out/bench.txt" | sed 's/^GPU //')"
    echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //') ($(nproc) threads)"
    echo "validate --trials 4096: $(grep -c '^PASS' "$out/validate.txt") checks passed, $(grep -c '^FAIL' "$out/validate.txt") failed"
    echo "GPU tests: $(grep -h '^test result' "$out/tests.txt" | tr '\n' ' ')"
    echo
    echo "| trials | simd (robot-steps/s) | reference | gpu | gpu kernel_s | gpu / simd |"
    echo "|---:|---:|---:|---:|---:|---:|"
    awk '$1 ~ /^[0-9]+$/ && NF >= 9 {
            rate[$1, $2] = $5; if ($2 == "gpu") kernel[$1] = $9
            if (!($1 in seen)) { seen[$1] = 1; order[++n] = $1 }
         }
         END {
            for (k = 1; k <= n; k++) {
                t = order[k]; s = rate[t, "simd"]; g = rate[t, "gpu"]
                printf "| %s | %s | %s | %s | %s | %.2f |\n", t, s, rate[t, "reference"], g, kernel[t], (s > 0 ? g / s : 0)
            }
         }' "$out/bench.txt"
} > "$out/gpu-check.md"
cat "$out/gpu-check.md"
[ "$tested" -ne 0 ] && exit "$tested"
exit "$valid"
