//! The paired procedures that verdicts are read from: each is a test together with the interval
//! that inverts the same test, so that a comparison is significant exactly when its interval
//! leaves zero out. Holm's step-down procedure is stated as one level per comparison
//! (`holm_levels`): a comparison is rejected by Holm exactly when its p is below its level, and
//! its interval is taken at that level. Equivalence (two one-sided tests against a margin) is
//! read off the same interval: it lies within ±margin.
//!
//! - Signed rank (`signed_rank`, `hl_interval`): Pratt's treatment of zeros, tie-corrected normal
//!   approximation, no continuity correction: scipy's `wilcoxon(d, zero_method="pratt",
//!   correction=False, method="approx")`. The interval is the set of shifts θ the same test
//!   accepts on d − θ: between two neighbouring Walsh averages the statistic is constant, so its
//!   ends are Walsh averages of ranks C and N + 1 − C, C = ⌈N/2 − z·σ⌉ (σ tie-corrected for the
//!   differences that are equal, which stay tied at every θ).
//! - Paired t (`paired_t`): scipy's `ttest_rel` and its t interval; the restricted mean's test.
//! - McNemar (`mcnemar`): statsmodels' `mcnemar`, exact binomial below 25 discordant pairs,
//!   else χ² with continuity correction.
//! - Wilson's interval of a proportion (statsmodels' `proportion_confint(method="wilson")`).

use crate::report::stats::{holm, mean, sd, usable};
use crate::report::walsh::walsh_order_statistic;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// The familywise error rate of every verdict.
pub const ALPHA: f64 = 0.05;

/// z with P(|Z| > z) = `level` (a two-sided level in (0, 1)).
pub fn z_two_sided(level: f64) -> f64 {
    Normal::new(0.0, 1.0).expect("the standard normal").inverse_cdf(1.0 - level / 2.0)
}

/// Holm's procedure at `alpha` as a level per p-value: p_j < level_j exactly when Holm rejects
/// j (statsmodels' `multipletests(p, method="holm")` adjusted p below `alpha`). The j-th
/// smallest p is judged at alpha / (m − j + 1) while every smaller one was rejected; from the
/// first that is not, every later one keeps that first level (it is not rejected, and its p is
/// at least that level). A value outside [0, 1] (NaN included) counts as 1.
pub fn holm_levels(p: &[f64], alpha: f64) -> Vec<f64> {
    let p: Vec<f64> = p.iter().map(|&v| if (0.0..=1.0).contains(&v) { v } else { 1.0 }).collect();
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![alpha; m];
    let mut stopped: Option<f64> = None;
    for (rank, &i) in order.iter().enumerate() {
        let level = alpha / (m - rank) as f64;
        if stopped.is_none() && p[i] >= level {
            stopped = Some(level);
        }
        out[i] = stopped.unwrap_or(level);
    }
    out
}

/// One Holm family of comparisons, some without a p (every difference zero: nothing to test),
/// which take no part in the adjustment and are judged at the unadjusted `ALPHA`. Per
/// comparison its level and its adjusted p (None without a p).
pub fn holm_family(p: &[Option<f64>]) -> Vec<(f64, Option<f64>)> {
    let tested: Vec<f64> = p.iter().flatten().copied().collect();
    let mut judged = holm_levels(&tested, ALPHA).into_iter().zip(holm(&tested));
    p.iter()
        .map(|v| match v {
            Some(_) => {
                let (level, adjusted) = judged.next().expect("one level per p");
                (level, Some(adjusted))
            }
            None => (ALPHA, None),
        })
        .collect()
}

/// The Wilcoxon signed-rank test of paired differences d with Pratt's zeros: every |d| is
/// ranked (zeros included), W⁺ and W⁻ sum the ranks of the positive and the negative ones.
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

/// The runs of equal values of sorted `v` (by `key`), from `start`, each as its range.
fn runs<T>(v: &[T], start: usize, key: impl Fn(&T) -> f64) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut i = start;
    while i < v.len() {
        // The run of values equal to v[i] (≥ 1 long, so the scan always advances).
        let j = (i + 1..v.len()).find(|&j| key(&v[j]) != key(&v[i])).unwrap_or(v.len());
        out.push(i..j);
        i = j;
    }
    out
}

/// t³ − t of a run of t tied values: its share of the tie correction.
fn tie_term(run: &std::ops::Range<usize>) -> f64 {
    let t = run.len() as f64;
    t * t * t - t
}

/// Pratt's signed-rank test of `d`; None when every difference is zero or one is NaN.
pub fn signed_rank(d: &[f64]) -> Option<SignedRank> {
    let d = usable(d)?;
    let mut a: Vec<(f64, bool)> = d.iter().map(|&x| (x.abs(), x > 0.0)).collect();
    a.sort_by(|x, y| x.0.total_cmp(&y.0));
    let n = a.len();
    let zeros = a.iter().take_while(|x| x.0 == 0.0).count();
    if zeros == n {
        return None;
    }
    let (mut w_plus, mut w_minus, mut ties) = (0.0, 0.0, 0.0);
    for run in runs(&a, zeros, |x| x.0) {
        let rank = (run.start + run.end + 1) as f64 / 2.0; // average of ranks start+1 ..= end
        let positive = a[run.clone()].iter().filter(|x| x.1).count() as f64;
        w_plus += rank * positive;
        w_minus += rank * (run.len() as f64 - positive);
        ties += tie_term(&run);
    }
    let (nf, z0) = (n as f64, zeros as f64);
    let centre = (nf * (nf + 1.0) - z0 * (z0 + 1.0)) / 4.0;
    let var = (nf * (nf + 1.0) * (2.0 * nf + 1.0) - z0 * (z0 + 1.0) * (2.0 * z0 + 1.0) - ties / 2.0) / 24.0;
    let p = if var <= 0.0 {
        1.0
    } else {
        let z = (w_plus - centre) / var.sqrt();
        libm::erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0)
    };
    p.is_finite().then_some(SignedRank { w_plus, w_minus, p })
}

/// The Hodges–Lehmann estimate of the centre of `d` (the median of the n(n + 1)/2 Walsh
/// averages) and the interval of the shifts that the signed-rank test accepts at the two-sided
/// `level` (None when every shift is accepted, as with too few differences). None for an empty
/// input, a NaN or an infinite value.
pub fn hl_interval(d: &[f64], level: f64) -> Option<(f64, Option<(f64, f64)>)> {
    let mut v = usable(d)?.to_vec();
    if v.iter().any(|x| x.is_infinite()) {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as u64;
    let total = n * (n + 1) / 2;
    let estimate = if total % 2 == 1 {
        walsh_order_statistic(&v, total.div_ceil(2))
    } else {
        (walsh_order_statistic(&v, total / 2) + walsh_order_statistic(&v, total / 2 + 1)) / 2.0
    };
    let nf = n as f64;
    let ties: f64 = runs(&v, 0, |&x| x).iter().map(tie_term).sum();
    let sigma = ((nf * (nf + 1.0) * (2.0 * nf + 1.0) - ties / 2.0) / 24.0).sqrt();
    let c = (nf * (nf + 1.0) / 4.0 - z_two_sided(level) * sigma).ceil();
    let ci = (c >= 1.0).then(|| {
        let c = c as u64;
        (walsh_order_statistic(&v, c), walsh_order_statistic(&v, total + 1 - c))
    });
    estimate.is_finite().then_some((estimate + 0.0, ci))
}

/// The paired t test of `d` (mean zero): the mean, the two-sided p (None where the differences
/// are all zero) and the t interval at `level` (None below two differences).
pub struct PairedT {
    pub mean: f64,
    pub p: Option<f64>,
    pub interval: Option<(f64, f64)>,
}

pub fn paired_t(d: &[f64], level: f64) -> Option<PairedT> {
    let m = mean(d)?;
    let Some(s) = sd(d) else { return Some(PairedT { mean: m, p: None, interval: None }) };
    let n = d.len() as f64;
    let se = s / n.sqrt();
    if se == 0.0 {
        // Every difference equal: no spread to test against; a nonzero one is certain.
        let p = (m != 0.0).then_some(0.0);
        return Some(PairedT { mean: m, p, interval: Some((m, m)) });
    }
    let t = StudentsT::new(0.0, 1.0, n - 1.0).ok()?;
    let p = (2.0 * t.sf((m / se).abs())).min(1.0);
    let half = t.inverse_cdf(1.0 - level / 2.0) * se;
    Some(PairedT { mean: m, p: Some(p), interval: Some((m - half, m + half)) })
}

/// McNemar's test of paired yes/no outcomes from the discordant counts: `b` trials where only A
/// said yes, `c` where only B did. Exact (two-sided binomial) below 25 discordant trials, else
/// χ² = (|b − c| − 1)²/(b + c) on one degree of freedom. None with no discordant trial.
pub fn mcnemar(b: u64, c: u64) -> Option<f64> {
    let n = b + c;
    if n == 0 {
        return None;
    }
    if n < 25 {
        // P(X ≤ min(b, c)) for X ~ Bin(n, 1/2), doubled.
        let k = b.min(c);
        let mut term = 0.5f64.powi(n as i32); // C(n, 0) / 2ⁿ
        let mut cdf = term;
        for i in 1..=k {
            term *= (n - i + 1) as f64 / i as f64;
            cdf += term;
        }
        return Some((2.0 * cdf).min(1.0));
    }
    let diff = (b as f64 - c as f64).abs() - 1.0;
    let chi2 = diff * diff / n as f64;
    Some(libm::erfc((chi2 / 2.0).sqrt()).min(1.0))
}

/// Wilson's 95 % interval of the proportion `k` of `n` (None for n = 0).
pub fn wilson(k: u64, n: u64) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (z, nf) = (z_two_sided(ALPHA), n as f64);
    let p = k as f64 / nf;
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// Times to an event that every trial was watched for until `horizon` (None: it did not
/// come; censored there), restricted to the horizon: min(T, horizon) per trial, whose mean is
/// the restricted mean E[min(T, horizon)].
pub fn restricted(times: &[Option<f64>], horizon: f64) -> Vec<f64> {
    times.iter().map(|t| t.map_or(horizon, |t| t.min(horizon))).collect()
}

/// The Kaplan–Meier median of such times: the first time by which at least half the trials had
/// the event (lifelines' `median_survival_time_`; None, "not reached", when fewer than half had
/// it by the horizon). With every censoring at the horizon the Kaplan–Meier curve is the
/// empirical one.
pub fn km_median(times: &[Option<f64>], horizon: f64) -> Option<f64> {
    let mut t: Vec<f64> = times.iter().flatten().copied().filter(|&t| t <= horizon).collect();
    t.sort_by(f64::total_cmp);
    // Survival S(t) = 1 − (events ≤ t)/n; the median is the first t with S(t) ≤ 1/2.
    let need = times.len().div_ceil(2).max(1);
    t.get(need - 1).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_family_leaves_the_untested_out_of_the_adjustment() {
        let got = holm_family(&[Some(0.01), None, Some(0.04)]);
        assert_eq!(got[1], (ALPHA, None));
        // Two tested, not three: 0.01 at 0.025, then 0.04 at 0.05.
        assert_eq!((got[0].0, got[2].0), (ALPHA / 2.0, ALPHA));
        assert_eq!((got[0].1, got[2].1), (Some(0.02), Some(0.04)));
    }

    #[test]
    fn holm_levels_reject_exactly_what_holm_rejects() {
        let p = [0.01, 0.04, 0.03, 0.005, 0.5, 0.2, 0.04, 0.0001, 0.9, 0.049, f64::NAN];
        let adjusted = crate::report::stats::holm(&p);
        for (l, (h, p)) in holm_levels(&p, ALPHA).iter().zip(adjusted.iter().zip(p)) {
            assert_eq!(p < *l, *h < ALPHA, "p {p} level {l} holm {h}");
        }
    }

    #[test]
    fn mcnemar_exact_small_and_chi_square_large() {
        // By hand: b = 1, c = 5: 2·(1 + 6)/64.
        assert_eq!(mcnemar(1, 5), Some(14.0 / 64.0));
        assert_eq!(mcnemar(3, 3), Some(1.0));
        assert_eq!(mcnemar(0, 0), None);
        // (|40 − 20| − 1)²/60 = 6.0167 on one degree of freedom.
        let p = mcnemar(40, 20).unwrap();
        assert!((p - 0.014171).abs() < 1e-5, "{p}");
    }

    #[test]
    fn km_median_is_the_first_time_half_the_trials_reached() {
        assert_eq!(km_median(&[Some(3.0), Some(1.0), None, Some(2.0)], 5.0), Some(2.0));
        assert_eq!(km_median(&[Some(3.0), None, None, Some(2.0), None], 5.0), None);
        assert_eq!(km_median(&[Some(3.0), Some(1.0), None, Some(2.0)], 1.5), None);
        assert_eq!(km_median(&[], 1.0), None);
    }
}
