//! The instruction sets the hot loops are compiled for, chosen at run time: `simd_fn!` compiles
//! a function once per set (through `multiversion`) and calls the best the CPU has, so one
//! binary is fast on every x86-64 machine without build flags. Everything such a function
//! calls must be `#[inline(always)]` to be compiled for the same set.
//!
//! Every set is another copy of each lane step (8 schemes × 2 precisions), so only sets that
//! pay are compiled: AVX-512 and AVX2 (the machines the benchmarks ran on have one or the
//! other) and the baseline. SSE4.1 added only blends to SSE2, and AArch64's NEON is its
//! baseline already, so those copies were build time for nothing.

/// Applies `#[multiversion]` with the sets, best first; the fallback is the build's baseline
/// (SSE2 on x86-64, NEON on AArch64).
macro_rules! simd_fn {
    ($item:item) => {
        #[multiversion::multiversion(targets("x86_64+avx512f+avx512bw+avx512dq+avx512vl", "x86_64+avx2+fma"))]
        $item
    };
}

pub(crate) use simd_fn;

simd_fn! {
    /// The instruction set `simd_fn!` picks on this machine.
    pub fn instruction_set() -> &'static str {
        multiversion::target::match_target! {
            "x86_64+avx512f+avx512bw+avx512dq+avx512vl" => "avx512",
            "x86_64+avx2+fma" => "avx2",
            _ => "baseline",
        }
    }
}
