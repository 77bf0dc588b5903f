//! The seeded percentile bootstrap, for many columns at once. The columns of one group of
//! trials (every scheme of one point and α, and their paired differences) are resampled with
//! one set of resample indices, drawn once: the design is paired, so every column sees the same
//! resampled trials, and the draws are not repeated per column. A resample is held as each
//! trial's multiplicity, so a mean is a weighted sum and an interquartile mean one pass over the
//! column's values sorted once, with no sort per resample; means are taken several columns per
//! pass over the counts (`MeanTile`). `BATCH` resamples are computed side by side in vector
//! lanes, batches in parallel, each resample's sum in a fixed order (trial order for a mean,
//! sorted order for an IQM): an interval depends neither on the threads nor on the
//! instruction set.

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

/// Resamples side by side: one lane each, a trial's counts in one row of `BATCH` integers.
const BATCH: usize = 32;
type Lanes = [f64; BATCH];
/// How often each resample of a batch drew one trial. Counts are whole numbers below 2³¹ (a
/// column's length), so the IQM's counting is exact in integers, whose adds and compares are
/// cheaper than the floats'.
type Counts = [i32; BATCH];

/// A job ready for the resamples: for the IQM, the column's values sorted and the trial each
/// came from; `infinite` when a value is ±inf (a value the resample did not draw must then
/// count nothing, where 0 · inf would be NaN). Means are resampled in `MeanTile`s.
enum Prepared {
    /// Empty, or holding a NaN: no interval.
    Unusable,
    Mean {
        infinite: bool,
    },
    Iqm {
        sorted: Vec<f64>,
        trial: Vec<u32>,
        infinite: bool,
    },
}

impl Prepared {
    fn of(job: &Job) -> Self {
        let x = job.x;
        if x.is_empty() || x.iter().any(|v| v.is_nan()) {
            return Prepared::Unusable;
        }
        let infinite = x.iter().any(|v| v.is_infinite());
        match job.statistic {
            Statistic::Mean => Prepared::Mean { infinite },
            Statistic::Iqm => {
                let mut trial: Vec<u32> = (0..x.len() as u32).collect();
                trial.sort_by(|&a, &b| x[a as usize].total_cmp(&x[b as usize]));
                Prepared::Iqm { sorted: trial.iter().map(|&t| x[t as usize]).collect(), trial, infinite }
            }
        }
    }

    /// The IQM of each resample of a batch, whose multiplicities are `counts[trial]`.
    fn resampled_iqm(&self, counts: &[Counts]) -> Option<Lanes> {
        match *self {
            Prepared::Iqm { ref sorted, ref trial, infinite: false } => {
                Some(middle_mean::<false>(sorted, trial, counts))
            }
            Prepared::Iqm { ref sorted, ref trial, infinite: true } => Some(middle_mean::<true>(sorted, trial, counts)),
            _ => None,
        }
    }
}

/// Mean jobs resampled together: one pass over a batch's counts serves `TILE` columns (or one),
/// held side by side, a row per trial. Each resample's sum stays in trial order.
const TILE: usize = 6;

struct MeanTile<const J: usize> {
    /// The jobs whose columns these are.
    jobs: Vec<usize>,
    rows: Vec<[f64; J]>,
    infinite: bool,
}

impl<const J: usize> MeanTile<J> {
    fn of(jobs: &[Job], which: &[usize], infinite: bool) -> Self {
        let n = jobs.first().map_or(0, |j| j.x.len());
        let rows = (0..n).map(|t| std::array::from_fn(|k| jobs[which[k]].x[t])).collect();
        MeanTile { jobs: which.to_vec(), rows, infinite }
    }

    /// Each job's mean per resample of a batch, stored in `out[job]`.
    fn resample_into<const PART: usize>(&self, counts: &[Counts], out: &mut [Lanes]) {
        let means = match self.infinite {
            false => means::<false, J, PART>(&self.rows, counts),
            true => means::<true, J, PART>(&self.rows, counts),
        };
        for (&j, m) in self.jobs.iter().zip(means) {
            out[j] = m;
        }
    }
}

/// The mean jobs in tiles of `TILE` alike in `infinite`; the rest, fewer than a tile, one each.
fn tiles(jobs: &[Job], prepared: &[Prepared]) -> (Vec<MeanTile<TILE>>, Vec<MeanTile<1>>) {
    let (mut full, mut single) = (Vec::new(), Vec::new());
    for guard in [false, true] {
        let which: Vec<usize> = (0..jobs.len())
            .filter(|&j| matches!(prepared[j], Prepared::Mean { infinite } if infinite == guard))
            .collect();
        let mut chunks = which.chunks_exact(TILE);
        full.extend(chunks.by_ref().map(|c| MeanTile::of(jobs, c, guard)));
        single.extend(chunks.remainder().iter().map(|&j| MeanTile::of(jobs, &[j], guard)));
    }
    (full, single)
}

/// 95 % percentile-bootstrap intervals of every job, all resampled with the same `resamples`
/// index sets of the Philox stream (key, `stream`): the same inputs give the same intervals.
/// Every job's column has one length (the group's trials). None where a column is empty,
/// holds a NaN, or a bound is not a finite number.
pub fn intervals(jobs: &[Job], resamples: usize, key: [u32; 2], stream: Stream) -> Vec<Option<(f64, f64)>> {
    let n = jobs.first().map_or(0, |j| j.x.len());
    assert!(jobs.iter().all(|j| j.x.len() == n), "the columns of one index set have one length");
    assert!(i32::try_from(n).is_ok(), "a column's counts fit an i32");
    let prepared: Vec<Prepared> = jobs.iter().map(Prepared::of).collect();
    if resamples == 0 || n == 0 || prepared.iter().all(|p| matches!(p, Prepared::Unusable)) {
        return vec![None; jobs.len()];
    }
    let (full, single) = tiles(jobs, &prepared);
    // Per batch, per job, the batch's statistics.
    let batches: Vec<Vec<Lanes>> = (0..resamples.div_ceil(BATCH))
        .into_par_iter()
        .map_init(
            || vec![[0; BATCH]; n],
            |counts, k| {
                let first = k * BATCH;
                draw(counts, first as u32, key, stream);
                let mut out = vec![[f64::NAN; BATCH]; jobs.len()];
                for (o, p) in out.iter_mut().zip(&prepared) {
                    if let Some(iqm) = p.resampled_iqm(counts) {
                        *o = iqm;
                    }
                }
                full.iter().for_each(|t| t.resample_into::<MEAN_PART>(counts, &mut out));
                single.iter().for_each(|t| t.resample_into::<BATCH>(counts, &mut out));
                out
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
    fn draw(counts: &mut [Counts], first: u32, key: [u32; 2], stream: Stream) {
        let n = counts.len();
        counts.fill([0; BATCH]);
        let resample = std::array::from_fn(|r| first.wrapping_add(r as u32));
        for g in 0..n.div_ceil(4) {
            let w = rng::philox4x32_10_lanes([[stream.id; BATCH], resample, [g as u32; BATCH], [BOOTSTRAP_STREAM + stream.kind; BATCH]], key);
            for words in w.iter().take(n - 4 * g) {
                for (r, &word) in words.iter().enumerate() {
                    counts[((word as u64 * n as u64) >> 32) as usize][r] += 1;
                }
            }
        }
    }
}

// Plain loops: a closure or an iterator adaptor is not always inlined into a multiversioned
// function.

/// Counts as floats (exact).
#[inline(always)]
fn floats<const W: usize>(c: &[i32; W]) -> [f64; W] {
    let mut f = [0.0; W];
    for l in 0..W {
        f[l] = c[l] as f64;
    }
    f
}

/// `acc += c · v` in every lane; with GUARD nothing where c is 0 (v may be ±inf).
#[inline(always)]
fn accumulate<const GUARD: bool, const W: usize>(acc: &mut [f64; W], c: &[f64; W], v: f64) {
    for l in 0..W {
        let t = c[l] * v;
        acc[l] += if GUARD && c[l] == 0.0 { 0.0 } else { t };
    }
}

/// Lanes of a full tile's pass at a time: its `TILE` sums of 8 lanes fill AVX2's registers.
const MEAN_PART: usize = 8;

simd_fn! {
    /// Each resample's mean of each of J columns (`rows[trial]`): Σ counts · x in trial
    /// order, over n, in passes over PART lanes of the batch.
    fn means<const GUARD: bool, const J: usize, const PART: usize>(rows: &[[f64; J]], counts: &[Counts]) -> [Lanes; J] {
        let mut out = [[0.0; BATCH]; J];
        for part in 0..BATCH / PART {
            let mut acc = [[0.0; PART]; J];
            for (x, c) in rows.iter().zip(counts) {
                let c = floats(part_of::<PART>(c, part));
                for k in 0..J {
                    accumulate::<GUARD, PART>(&mut acc[k], &c, x[k]);
                }
            }
            for k in 0..J {
                for l in 0..PART {
                    out[k][part * PART + l] = acc[k][l] / rows.len() as f64;
                }
            }
        }
        out
    }
}

/// Lanes `part·W..(part+1)·W` of a batch's row.
#[inline(always)]
fn part_of<const W: usize>(row: &Counts, part: usize) -> &[i32; W] {
    row[part * W..(part + 1) * W].try_into().expect("a part lies within the batch")
}

/// Whether every lane of `x` is at most `bound`.
#[inline(always)]
fn all_at_most<const W: usize>(x: &[i32; W], bound: i32) -> bool {
    let mut all = true;
    for &v in x {
        all &= v <= bound;
    }
    all
}

/// Whether every lane of `x` is at least `bound`.
#[inline(always)]
fn all_at_least<const W: usize>(x: &[i32; W], bound: i32) -> bool {
    let mut all = true;
    for &v in x {
        all &= v >= bound;
    }
    all
}

/// `below + c`, per lane.
#[inline(always)]
fn ends<const W: usize>(below: &[i32; W], c: &[i32; W]) -> [i32; W] {
    let mut end = [0; W];
    for l in 0..W {
        end[l] = below[l] + c[l];
    }
    end
}

/// `end − c`, per lane.
#[inline(always)]
fn starts<const W: usize>(end: &[i32; W], c: &[i32; W]) -> [i32; W] {
    let mut below = [0; W];
    for l in 0..W {
        below[l] = end[l] - c[l];
    }
    below
}

/// Value `v`'s copies `c` after `below` copies of smaller values: the share of them in
/// [low, high) added to `acc`, `below` moved past them.
#[inline(always)]
fn take_between<const GUARD: bool, const W: usize>(
    acc: &mut [f64; W],
    below: &mut [i32; W],
    c: &[i32; W],
    v: f64,
    (low, high): (i32, i32),
) {
    let end = ends(below, c);
    let mut k = [0; W];
    for l in 0..W {
        let span = if end[l] < high { end[l] } else { high } - if below[l] > low { below[l] } else { low };
        k[l] = if span > 0 { span } else { 0 };
    }
    *below = end;
    accumulate::<GUARD, W>(acc, &floats(&k), v);
}

/// The IQM pass over one part of a batch's lanes: the column (`sorted`, the trial of each),
/// the batch's counts and which part of their lanes.
type Part<'a> = (&'a [f64], &'a [u32], &'a [Counts], usize);

/// The copies of value j of the column in the part's lanes.
#[inline(always)]
fn copies<const W: usize>((_, trial, counts, part): Part<'_>, j: usize) -> &[i32; W] {
    part_of(&counts[trial[j] as usize], part)
}

/// Values j.. of a column through `take_between` while some lane has fewer than `cut` copies
/// below: where the lanes cross a cut. Returns the first value left.
#[inline(always)]
fn cross<const GUARD: bool, const W: usize>(
    acc: &mut [f64; W],
    below: &mut [i32; W],
    column: Part,
    mut j: usize,
    cut: i32,
    cuts: (i32, i32),
) -> usize {
    while j < column.0.len() && !all_at_least(below, cut) {
        take_between::<GUARD, W>(acc, below, copies(column, j), column.0[j], cuts);
        j += 1;
    }
    j
}

/// Copies counted value by value, from the smallest value up (UP) or from the largest down,
/// while every lane's count stays at most `cut`. Returns the count and the values passed.
/// Counts are not negative, so four values are tested at once (the count after the fourth is
/// each lane's largest), then one at a time.
#[inline(always)]
fn count<const UP: bool, const W: usize>(column: Part, cut: i32) -> ([i32; W], usize) {
    let n = column.0.len();
    let (mut total, mut passed) = ([0; W], 0);
    for step in [4, 1] {
        while passed + step <= n {
            let mut next = total;
            for i in passed..passed + step {
                next = ends(&next, copies(column, if UP { i } else { n - 1 - i }));
            }
            if !all_at_most(&next, cut) {
                break;
            }
            (total, passed) = (next, passed + step);
        }
    }
    (total, passed)
}

/// `acc` plus every copy of values `from..to` of a column, in order.
#[inline(always)]
fn sum_all<const GUARD: bool, const W: usize>(mut acc: [f64; W], column: Part, (from, to): (usize, usize)) -> [f64; W] {
    for j in from..to {
        accumulate::<GUARD, W>(&mut acc, &floats(copies(column, j)), column.0[j]);
    }
    acc
}

/// Each resample's sum of its values between the cuts (`middle_mean`), for the W lanes of one
/// part of the batch. Where every lane is between the cuts every copy counts: that stretch is
/// found by counting alone (the values above the upper cut counted from the top, n − high of
/// them per lane at most, the fewest), then summed with no test per value.
#[inline(always)]
fn middle_sum<const GUARD: bool, const W: usize>(column: Part, (low, high): (i32, i32)) -> [f64; W] {
    let n = column.0.len();
    let (mut below, j) = count::<true, W>(column, low);
    let mut low_side = [0.0; W];
    let from = cross::<GUARD, W>(&mut low_side, &mut below, column, j, low, (low, high));
    // Every resample draws n copies: the count above a value gives the count below it.
    let (above, top) = count::<false, W>(column, n as i32 - high);
    let (mut to, mut past) = (n - top, starts(&[n as i32; W], &above));
    // Back down to the last value below which every lane is at most at the upper cut.
    while to > from && !all_at_most(&past, high) {
        to -= 1;
        past = starts(&past, copies(column, to));
    }
    let mut acc = sum_all::<GUARD, W>(low_side, column, (from, to));
    cross::<GUARD, W>(&mut acc, &mut past, column, to, high, (low, high));
    acc
}

/// Lanes of the IQM's pass at a time: its count below and a row's counts (i32) and its sum
/// (f64) in 16 lanes fit AVX2's registers; 8 and 32 lanes measured slower.
const PART: usize = 16;

simd_fn! {
    /// Each resample's interquartile mean: the mean of its values after cutting ⌊n/4⌋ from
    /// each end, `sorted` being the column's values in order and `trial` the trial of each.
    /// In sorted order, a value's copies that fall between the cuts are summed (`take_between`).
    /// Where no lane is near a cut the share is known: none below the lower cut, all of them
    /// between the cuts (counts are whole numbers, so (below + c) − below is c exactly); those
    /// stretches skip the clamps. The pass stops once every resample has passed the upper cut.
    /// Lanes are independent, so the batch is passed over in parts of `PART` lanes.
    fn middle_mean<const GUARD: bool>(sorted: &[f64], trial: &[u32], counts: &[Counts]) -> Lanes {
        let n = sorted.len() as i32;
        let (low, high) = (n / 4, n - n / 4);
        let mut iqm = [0.0; BATCH];
        for part in 0..BATCH / PART {
            let sum = middle_sum::<GUARD, PART>((sorted, trial, counts, part), (low, high));
            for l in 0..PART {
                iqm[part * PART + l] = sum[l] / (high - low) as f64;
            }
        }
        iqm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each resample's mean from its definition: Σ c · x over the trials drawn, in trial order.
    fn direct(x: &[f64], counts: &[Counts], lane: usize) -> f64 {
        let mut sum = 0.0;
        for (&v, c) in x.iter().zip(counts) {
            if c[lane] > 0 {
                sum += c[lane] as f64 * v;
            }
        }
        sum / x.len() as f64
    }

    /// Each resample's IQM with no stretch skipped: every value through `take_between`.
    fn every_value_between(sorted: &[f64], trial: &[u32], counts: &[Counts]) -> Lanes {
        let n = sorted.len() as i32;
        let cuts = (n / 4, n - n / 4);
        let (mut acc, mut below) = ([0.0; BATCH], [0; BATCH]);
        for (&v, &t) in sorted.iter().zip(trial) {
            take_between::<true, BATCH>(&mut acc, &mut below, &counts[t as usize], v, cuts);
        }
        acc.map(|s| s / (cuts.1 - cuts.0) as f64)
    }

    #[test]
    fn the_iqm_pass_equals_every_value_through_the_cuts_bit_for_bit() {
        for n in [1, 2, 3, 4, 5, 6, 7, 8, 9, 13, 37, 64, 101, 1000] {
            // Ties, negative values and (where n allows) ±inf at the ends.
            let x: Vec<f64> = (0..n)
                .map(|t| match t {
                    0 if n > 8 => f64::NEG_INFINITY,
                    1 if n > 8 => f64::INFINITY,
                    _ => ((t * 7919) % 23) as f64 / 3.0 - 2.5,
                })
                .collect();
            let Prepared::Iqm { sorted, trial, infinite } = Prepared::of(&Job { x: &x, statistic: Statistic::Iqm })
            else {
                panic!("an IQM job of finite length is prepared");
            };
            let mut counts = vec![[0; BATCH]; n];
            for first in [0, BATCH as u32, 7 * BATCH as u32] {
                draw(&mut counts, first, [9, 4], Stream { kind: 2, id: n as u32 });
                let want = every_value_between(&sorted, &trial, &counts);
                let got = match infinite {
                    true => middle_mean::<true>(&sorted, &trial, &counts),
                    false => middle_mean::<false>(&sorted, &trial, &counts),
                };
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "n {n}, batch from {first}");
            }
        }
    }

    #[test]
    fn a_tile_of_means_equals_each_mean_from_its_definition() {
        let n = 37;
        let mut counts = vec![[0; BATCH]; n];
        draw(&mut counts, 0, [5, 6], Stream { kind: 1, id: 2 });
        // Columns with ±inf, where a resample that did not draw it must count nothing.
        let cols: Vec<Vec<f64>> = (0..TILE)
            .map(|k| {
                (0..n).map(|t| if t == 3 * k { f64::INFINITY } else { (t * (k + 2)) as f64 / 7.0 - 2.0 }).collect()
            })
            .collect();
        let tile = MeanTile::<TILE>::of(
            &cols.iter().map(|x| Job { x, statistic: Statistic::Mean }).collect::<Vec<_>>(),
            &[0, 1, 2, 3, 4, 5],
            true,
        );
        let mut out = vec![[0.0; BATCH]; TILE];
        tile.resample_into::<MEAN_PART>(&counts, &mut out);
        let mut finite = 0;
        for (x, got) in cols.iter().zip(&out) {
            for (lane, &g) in got.iter().enumerate() {
                assert_eq!(g.to_bits(), direct(x, &counts, lane).to_bits(), "lane {lane}");
                finite += usize::from(g.is_finite());
            }
        }
        assert!(finite > 0 && finite < TILE * BATCH, "both kinds of resample: {finite}");
    }
}
