//! The paper's claims set against the measurements: each row names the claim, the measured
//! value, the statistic behind it and a verdict no stronger than that statistic.

use crate::model::scheme::Scheme;
use crate::report::tables::{PairRow, SummaryRow};
use crate::spec::Experiment;
use std::collections::BTreeMap;

/// One row of the claims table.
pub struct Claim {
    pub claim: String,
    pub measured: String,
    pub statistic: String,
    pub verdict: String,
}

/// The verdict a Holm-adjusted paired comparison allows on "A is lower than B".
fn verdict(mean_diff: f64, p_holm: f64) -> &'static str {
    if p_holm.is_nan() || p_holm >= 0.05 {
        "not shown (p_holm ≥ 0.05, or no test)"
    } else if mean_diff < 0.0 {
        "supported"
    } else {
        "contradicted"
    }
}

/// The paired comparison "x − y" at α: (mean difference, CI low, CI high, Holm p), from the
/// row of the pair in either order.
fn paired(pairs: &[PairRow], alpha: f64, x: Scheme, y: Scheme) -> Option<(f64, f64, f64, f64)> {
    pairs.iter().find_map(|r| {
        let sign = if (r.a, r.b) == (x, y) {
            1.0
        } else if (r.a, r.b) == (y, x) {
            -1.0
        } else {
            return None;
        };
        let nan = f64::NAN;
        (r.group.sweep.is_empty() && r.group.alpha == alpha).then(|| {
            let (l, h) = (r.ci_low.unwrap_or(nan) * sign, r.ci_high.unwrap_or(nan) * sign);
            (r.mean_diff.unwrap_or(nan) * sign, l.min(h), l.max(h), r.p_holm.unwrap_or(nan))
        })
    })
}

/// Rows of the paper-vs-measured table that the experiment's cells allow.
pub fn claims(exp: &Experiment, pairs: &[PairRow], summary: &[SummaryRow]) -> Vec<Claim> {
    use Scheme::{Ee, Eee, Eeef, Eef, Ekf};
    let mut out = Vec::new();
    for &alpha in exp.alphas.iter().filter(|&&x| x == 0.2 || x == 0.5) {
        for better in [Eef, Eeef] {
            for worse in [Ee, Eee, Ekf] {
                if let Some((d, l, h, p)) = paired(pairs, alpha, better, worse) {
                    out.push(Claim {
                        claim: format!(
                            "{better} keeps the swarm closer to the lossless one than {worse} (α = {alpha})"
                        ),
                        measured: format!("l_mean {better} − {worse} = {d:.4} [{l:.4}, {h:.4}]"),
                        statistic: format!("paired Wilcoxon, Holm p = {p:.3e}"),
                        verdict: verdict(d, p).into(),
                    });
                }
            }
        }
    }
    let at = |alpha: f64, s: Scheme| summary.iter().find(|r| r.cell.alpha == alpha && r.cell.scheme == s);
    let mean_at = |alpha: f64, s: Scheme| at(alpha, s).map(|r| r.l_mean.mean.unwrap_or(f64::NAN));
    if exp.alphas.contains(&0.2) && exp.alphas.contains(&0.5) {
        let worse: Vec<String> = exp
            .schemes
            .iter()
            .filter_map(|&s| Some((s, mean_at(0.5, s)? > mean_at(0.2, s)?)))
            .filter(|x| x.1)
            .map(|x| x.0.to_string())
            .collect();
        out.push(Claim {
            claim: "larger α hurts every scheme".into(),
            measured: format!(
                "mean l_mean higher at α = 0.5 than at 0.2 for {} of {} schemes ({})",
                worse.len(),
                exp.schemes.len(),
                worse.join(", ")
            ),
            statistic: "descriptive (compare the bootstrap CIs in summary.csv)".into(),
            verdict: if worse.len() == exp.schemes.len() {
                "supported (descriptively)".into()
            } else {
                "contradicted for some schemes".into()
            },
        });
    }
    for &alpha in &exp.alphas {
        let conv: BTreeMap<Scheme, f64> = exp
            .schemes
            .iter()
            .filter_map(|&s| Some((s, at(alpha, s)?.converged_fraction.unwrap_or(f64::NAN))))
            .collect();
        if let (Some(f), Some(ff)) = (conv.get(&Eef), conv.get(&Eeef)) {
            let others: Vec<String> =
                [Ee, Eee, Ekf].iter().filter_map(|o| conv.get(o).map(|v| format!("{o} {v:.3}"))).collect();
            let best_other = [Ee, Eee, Ekf].iter().filter_map(|o| conv.get(o)).cloned().fold(f64::NAN, f64::max);
            out.push(Claim {
                claim: format!("EEF and EEEF let the swarm form its lattice faster (α = {alpha})"),
                measured: format!("converged fraction eef {f:.3}, eeef {ff:.3}; {}", others.join(", ")),
                statistic: "descriptive (fraction reaching form_err < 0.05 d_u; medians in summary.csv)".into(),
                verdict: if f.min(*ff) >= best_other {
                    "supported (descriptively)".into()
                } else {
                    "not supported".into()
                },
            });
        }
    }
    out.push(Claim {
        claim: "EEF costs about what zero-order hold costs".into(),
        measured: "see BENCHMARKS.md, scheme cost (swarmplc bench --schemes)".into(),
        statistic: "benchmark, not part of this run".into(),
        verdict: "assessed in BENCHMARKS.md".into(),
    });
    out
}
