//! The paper's claims set against the measurements. Each claim is a family of paired
//! comparisons fixed by this table (not by what else the experiment holds): every comparison is
//! a Wilcoxon signed-rank test on per-trial differences d = A − B, Holm-adjusted within its
//! family. One estimand per claim: the verdict's direction is the test's own (the sign of
//! W⁺ − W⁻, reported as the rank-biserial r), the effect is the Hodges–Lehmann estimate of d
//! with its interval, and the mean of d is shown beside it as description only. A verdict is
//! "supported" or "contradicted" only where the adjusted p is below 0.05.

use crate::model::scheme::Scheme;
use crate::report::cost::SchemeCost;
use crate::report::stats::{holm, mean, SignedRank};
use crate::report::summary::{compare, Column, PairStats, Stats};
use crate::report::tables::{ClaimRow, GroupKey, Layout};
use crate::spec::sweep::SweepValue;
use crate::spec::Experiment;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Supported,
    Contradicted,
    NoDifference,
    Descriptive,
}

impl Verdict {
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::Contradicted => "contradicted",
            Verdict::NoDifference => "no significant difference",
            Verdict::Descriptive => "descriptive",
        }
    }
}

/// The question a claim answers: the page groups the claims by it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Question {
    Closer,
    Faster,
    Loss,
    Cost,
    /// Where the experiment defines schemes of its own: each against every other.
    Yours,
}

impl Question {
    pub const ALL: [Question; 5] =
        [Question::Closer, Question::Faster, Question::Loss, Question::Cost, Question::Yours];

    pub fn words(self) -> &'static str {
        match self {
            Question::Closer => "Which scheme keeps the swarm closest to its lossless twin?",
            Question::Faster => "Which scheme lets the swarm form its lattice sooner?",
            Question::Loss => "Does more loss hurt every scheme?",
            Question::Cost => "What does a scheme cost?",
            Question::Yours => "How does a scheme of the experiment's own compare with every other?",
        }
    }
}

/// One row of the page's claims table and the rows of claims.csv behind it.
pub struct Claim {
    pub question: Question,
    pub claim: String,
    pub measured: String,
    pub statistic: String,
    pub verdict: Verdict,
    pub rows: Vec<ClaimRow>,
}

/// A p-value as the page writes it: below 1e−10 only that (the normal approximation's tail
/// means nothing finer), else two significant digits.
pub fn p_words(p: f64) -> String {
    if p < 1e-10 {
        "< 1e−10".into()
    } else if p < 1e-3 {
        format!("{p:.1e}").replace('-', "−")
    } else {
        format!("{p:.3}")
    }
}

/// A signed value with its interval, as the page writes it: three significant digits of the
/// largest of the three, the same decimals for all.
fn signed_words(x: Option<f64>, ci: Option<(f64, f64)>, unit: &str) -> String {
    let top = [x, ci.map(|c| c.0), ci.map(|c| c.1)].into_iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let decimals = if top > 0.0 { (2 - top.log10().floor() as i32).max(0) as usize } else { 0 };
    let v = |x: f64| {
        if top < 1e-3 && x != 0.0 {
            format!("{x:+.1e}").replace('-', "−")
        } else {
            format!("{x:+.decimals$}").replace('-', "−")
        }
    };
    match (x, ci) {
        (Some(d), Some((lo, hi))) => format!("{}{unit} [{}, {}]", v(d), v(lo), v(hi)),
        (Some(d), None) => format!("{}{unit}", v(d)),
        _ => "no trials".into(),
    }
}

/// The verdict on "A is better (lower)" from the test and its adjusted p: the direction is
/// the test's own, W⁺ < W⁻ meaning the differences A − B lean negative.
fn verdict(test: Option<SignedRank>, p_holm: Option<f64>) -> Verdict {
    match (test, p_holm) {
        (Some(t), Some(p)) if p < 0.05 && t.w_plus < t.w_minus => Verdict::Supported,
        (Some(t), Some(p)) if p < 0.05 && t.w_plus > t.w_minus => Verdict::Contradicted,
        _ => Verdict::NoDifference,
    }
}

/// One comparison of a family: what it compares, A's and B's per-trial values.
struct Test<'a, T> {
    label: T,
    a: &'a [f64],
    b: &'a [f64],
}

/// Tests a family of comparisons and adjusts within it: each with its Holm p.
fn family<T: Send>(tests: Vec<Test<'_, T>>) -> Vec<(T, PairStats, Option<f64>)> {
    // No bootstrap: a claim's effect is the Hodges–Lehmann estimate, whose interval comes from
    // the signed-rank statistic (distribution-free). The comparisons run in parallel, in order.
    let stats: Vec<(T, PairStats)> = tests.into_par_iter().map(|t| (t.label, compare(t.a, t.b))).collect();
    let defined: Vec<f64> = stats.iter().filter_map(|(_, s)| s.p()).collect();
    let mut adjusted = holm(&defined).into_iter();
    stats
        .into_iter()
        .map(|(l, s)| {
            let h = s.p().map(|_| adjusted.next().expect("one adjusted p per p"));
            (l, s, h)
        })
        .collect()
}

/// Convergence steps of a column as a censored quantity: a trial that never converged counts
/// as 2S + 1, so that every difference against it is larger than any between converged trials
/// (|d| ≤ S): in the signed ranks "never" ranks after every converged trial, and two trials
/// that both never converged tie.
fn converge_ranked(c: &Column, steps: usize) -> Vec<f64> {
    c.converge.iter().map(|s| s.unwrap_or((2 * steps + 1) as f64)).collect()
}

/// The mean difference of convergence steps over the trials where both converged, and how many.
fn converged_mean_diff(a: &Column, b: &Column) -> (Option<f64>, usize) {
    let d: Vec<f64> = a.converge.iter().zip(&b.converge).filter_map(|(x, y)| Some((*x)? - (*y)?)).collect();
    (mean(&d), d.len())
}

fn never(c: &Column) -> usize {
    c.converge.iter().filter(|s| s.is_none()).count()
}

/// The claims.csv row of one comparison.
struct RowOf<'a> {
    claim: &'a str,
    point: usize,
    group: &'a GroupKey,
    alpha: Option<f64>,
    metric: &'a str,
    a: String,
    b: String,
}

impl RowOf<'_> {
    fn row(self, s: &PairStats, holm_p: Option<f64>, v: Verdict) -> ClaimRow {
        ClaimRow {
            claim: self.claim.into(),
            point: Some(self.point),
            sweep: self.group.sweep.clone(),
            alpha: self.alpha,
            metric: self.metric.into(),
            a: self.a,
            b: self.b,
            estimate: s.hl,
            ci_low: s.hl_ci.map(|c| c.0),
            ci_high: s.hl_ci.map(|c| c.1),
            p_better: s.p_better(),
            p: s.p(),
            holm_p,
            verdict: v.words().into(),
        }
    }
}

/// The test's words: its adjusted p, the family's size and the rank-biserial r.
fn statistic_words(s: &PairStats, holm_p: Option<f64>, size: usize) -> String {
    match (s.test, holm_p) {
        (Some(t), Some(h)) => format!(
            "paired Wilcoxon signed-rank, Holm p = {} (family of {size}), rank-biserial r = {}",
            p_words(h),
            signed_words(Some(t.rank_biserial()), None, "")
        ),
        _ => "no test: every paired difference is zero".into(),
    }
}

fn percent(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{:.0} %", 100.0 * v))
}

/// Rows of the paper-vs-measured table that the experiment's cells allow; the cost claim from
/// `cost` where `bench --schemes --accuracy` measured it into the folder.
pub fn claims(exp: &Experiment, layout: &Layout, stats: &Stats, cost: Option<&[SchemeCost]>) -> Vec<Claim> {
    let col = |g: usize, s: Scheme| {
        exp.schemes
            .iter()
            .position(|&x| x == s)
            .map(|k| (&stats.columns[layout.cell(g, k)], layout.steps[layout.cell(g, k)]))
    };
    let mut out = Vec::new();
    for (g, group) in layout.groups.iter().enumerate() {
        if group.alpha != 0.2 && group.alpha != 0.5 {
            continue;
        }
        let at = group.words();
        // "EEF and EEEF estimate better than EE, EEE and EKF" (on l_mean) and "let the swarm form
        // its lattice faster" (on convergence steps): six paired comparisons each.
        for faster in [false, true] {
            let values = |c: &Column, steps: usize| if faster { converge_ranked(c, steps) } else { c.l_mean.clone() };
            let mut data = Vec::new();
            for better in [Scheme::Eef, Scheme::Eeef] {
                for worse in [Scheme::Ee, Scheme::Eee, Scheme::Ekf] {
                    if let (Some((a, sa)), Some((b, sb))) = (col(g, better), col(g, worse)) {
                        data.push(((better, worse, a, b, sa), values(a, sa), values(b, sb)));
                    }
                }
            }
            let size = data.len();
            let tests = data.iter().map(|(label, a, b)| Test { label: *label, a, b }).collect();
            for ((a, b, ca, cb, steps), s, h) in family(tests) {
                let v = verdict(s.test, h);
                let (claim, metric, measured) = if faster {
                    let (mean, both) = converged_mean_diff(ca, cb);
                    (
                        format!("{a} forms the lattice faster than {b} ({at})"),
                        "converge_step",
                        format!(
                            "never converged: {a} {}, {b} {} of {} trials (each counted as step {}, after every \
                             converged trial, so the effect below counts them too); convergence step {a} − {b}: \
                             Hodges–Lehmann {}; {a} earlier in {} of paired trials; mean over the {both} trials where \
                             both converged {}",
                            never(ca),
                            never(cb),
                            s.n,
                            2 * steps + 1,
                            signed_words(s.hl, s.hl_ci, " steps"),
                            percent(s.p_better()),
                            signed_words(mean, None, " steps"),
                        ),
                    )
                } else {
                    (
                        format!("{a} keeps the swarm closer to its lossless twin than {b} ({at})"),
                        "l_mean",
                        format!(
                            "l_mean {a} − {b}: Hodges–Lehmann {}; {a} closer in {} of paired trials; mean {}",
                            signed_words(s.hl, s.hl_ci, " d_u"),
                            percent(s.p_better()),
                            signed_words(s.mean_diff, None, " d_u"),
                        ),
                    )
                };
                let row = RowOf {
                    claim: &claim,
                    point: layout.point_of(g),
                    group,
                    alpha: Some(group.alpha),
                    metric,
                    a: a.name().into(),
                    b: b.name().into(),
                }
                .row(&s, h, v);
                out.push(Claim {
                    question: if faster { Question::Faster } else { Question::Closer },
                    statistic: statistic_words(&s, h, size),
                    claim,
                    measured,
                    verdict: v,
                    rows: vec![row],
                });
            }
        }
    }
    // "Larger α hurts every scheme": per point, each scheme at α = 0.2 against itself at 0.5
    // (A = α 0.2, so a supported comparison is one where l_mean is lower at 0.2).
    if let (Some(lo), Some(hi)) = (exp.alphas.iter().position(|&a| a == 0.2), exp.alphas.iter().position(|&a| a == 0.5))
    {
        for p in 0..exp.points.len() {
            let (g_lo, g_hi) = (layout.group(p, lo), layout.group(p, hi));
            // The paper's claim is about the built-in schemes; a user scheme has its own below.
            let tests = exp
                .schemes
                .iter()
                .filter(|s| s.program().is_none())
                .filter_map(|&s| {
                    Some(Test { label: s, a: &col(g_lo, s)?.0.l_mean[..], b: &col(g_hi, s)?.0.l_mean[..] })
                })
                .collect();
            let group = &layout.groups[g_lo];
            let point = group.point();
            let claim = format!("larger α hurts every scheme ({point}α = 0.2 against 0.5)");
            let results = family(tests);
            let verdicts: Vec<Verdict> = results.iter().map(|(_, s, h)| verdict(s.test, *h)).collect();
            let worse = verdicts.iter().filter(|&&v| v == Verdict::Supported).count();
            let better: Vec<&str> = results
                .iter()
                .zip(&verdicts)
                .filter(|(_, &v)| v == Verdict::Contradicted)
                .map(|(r, _)| r.0.name())
                .collect();
            let largest = results.iter().filter_map(|r| r.2).fold(0.0f64, f64::max);
            let m = results.len();
            let rows = results
                .iter()
                .zip(&verdicts)
                .map(|((s, st, h), &v)| {
                    RowOf {
                        claim: &claim,
                        point: p,
                        group,
                        alpha: None,
                        metric: "l_mean",
                        a: format!("{s} at alpha 0.2"),
                        b: format!("{s} at alpha 0.5"),
                    }
                    .row(st, *h, v)
                })
                .collect();
            out.push(Claim {
                question: Question::Loss,
                claim,
                measured: format!(
                    "l_mean significantly higher at α = 0.5 for {worse} of {m} schemes{}",
                    if better.is_empty() { String::new() } else { format!("; lower for {}", better.join(", ")) }
                ),
                statistic: format!(
                    "paired Wilcoxon signed-rank per scheme, Holm over the {m} schemes; largest Holm p = {}",
                    p_words(largest)
                ),
                verdict: if !better.is_empty() {
                    Verdict::Contradicted
                } else if worse == m {
                    Verdict::Supported
                } else {
                    Verdict::NoDifference
                },
                rows,
            });
        }
    }
    out.push(cost_claim(layout, cost));
    out.extend(yours(exp, layout, &col));
    out
}

/// Each user scheme against every other scheme of the experiment, per point and α, on
/// l_mean: one family of paired comparisons (A = the user scheme), Holm-adjusted within it.
fn yours<'a>(
    exp: &Experiment,
    layout: &Layout,
    col: &dyn Fn(usize, Scheme) -> Option<(&'a Column, usize)>,
) -> Vec<Claim> {
    let mut out = Vec::new();
    for &u in exp.schemes.iter().filter(|s| s.program().is_some()) {
        for (g, group) in layout.groups.iter().enumerate() {
            let Some((cu, _)) = col(g, u) else { continue };
            let tests = exp
                .schemes
                .iter()
                .filter(|&&s| s != u)
                .filter_map(|&s| Some(Test { label: s, a: &cu.l_mean[..], b: &col(g, s)?.0.l_mean[..] }))
                .collect();
            let results = family(tests);
            let m = results.len();
            let claim = format!("{u} against every other scheme ({})", group.words());
            let verdicts: Vec<Verdict> = results.iter().map(|(_, s, h)| verdict(s.test, *h)).collect();
            let named = |want: Verdict| {
                let v: Vec<&str> =
                    results.iter().zip(&verdicts).filter(|(_, &v)| v == want).map(|(r, _)| r.0.name()).collect();
                if v.is_empty() {
                    "none".to_string()
                } else {
                    v.join(", ")
                }
            };
            let rows = results
                .iter()
                .zip(&verdicts)
                .map(|((s, st, h), &v)| {
                    RowOf {
                        claim: &claim,
                        point: layout.point_of(g),
                        group,
                        alpha: Some(group.alpha),
                        metric: "l_mean",
                        a: u.name().into(),
                        b: s.name().into(),
                    }
                    .row(st, *h, v)
                })
                .collect();
            out.push(Claim {
                question: Question::Yours,
                claim,
                measured: format!(
                    "{u} keeps the swarm significantly closer to its lossless twin than {}; farther than {}; no significant difference from {}",
                    named(Verdict::Supported),
                    named(Verdict::Contradicted),
                    named(Verdict::NoDifference)
                ),
                statistic: format!("paired Wilcoxon signed-rank on l_mean per pair, Holm over the {m} comparisons"),
                verdict: Verdict::Descriptive,
                rows,
            });
        }
    }
    out
}

/// "EEF costs about what zero-order hold costs": the measured nanoseconds where there are some.
fn cost_claim(layout: &Layout, cost: Option<&[SchemeCost]>) -> Claim {
    let claim = "EEF costs about what zero-order hold costs";
    let of = |s: Scheme| cost.and_then(|c| c.iter().find(|r| r.scheme == s));
    let (measured, statistic, ratio) = match (of(Scheme::Eef), of(Scheme::Zoh)) {
        (Some(e), Some(z)) => (
            format!(
                "eef {:.1} ns per concealment against zoh's {:.1} ns ({:.1}×); per arrival {:.1} against {:.1} ns; \
                 {} against {} words of memory per link (cost.csv)",
                e.ns_conceal,
                z.ns_conceal,
                e.ns_conceal / z.ns_conceal,
                e.ns_arrival,
                z.ns_arrival,
                e.words_per_link,
                z.words_per_link
            ),
            "swarmplc bench --schemes --accuracy on this folder: f32, one core, on the machine that ran it".to_string(),
            Some(e.ns_conceal / z.ns_conceal),
        ),
        _ => (
            "not measured for this folder: swarmplc bench --schemes --accuracy DIR measures it into cost.csv (the \
             figures of BENCHMARKS.md, Scheme cost, are another machine's)"
                .to_string(),
            "a benchmark, not part of this run".to_string(),
            None,
        ),
    };
    Claim {
        question: Question::Cost,
        claim: claim.into(),
        measured,
        statistic,
        verdict: Verdict::Descriptive,
        rows: vec![ClaimRow {
            claim: claim.into(),
            point: None,
            sweep: layout.sweep.iter().map(|k| (k.clone(), SweepValue::Text(String::new()))).collect(),
            alpha: None,
            metric: "cost".into(),
            a: "eef".into(),
            b: "zoh".into(),
            estimate: ratio,
            ci_low: None,
            ci_high: None,
            p_better: None,
            p: None,
            holm_p: None,
            verdict: Verdict::Descriptive.words().into(),
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_values_below_the_approximations_reach_are_not_printed_as_numbers() {
        assert_eq!(p_words(3.0e-164), "< 1e−10");
        assert_eq!(p_words(0.0), "< 1e−10");
        assert_eq!(p_words(2.5e-7), "2.5e−7");
        assert_eq!(p_words(0.0123), "0.012");
    }
}
