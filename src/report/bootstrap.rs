//! The seeded percentile bootstrap, for many columns at once. The columns of one group of
//! trials (every scheme of one point and α, and their paired differences) are resampled with
//! one set of resample indices, drawn once: the design is paired, so every column sees the same
//! resampled trials, and the draws are not repeated per column. A resample is held as each
//! trial's multiplicity, so a mean is a weighted sum and an interquartile mean one pass over the
//! column's values sorted once, with no sort per resample. `BATCH` resamples are computed side
//! by side in vector lanes, batches in parallel, each resample's sum in a fixed order (trial
//! order for a mean, sorted order for an IQM): an interval depends neither on the threads nor
//! on the instruction set.

use crate::model::rng;
use crate::report::stats::quantile;
use crate::simd::simd_fn;
use rayon::prelude::*;

/// Counter word c3 of the bootstrap's random streams (the engines use 0x01… for placement),
/// to which a stream's kind is added.
pub const BOOTSTRAP_STREAM: u32 = 0x0400_0000;

/// One bootstrap's random stream: counters [id, resample, group, BOOTSTRAP_STREAM + kind].
/// `kind` (< 2²⁴) says what is resampled and `id` which one, so no two index sets that should
/// be independent share a stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stream {
    pub kind: u32,
    pub id: u32,
}

/// A statistic the bootstrap resamples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statistic {
    Mean,
    /// The interquartile mean (`stats::iqm`).
    Iqm,
}

/// One interval to compute: the statistic of a column.
#[derive(Clone, Copy, Debug)]
pub struct Job<'a> {
    pub x: &'a [f64],
    pub statistic: Statistic,
}

/// Resamples side by side: one lane each, a trial's counts in one row of `BATCH` floats.
const BATCH: usize = 32;
type Lanes = [f64; BATCH];

/// A job ready for the resamples: for the IQM, the column's values sorted and the trial each
/// came from; `infinite` when a value is ±inf (a value the resample did not draw must then
/// count nothing, where 0 · inf would be NaN).
enum Prepared<'a> {
    /// Empty, or holding a NaN: no interval.
    Unusable,
    Mean {
        x: &'a [f64],
        infinite: bool,
    },
    Iqm {
        sorted: Vec<f64>,
        trial: Vec<u32>,
        infinite: bool,
    },
}

impl<'a> Prepared<'a> {
    fn of(job: &Job<'a>) -> Self {
        let x = job.x;
        if x.is_empty() || x.iter().any(|v| v.is_nan()) {
            return Prepared::Unusable;
        }
        let infinite = x.iter().any(|v| v.is_infinite());
        match job.statistic {
            Statistic::Mean => Prepared::Mean { x, infinite },
            Statistic::Iqm => {
                let mut trial: Vec<u32> = (0..x.len() as u32).collect();
                trial.sort_by(|&a, &b| x[a as usize].total_cmp(&x[b as usize]));
                Prepared::Iqm { sorted: trial.iter().map(|&t| x[t as usize]).collect(), trial, infinite }
            }
        }
    }

    /// The statistic of each resample of a batch, whose multiplicities are `counts[trial]`.
    fn resampled(&self, counts: &[Lanes]) -> Lanes {
        match *self {
            Prepared::Unusable => [f64::NAN; BATCH],
            Prepared::Mean { x, infinite: false } => mean::<false>(x, counts),
            Prepared::Mean { x, infinite: true } => mean::<true>(x, counts),
            Prepared::Iqm { ref sorted, ref trial, infinite: false } => middle_mean::<false>(sorted, trial, counts),
            Prepared::Iqm { ref sorted, ref trial, infinite: true } => middle_mean::<true>(sorted, trial, counts),
        }
    }
}

/// 95 % percentile-bootstrap intervals of every job, all resampled with the same `resamples`
/// index sets of the Philox stream (key, `stream`): the same inputs give the same intervals.
/// Every job's column has one length (the group's trials). None where a column is empty,
/// holds a NaN, or a bound is not a finite number.
pub fn intervals(jobs: &[Job], resamples: usize, key: [u32; 2], stream: Stream) -> Vec<Option<(f64, f64)>> {
    let n = jobs.first().map_or(0, |j| j.x.len());
    assert!(jobs.iter().all(|j| j.x.len() == n), "the columns of one index set have one length");
    let prepared: Vec<Prepared> = jobs.iter().map(Prepared::of).collect();
    if resamples == 0 || n == 0 || prepared.iter().all(|p| matches!(p, Prepared::Unusable)) {
        return vec![None; jobs.len()];
    }
    // Per batch, per job, the batch's statistics.
    let batches: Vec<Vec<Lanes>> = (0..resamples.div_ceil(BATCH))
        .into_par_iter()
        .map_init(
            || vec![[0.0; BATCH]; n],
            |counts, k| {
                let first = k * BATCH;
                draw(counts, first as u32, key, stream);
                prepared.iter().map(|p| p.resampled(counts)).collect()
            },
        )
        .collect();
    (0..jobs.len())
        .into_par_iter()
        .map(|j| {
            if matches!(prepared[j], Prepared::Unusable) {
                return None;
            }
            let mut values: Vec<f64> = batches.iter().flat_map(|b| b[j]).take(resamples).collect();
            let low = quantile(&mut values, 0.025);
            let high = quantile(&mut values, 0.975);
            (low.is_finite() && high.is_finite()).then_some((low, high))
        })
        .collect()
}

/// 95 % percentile-bootstrap interval of `statistic` of `x` (`intervals` of one job).
pub fn bootstrap(
    x: &[f64],
    statistic: Statistic,
    resamples: usize,
    key: [u32; 2],
    stream: Stream,
) -> Option<(f64, f64)> {
    intervals(&[Job { x, statistic }], resamples, key, stream)[0]
}

/// 95 % percentile-bootstrap interval of the mean of `x`.
pub fn bootstrap_ci(x: &[f64], resamples: usize, key: [u32; 2], stream: Stream) -> Option<(f64, f64)> {
    bootstrap(x, Statistic::Mean, resamples, key, stream)
}

simd_fn! {
    /// The batch of resamples from `first`: `counts[t][r]`, how often resample first + r drew
    /// trial t. Counter [id, b, g, ·] gives the words of resample b's draws 4g..4g+3 (Philox
    /// in vector lanes, one resample per lane); a word scaled to 0..n is the trial drawn (bias
    /// below 2⁻³² · n). Lanes past the last resample are drawn too, and not read.
    fn draw(counts: &mut [Lanes], first: u32, key: [u32; 2], stream: Stream) {
        let n = counts.len();
        counts.fill([0.0; BATCH]);
        let resample = std::array::from_fn(|r| first.wrapping_add(r as u32));
        for g in 0..n.div_ceil(4) {
            let w = rng::philox4x32_10_lanes([[stream.id; BATCH], resample, [g as u32; BATCH], [BOOTSTRAP_STREAM + stream.kind; BATCH]], key);
            for words in w.iter().take(n - 4 * g) {
                for (r, &word) in words.iter().enumerate() {
                    counts[((word as u64 * n as u64) >> 32) as usize][r] += 1.0;
                }
            }
        }
    }
}

/// `acc += c · v` in every lane; with GUARD nothing where c is 0 (v may be ±inf).
#[inline(always)]
fn accumulate<const GUARD: bool>(acc: &mut Lanes, c: &Lanes, v: f64) {
    for l in 0..BATCH {
        let t = c[l] * v;
        acc[l] += if GUARD && c[l] == 0.0 { 0.0 } else { t };
    }
}

simd_fn! {
    /// Each resample's mean of x: Σ counts · x in trial order, over n.
    fn mean<const GUARD: bool>(x: &[f64], counts: &[Lanes]) -> Lanes {
        let mut acc = [0.0; BATCH];
        for (&v, c) in x.iter().zip(counts) {
            accumulate::<GUARD>(&mut acc, c, v);
        }
        acc.map(|a| a / x.len() as f64)
    }
}

// Plain loops: a closure or an iterator adaptor is not always inlined into a multiversioned
// function.

/// Whether every lane of `x` is at most `bound`.
#[inline(always)]
fn all_at_most(x: &Lanes, bound: f64) -> bool {
    let mut all = true;
    for &v in x {
        all &= v <= bound;
    }
    all
}

/// Whether every lane of `x` is at least `bound`.
#[inline(always)]
fn all_at_least(x: &Lanes, bound: f64) -> bool {
    let mut all = true;
    for &v in x {
        all &= v >= bound;
    }
    all
}

/// `below + c`, per lane.
#[inline(always)]
fn ends(below: &Lanes, c: &Lanes) -> Lanes {
    let mut end = [0.0; BATCH];
    for l in 0..BATCH {
        end[l] = below[l] + c[l];
    }
    end
}

/// Value `v`'s copies `c` after `below` copies of smaller values: the share of them in
/// [low, high) added to `acc`, `below` moved past them.
#[inline(always)]
fn take_between<const GUARD: bool>(acc: &mut Lanes, below: &mut Lanes, c: &Lanes, v: f64, low: f64, high: f64) {
    let mut k = [0.0; BATCH];
    for l in 0..BATCH {
        let end = below[l] + c[l];
        let span = if end < high { end } else { high } - if below[l] > low { below[l] } else { low };
        k[l] = if span > 0.0 { span } else { 0.0 };
        below[l] = end;
    }
    accumulate::<GUARD>(acc, &k, v);
}

/// Values j.. of a column (`sorted`, the trial of each, the batch's counts) through
/// `take_between` while some lane has fewer than `cut` copies below: where the lanes cross a
/// cut. Returns the first value left.
#[inline(always)]
fn cross<const GUARD: bool>(
    acc: &mut Lanes,
    below: &mut Lanes,
    (sorted, trial, counts): (&[f64], &[u32], &[Lanes]),
    mut j: usize,
    cut: f64,
    (low, high): (f64, f64),
) -> usize {
    while j < sorted.len() && !all_at_least(below, cut) {
        take_between::<GUARD>(acc, below, &counts[trial[j] as usize], sorted[j], low, high);
        j += 1;
    }
    j
}

simd_fn! {
    /// Each resample's interquartile mean: the mean of its values after cutting ⌊n/4⌋ from
    /// each end, `sorted` being the column's values in order and `trial` the trial of each.
    /// In sorted order, a value's copies that fall between the cuts are summed (`take_between`).
    /// Where no lane is near a cut the share is known: none below the lower cut, all of them
    /// between the cuts (counts are whole numbers, so (below + c) − below is c exactly); those
    /// stretches skip the clamps. The pass stops once every resample has passed the upper cut.
    fn middle_mean<const GUARD: bool>(sorted: &[f64], trial: &[u32], counts: &[Lanes]) -> Lanes {
        let n = sorted.len();
        let (low, high) = ((n / 4) as f64, (n - n / 4) as f64);
        let (mut below, mut acc) = ([0.0; BATCH], [0.0; BATCH]);
        let mut j = 0;
        // Below the lower cut: only the count below moves.
        while j < n {
            let end = ends(&below, &counts[trial[j] as usize]);
            if !all_at_most(&end, low) {
                break;
            }
            below = end;
            j += 1;
        }
        j = cross::<GUARD>(&mut acc, &mut below, (sorted, trial, counts), j, low, (low, high));
        // Between the cuts in every lane: every copy counts.
        while j < n {
            let c = &counts[trial[j] as usize];
            let end = ends(&below, c);
            if !all_at_most(&end, high) {
                break;
            }
            accumulate::<GUARD>(&mut acc, c, sorted[j]);
            below = end;
            j += 1;
        }
        cross::<GUARD>(&mut acc, &mut below, (sorted, trial, counts), j, high, (low, high));
        acc.map(|a| a / (high - low))
    }
}
