//! Summaries and paired comparisons of per-trial values: median, interquartile mean, seeded
//! percentile bootstrap, the Wilcoxon signed-rank test (normal approximation with tie
//! correction, no continuity correction: scipy's `wilcoxon(d, method="approx")`) and Holm's
//! adjustment. Checked against scipy and statsmodels fixtures (tests/data/stats_fixtures.json).
//!
//! Every function terminates on any input. A statistic is None when its input is empty,
//! holds a NaN, or when the result is not a finite number, so a table never receives one.

use crate::model::rng;
use crate::simd::simd_fn;
use rayon::prelude::*;

/// Counter word c3 of the bootstrap's random stream (the engines use 0x01… for placement).
pub const BOOTSTRAP_STREAM: u32 = 0x0400_0000;

/// `x` when it is a finite number.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The input, when it is not empty and holds no NaN.
fn usable(x: &[f64]) -> Option<&[f64]> {
    (!x.is_empty() && !x.iter().any(|v| v.is_nan())).then_some(x)
}

pub fn mean(x: &[f64]) -> Option<f64> {
    let x = usable(x)?;
    finite(x.iter().sum::<f64>() / x.len() as f64)
}

/// Sample standard deviation (n − 1).
pub fn sd(x: &[f64]) -> Option<f64> {
    let m = mean(x)?;
    if x.len() < 2 {
        return None;
    }
    finite((x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64).sqrt())
}

fn sorted(x: &[f64]) -> Vec<f64> {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

/// The q-quantile of sorted values by linear interpolation (numpy's default); `v` not empty.
fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    if lo + 1 < v.len() && frac > 0.0 {
        v[lo] + frac * (v[lo + 1] - v[lo])
    } else {
        v[lo]
    }
}

pub fn median(x: &[f64]) -> Option<f64> {
    finite(quantile_sorted(&sorted(usable(x)?), 0.5))
}

/// Interquartile mean: the mean after cutting ⌊n/4⌋ values from each end (scipy's
/// `trim_mean(x, 0.25)`).
pub fn iqm(x: &[f64]) -> Option<f64> {
    let v = sorted(usable(x)?);
    let cut = v.len() / 4;
    mean(&v[cut..v.len() - cut])
}

/// Two-sided p of the Wilcoxon signed-rank test on paired differences `d`; exact zeros are
/// dropped. None when every difference is zero or one is NaN.
pub fn wilcoxon_p(d: &[f64]) -> Option<f64> {
    let d = usable(d)?;
    let mut a: Vec<(f64, bool)> = d.iter().filter(|&&x| x != 0.0).map(|&x| (x.abs(), x > 0.0)).collect();
    let n = a.len();
    if n == 0 {
        return None;
    }
    a.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut r_plus, mut ties) = (0.0, 0.0);
    let mut i = 0;
    while i < n {
        // The run of values equal to a[i] (≥ 1 long, so the scan always advances).
        let j = (i + 1..n).find(|&j| a[j].0 != a[i].0).unwrap_or(n);
        let rank = (i + j + 1) as f64 / 2.0; // average of ranks i+1 ..= j
        r_plus += rank * a[i..j].iter().filter(|x| x.1).count() as f64;
        let t = (j - i) as f64;
        ties += t * t * t - t;
        i = j;
    }
    let nf = n as f64;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    if var <= 0.0 {
        return Some(1.0);
    }
    let z = (r_plus - nf * (nf + 1.0) / 4.0) / var.sqrt();
    finite(libm::erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0))
}

/// Holm's step-down adjustment of a family of p-values (statsmodels' `multipletests(p,
/// method="holm")`), in the input's order. A value outside [0, 1] (NaN included) counts as 1.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let p: Vec<f64> = p.iter().map(|&v| if (0.0..=1.0).contains(&v) { v } else { 1.0 }).collect();
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![0.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// The mean of the middle half of `v` (the values after cutting ⌊n/4⌋ from each end), found
/// by selection rather than sorting; `v` is reordered.
fn middle_mean(v: &mut [f64]) -> f64 {
    let (n, cut) = (v.len(), v.len() / 4);
    if cut > 0 {
        v.select_nth_unstable_by(cut - 1, f64::total_cmp);
        let rest = &mut v[cut..];
        rest.select_nth_unstable_by(n - 2 * cut, f64::total_cmp);
    }
    v[cut..n - cut].iter().sum::<f64>() / (n - 2 * cut) as f64
}

/// A statistic the bootstrap resamples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statistic {
    Mean,
    /// The interquartile mean (`iqm`).
    Iqm,
}

/// 95 % percentile-bootstrap interval of the mean of `x`: `resamples` resamples drawn from the
/// Philox stream (key, `stream`), so the same inputs give the same interval.
pub fn bootstrap_ci(x: &[f64], resamples: usize, key: [u32; 2], stream: u32) -> Option<(f64, f64)> {
    bootstrap(x, Statistic::Mean, resamples, key, stream)
}

simd_fn! {
    /// Resample `b` of `x` into `sample` and its statistic. Counter [stream, b, g, ·] gives
    /// the words of draws 4g..4g+3, 8 groups at a time (Philox in vector lanes).
    fn resample(x: &[f64], statistic: Statistic, b: u32, key: [u32; 2], stream: u32, sample: &mut Vec<f64>) -> f64 {
        const LANES: usize = 8;
        let n = x.len();
        sample.clear();
        for g0 in (0..n.div_ceil(4)).step_by(LANES) {
            let groups = std::array::from_fn(|l| (g0 + l) as u32);
            let w = rng::philox4x32_10_lanes([[stream; LANES], [b; LANES], groups, [BOOTSTRAP_STREAM; LANES]], key);
            // Draw 4g + c is word c of group g, lane g − g0.
            for d in 0..(n - 4 * g0).min(4 * LANES) {
                // A 32-bit word scaled to an index in 0..n (bias below 2⁻³² · n).
                let word = w[d % 4][d / 4] as u64;
                sample.push(x[((word * n as u64) >> 32) as usize]);
            }
        }
        match statistic {
            Statistic::Mean => sample.iter().sum::<f64>() / n as f64,
            Statistic::Iqm => middle_mean(sample),
        }
    }
}

/// 95 % percentile-bootstrap interval of `statistic` of `x` (see `bootstrap_ci`).
pub fn bootstrap(x: &[f64], statistic: Statistic, resamples: usize, key: [u32; 2], stream: u32) -> Option<(f64, f64)> {
    let x = usable(x)?;
    let n = x.len();
    if resamples == 0 {
        return None;
    }
    // Resamples in parallel, collected in order: the interval does not depend on threads.
    let values: Vec<f64> = (0..resamples as u32)
        .into_par_iter()
        .map_init(|| Vec::with_capacity(n), |sample, b| resample(x, statistic, b, key, stream, sample))
        .collect();
    let s = sorted(&values);
    Some((finite(quantile_sorted(&s, 0.025))?, finite(quantile_sorted(&s, 0.975))?))
}
