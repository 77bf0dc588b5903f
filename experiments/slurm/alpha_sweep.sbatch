#!/bin/bash
# The alpha sweep as a Slurm job array: one shard per task, then a merge job that runs only
# when every task has succeeded. From the repository root, after `cargo build --release`:
#
#     SHARDS=16 bash experiments/slurm/alpha_sweep.sbatch
#
# submits the array (this file, once per shard) and the dependent merge (this file with the
# argument `merge`), and prints both job ids. EXPERIMENT=... runs another experiment file,
# SWARMPLC=... another binary. A failed task can be rerun alone:
#     sbatch --array=K --export=ALL,SHARDS=16 experiments/slurm/alpha_sweep.sbatch
# and an interrupted one continues where it stopped (its checkpoint is kept; --resume below).
# Results go to results/ under the folder the script is submitted from. Needs bash 4 or later.
#SBATCH --job-name=swarmplc-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=results/slurm-%x-%A_%a.out
set -euo pipefail

if [ "${BASH_VERSINFO[0]}" -lt 4 ]; then
    echo "alpha_sweep.sbatch needs bash 4 or later (this is $BASH_VERSION)" >&2
    exit 2
fi

SHARDS=${SHARDS:-16}
EXPERIMENT=${EXPERIMENT:-experiments/alpha_sweep.toml}
SWARMPLC=${SWARMPLC:-target/release/swarmplc}
NAME=$(basename "$EXPERIMENT" .toml)

if [ "${1:-}" = "merge" ]; then
    shards=()
    for k in $(seq 0 $((SHARDS - 1))); do
        shards+=("results/$NAME.shard-$k-of-$SHARDS")
    done
    exec "$SWARMPLC" merge "${shards[@]}" --out "results/$NAME" --force
fi

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    # Submitted by hand: queue the array, then the merge after all of its tasks succeed. The
    # jobs write their logs into results/, which must exist before they start.
    mkdir -p results
    array=$(sbatch --parsable --array=0-$((SHARDS - 1)) --export=ALL,SHARDS="$SHARDS" "$0")
    merge=$(sbatch --parsable --dependency=afterok:"$array" --job-name=swarmplc-merge --export=ALL,SHARDS="$SHARDS" "$0" merge)
    echo "submitted array job $array ($SHARDS shards of $EXPERIMENT) and merge job $merge (into results/$NAME)"
    exit 0
fi

K=$SLURM_ARRAY_TASK_ID
OUT="results/$NAME.shard-$K-of-$SHARDS"
resume=""
[ -d "results/.$NAME.shard-$K-of-$SHARDS.partial" ] && resume="--resume"
# $resume is empty or one word: unquoted on purpose.
# shellcheck disable=SC2086
"$SWARMPLC" run "$EXPERIMENT" --shard "$K/$SHARDS" --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$OUT" --quiet $resume
