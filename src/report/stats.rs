//! Summaries and paired comparisons of per-trial values: median, interquartile mean, seeded
//! percentile bootstrap (`bootstrap`), the paired tests of `inference` (the signed-rank test with
//! its Hodges–Lehmann interval), and Holm's adjustment. Checked against scipy and statsmodels fixtures (tests/data/stats_fixtures.json).
//!
//! Every function terminates on any input. A statistic is None when its input is empty,
//! holds a NaN, or when the result is not a finite number, so a table never receives one.

pub use crate::report::bootstrap::{bootstrap, bootstrap_ci, intervals, Job, Statistic, Stream, BOOTSTRAP_STREAM};
pub use crate::report::inference::{hl_interval, signed_rank, SignedRank, ALPHA};

/// `x` when it is a finite number.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The input, when it is not empty and holds no NaN.
pub(crate) fn usable(x: &[f64]) -> Option<&[f64]> {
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

/// The q-quantile of `v` by linear interpolation (numpy's default), by selection; `v` is
/// reordered and not empty.
pub(crate) fn quantile(v: &mut [f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let (_, &mut at, above) = v.select_nth_unstable_by(lo, f64::total_cmp);
    match above.iter().copied().min_by(f64::total_cmp) {
        Some(next) if frac > 0.0 => at + frac * (next - at),
        _ => at,
    }
}

pub fn median(x: &[f64]) -> Option<f64> {
    finite(quantile(&mut usable(x)?.to_vec(), 0.5))
}

/// Interquartile mean: the mean after cutting ⌊n/4⌋ values from each end (scipy's
/// `trim_mean(x, 0.25)`).
pub fn iqm(x: &[f64]) -> Option<f64> {
    let v = sorted(usable(x)?);
    let cut = v.len() / 4;
    mean(&v[cut..v.len() - cut])
}

/// Two-sided p of Pratt's signed-rank test on paired differences `d` (`inference::signed_rank`).
pub fn wilcoxon_p(d: &[f64]) -> Option<f64> {
    signed_rank(d).map(|t| t.p)
}

/// The Hodges–Lehmann estimate of paired differences `d` and the 95 % interval that inverts the
/// signed-rank test (`inference::hl_interval` at level 0.05).
pub fn hodges_lehmann(d: &[f64]) -> Option<(f64, Option<(f64, f64)>)> {
    hl_interval(d, ALPHA)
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
