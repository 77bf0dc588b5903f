//! Summaries and paired comparisons of per-trial values: median, interquartile mean, seeded
//! percentile bootstrap (`bootstrap`), the Wilcoxon signed-rank test (normal approximation with tie
//! correction, no continuity correction: scipy's `wilcoxon(d, method="approx")`) with its
//! rank-biserial correlation and Hodges–Lehmann estimate, and Holm's adjustment. Checked against scipy and statsmodels fixtures (tests/data/stats_fixtures.json).
//!
//! Every function terminates on any input. A statistic is None when its input is empty,
//! holds a NaN, or when the result is not a finite number, so a table never receives one.

pub use crate::report::bootstrap::{bootstrap, bootstrap_ci, intervals, Job, Statistic, Stream, BOOTSTRAP_STREAM};
use crate::report::walsh::walsh_order_statistic;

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

/// The Wilcoxon signed-rank test on paired differences d (exact zeros dropped): the rank
/// sums of the positive and the negative differences and the two-sided p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedRank {
    pub w_plus: f64,
    pub w_minus: f64,
    pub p: f64,
}

impl SignedRank {
    /// The matched-pairs rank-biserial correlation (W⁺ − W⁻)/(W⁺ + W⁻), in [−1, 1]: the
    /// direction the test found (negative: the differences lean negative) and its size.
    pub fn rank_biserial(&self) -> f64 {
        (self.w_plus - self.w_minus) / (self.w_plus + self.w_minus)
    }
}

/// The signed-rank test of `d`; None when every difference is zero or one is NaN. The p is
/// scipy's `wilcoxon(d, method="approx")` (normal approximation, tie correction, no
/// continuity correction).
pub fn signed_rank(d: &[f64]) -> Option<SignedRank> {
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
    let total = nf * (nf + 1.0) / 2.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    let p = if var <= 0.0 {
        1.0
    } else {
        let z = (r_plus - total / 2.0) / var.sqrt();
        finite(libm::erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0))?
    };
    Some(SignedRank { w_plus: r_plus, w_minus: total - r_plus, p })
}

/// Two-sided p of the Wilcoxon signed-rank test on paired differences `d` (`signed_rank`).
pub fn wilcoxon_p(d: &[f64]) -> Option<f64> {
    signed_rank(d).map(|t| t.p)
}

/// The Hodges–Lehmann estimate of the centre of paired differences `d` (the median of their
/// n(n + 1)/2 Walsh averages, zeros included) and its distribution-free 95 % interval: the
/// Walsh averages of ranks C and N + 1 − C, C = ⌊N/2 − 1.96·σ⌋ with σ² = n(n + 1)(2n + 1)/24
/// the signed-rank statistic's null variance (Hollander and Wolfe's large-sample rule;
/// R's `wilcox.test(conf.int = TRUE)` inverts the same test). No interval below 6 differences.
pub fn hodges_lehmann(d: &[f64]) -> Option<(f64, Option<(f64, f64)>)> {
    let v = sorted(usable(d)?);
    if v.iter().any(|x| x.is_infinite()) {
        return None;
    }
    let n = v.len() as u64;
    let total = n * (n + 1) / 2;
    let estimate = if total % 2 == 1 {
        walsh_order_statistic(&v, total.div_ceil(2))
    } else {
        (walsh_order_statistic(&v, total / 2) + walsh_order_statistic(&v, total / 2 + 1)) / 2.0
    };
    let nf = n as f64;
    let c = (nf * (nf + 1.0) / 4.0 - 1.959963984540054 * (nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0).sqrt()).floor();
    let ci = (c >= 1.0).then(|| {
        let c = c as u64;
        (walsh_order_statistic(&v, c), walsh_order_statistic(&v, total + 1 - c))
    });
    Some((finite(estimate)?, ci))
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
