//! The SIMD engine: the reference engine's trials, W at a time in the lanes of vector
//! registers (16 in f32, 8 in f64), bit for bit the same results. Blocks run in
//! parallel, each worker with its own reused buffers (`block::Scratch`).
//!
//! A chunk whose length is not a multiple of W ends in a partial block: its spare lanes run
//! the chunk's last trial again and their results are dropped.

mod block;
pub mod num;
mod split;

use crate::engine::{check_stop, TRIALS_DONE};
use crate::error::InputError;
use crate::model::outcome::{CellRun, TrialResult};
use crate::model::params::Consts;
use crate::model::plan::{Cell, Plan};
use crate::model::real::{Precision, Real};
use crate::model::scheme::with_memory;
use block::{lossy_block, plain, Scratch};
use num::Lanes;
use rayon::prelude::*;
use split::Split;
use std::ops::Range;
use std::sync::atomic::Ordering;

/// Trials per block in f32 and in f64. Sixteen f32 lanes are two AVX2 vectors (one of
/// AVX-512) per operation: the second vector's independent work fills the first's latency,
/// and the per-link bookkeeping is shared by twice the trials (1.17–1.19× eight lanes on AVX2;
/// 32 lanes spilled registers and were slower, BENCHMARKS.md).
pub const LANES_F32: usize = 16;
pub const LANES_F64: usize = 8;
/// Lanes a filter's memory works in: a block keeps its filters' memories in parts this wide
/// (`split::Split`). A filter's memory (up to 9 floats a link) at 16 lanes spilled: ekf ran
/// 3.5× slower than at 8.
pub const FILTER_LANES: usize = 8;

/// Runs trials `range` of the plan, results in trial order (`reference::run_chunk`'s).
pub fn run_chunk(plan: &Plan, precision: Precision, range: Range<u64>) -> anyhow::Result<Vec<TrialResult>> {
    match precision {
        Precision::F32 => go::<f32, LANES_F32, FILTER_LANES, { LANES_F32 / FILTER_LANES }>(plan, range),
        Precision::F64 => go::<f64, LANES_F64, FILTER_LANES, { LANES_F64 / FILTER_LANES }>(plan, range),
    }
}

/// Blocks of W trials whose filters' memories work in P parts of H lanes.
fn go<R: Real, const W: usize, const H: usize, const P: usize>(
    plan: &Plan,
    range: Range<u64>,
) -> anyhow::Result<Vec<TrialResult>> {
    const { assert!(W == H * P) };
    let consts = plan.consts::<R>();
    let blocks: Vec<u64> = range.clone().step_by(W).collect();
    let done: Vec<Vec<TrialResult>> = blocks
        .into_par_iter()
        .map_init(Scratch::<R, W>::default, |scratch, first| {
            check_stop()?;
            let valid = (range.end - first).min(W as u64) as usize;
            let trials = std::array::from_fn(|l| (first + l.min(valid - 1) as u64) as u32);
            let out = run_block::<R, W, H, P>(plan, &consts, first, trials, valid, scratch)?;
            TRIALS_DONE.fetch_add(valid as u64, Ordering::Relaxed);
            Ok(out)
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// Every cell of the block of trials `first..` (`trials`, padded), in plan order; the first
/// `valid` lanes' results.
fn run_block<R: Real, const W: usize, const H: usize, const P: usize>(
    plan: &Plan,
    consts: &[Consts<R>],
    first: u64,
    trials: [u32; W],
    valid: usize,
    scratch: &mut Scratch<R, W>,
) -> Result<Vec<TrialResult>, InputError> {
    let mut cells: Vec<Vec<CellRun>> = (0..valid).map(|_| Vec::with_capacity(plan.cells.len())).collect();
    let mut twin_of = None;
    for cell in &plan.cells {
        let k = &consts[cell.point];
        if twin_of != Some(cell.point) {
            block::twin(plan, plan.point(cell), k, trials, scratch).map_err(|e| InputError::new(e.to_string()))?;
            block::share_words(plan, cell.point, trials, scratch);
            twin_of = Some(cell.point);
        }
        for (c, run) in cells.iter_mut().zip(cell_runs::<R, W, H, P>(plan, k, cell, trials, scratch)) {
            c.push(run);
        }
    }
    Ok(cells.into_iter().zip(first..).map(|(cells, trial)| TrialResult { trial, cells }).collect())
}

/// One cell's lossy runs of a block whose twin `scratch` holds.
fn cell_runs<R: Real, const W: usize, const H: usize, const P: usize>(
    plan: &Plan,
    k: &Consts<R>,
    cell: &Cell,
    trials: [u32; W],
    scratch: &mut Scratch<R, W>,
) -> [CellRun; W] {
    if plain(plan.point(cell)) {
        with_memory!(cell.scheme, Lanes<R, W>, filters Split[H, P] Lanes<R, H>, lossy_block::<R, W, true>(plan, k, cell, trials, scratch))
    } else {
        with_memory!(cell.scheme, Lanes<R, W>, filters Split[H, P] Lanes<R, H>, lossy_block::<R, W, false>(plan, k, cell, trials, scratch))
    }
}
