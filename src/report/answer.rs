//! The answer a reader comes for, per point and α: the scheme of lowest l_mean by the page's
//! centre against the runner-up, *paired* (the pair's Hodges–Lehmann estimate with the interval
//! Holm judged it at, P(better) with its 95 % bootstrap interval, Holm p and the verdict against the
//! margin), in one sentence that says so where the mean and the robust centre name different
//! winners. Read off `summary.csv` and `pairs.csv`; nothing is recomputed.

use crate::report::claims::{p_words, signed_words};
use crate::report::summary::Stats;
use crate::report::tables::{GroupKey, PairRow, SummaryRow};
use crate::report::Centre;

/// The runner-up pair seen from the best scheme: every difference best − runner-up.
#[derive(Clone, Debug, PartialEq)]
pub struct Paired {
    pub hl: Option<f64>,
    pub hl_ci: Option<(f64, f64)>,
    pub confidence: Option<f64>,
    pub mean_diff: Option<f64>,
    pub mean_ci: Option<(f64, f64)>,
    /// The fraction of trials in which the best was closer (ties half), with its 95 % bootstrap interval.
    pub p_better: Option<f64>,
    pub p_better_ci: Option<(f64, f64)>,
    pub p_holm: Option<f64>,
    /// pairs.csv's verdict on "best closer than runner-up".
    pub verdict: String,
    pub margin: f64,
}

impl Paired {
    /// `pair` turned to read best − runner-up, where `flip` says the table has it the other way.
    fn of(pair: &PairRow, flip: bool) -> Paired {
        let ci = |lo: Option<f64>, hi: Option<f64>| lo.zip(hi);
        let sign = if flip { -1.0 } else { 1.0 };
        let neg = |c: Option<(f64, f64)>| if flip { c.map(|(lo, hi)| (-hi, -lo)) } else { c };
        let verdict = match (flip, pair.verdict.as_str()) {
            (true, "closer") => "farther".to_string(),
            (true, "farther") => "closer".to_string(),
            (_, v) => v.to_string(),
        };
        Paired {
            hl: pair.hl.map(|x| sign * x),
            hl_ci: neg(ci(pair.hl_ci_low, pair.hl_ci_high)),
            confidence: pair.hl_confidence,
            mean_diff: pair.mean_diff.map(|x| sign * x),
            mean_ci: neg(ci(pair.ci_low, pair.ci_high)),
            p_better: pair.p_better.map(|p| if flip { 1.0 - p } else { p }),
            p_better_ci: ci(pair.p_better_ci_low, pair.p_better_ci_high).map(|(lo, hi)| {
                if flip {
                    (1.0 - hi, 1.0 - lo)
                } else {
                    (lo, hi)
                }
            }),
            p_holm: pair.p_holm,
            verdict,
            margin: pair.margin,
        }
    }
}

/// One point and α: its best scheme by the centre, the runner-up and their paired comparison,
/// and the best by the other centre where it is another scheme.
#[derive(Clone, Debug)]
pub struct Answer<'a> {
    pub group: GroupKey,
    pub best: &'a SummaryRow,
    pub runner: Option<&'a SummaryRow>,
    pub paired: Option<Paired>,
    pub other_winner: Option<&'a SummaryRow>,
    pub centre: Centre,
}

/// The answers of every point and α, in the summary's order.
pub fn answers(stats: &Stats, centre: Centre) -> Vec<Answer<'_>> {
    // summary.csv holds each point and α's rows together.
    stats
        .summary
        .chunk_by(|a, b| GroupKey::of(&a.cell) == GroupKey::of(&b.cell))
        .filter_map(|chunk| {
            let group = GroupKey::of(&chunk[0].cell);
            let rows: Vec<&SummaryRow> = chunk.iter().collect();
            let ranked = ranked(&rows, centre);
            let best = *ranked.first()?;
            let runner = ranked.get(1).copied();
            let paired = runner.and_then(|n| {
                stats.pairs.iter().filter(|p| p.group == group).find_map(|p| {
                    if (p.a, p.b) == (best.cell.scheme, n.cell.scheme) {
                        Some(Paired::of(p, false))
                    } else if (p.b, p.a) == (best.cell.scheme, n.cell.scheme) {
                        Some(Paired::of(p, true))
                    } else {
                        None
                    }
                })
            });
            let other = ranked_first(&rows, centre.other()).filter(|o| o.cell.scheme != best.cell.scheme);
            Some(Answer { group, best, runner, paired, other_winner: other, centre })
        })
        .collect()
}

/// The rows by the centre of l_mean, lowest first (a row without one last; ties keep the
/// scheme order).
fn ranked<'a>(rows: &[&'a SummaryRow], centre: Centre) -> Vec<&'a SummaryRow> {
    let mut out = rows.to_vec();
    out.sort_by(|a, b| key(a, centre).total_cmp(&key(b, centre)));
    out
}

fn ranked_first<'a>(rows: &[&'a SummaryRow], centre: Centre) -> Option<&'a SummaryRow> {
    ranked(rows, centre).first().copied()
}

fn key(r: &SummaryRow, centre: Centre) -> f64 {
    centre.of(&r.l_mean).0.unwrap_or(f64::INFINITY)
}

/// "0.0155 [0.0141, 0.0169]", or the centre alone without an interval.
fn centre_words(r: &SummaryRow, centre: Centre) -> String {
    let (v, lo, hi) = centre.of(&r.l_mean);
    let n = |x: f64| crate::report::page::num(x);
    match (v, lo, hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{} [{}, {}]", n(v), n(lo), n(hi)),
        (Some(v), _, _) => n(v),
        _ => "–".into(),
    }
}

/// "= 0.008" or "< 1e−10".
fn p_holm_words(p: f64) -> String {
    let w = p_words(p);
    if w.starts_with('<') {
        w
    } else {
        format!("= {w}")
    }
}

/// What the verdict means, in the sentence's words.
fn verdict_words(verdict: &str, margin: f64) -> String {
    let m = crate::model::real::fmt_num(margin);
    match verdict {
        "closer" => format!("closer, beyond the ±{m} d_u margin"),
        "farther" => "farther by the paired test: the centre and the paired test name different winners".into(),
        "negligible" => format!("significant, but within the ±{m} d_u margin: a negligible difference"),
        "equivalent" => format!("not significant and within the ±{m} d_u margin: equivalent in practice"),
        "undecided" => {
            format!("undecided: neither significant nor within the ±{m} d_u margin (more trials would decide)")
        }
        other => other.into(),
    }
}

impl Answer<'_> {
    /// The sentence a reader can quote.
    pub fn sentence(&self) -> String {
        let (best, short) = (self.best.cell.scheme, self.centre.short());
        let head = format!(
            "At {}, {best} keeps the swarm closest (l_mean {short} {} d_u)",
            self.group.words(),
            centre_words(self.best, self.centre)
        );
        let Some(runner) = self.runner else { return format!("{head}; it is the only scheme.") };
        let r = runner.cell.scheme;
        let paired = match &self.paired {
            Some(p) if p.p_holm.is_some() => {
                let level = p.confidence.map_or(String::new(), |c| format!(", {:.1} % interval", 100.0 * c));
                let better = match (p.p_better, p.p_better_ci) {
                    (Some(b), Some((lo, hi))) => {
                        format!(
                            "; {best} closer in {:.1} % [{:.1}, {:.1}] of trials",
                            100.0 * b,
                            100.0 * lo,
                            100.0 * hi
                        )
                    }
                    (Some(b), None) => format!("; {best} closer in {:.1} % of trials", 100.0 * b),
                    _ => String::new(),
                };
                format!(
                    ". Paired against the runner-up {r} ({short} {}): {best} − {r} = {} (Hodges–Lehmann{level}), mean \
                     difference {}{better}; Holm p {}: {}",
                    centre_words(runner, self.centre),
                    signed_words(p.hl, p.hl_ci, " d_u"),
                    signed_words(p.mean_diff, p.mean_ci, " d_u"),
                    p_holm_words(p.p_holm.unwrap_or(1.0)),
                    verdict_words(&p.verdict, p.margin)
                )
            }
            _ => format!(
                ". The runner-up {r} ({short} {}) gave the same l_mean in every trial: nothing to test",
                centre_words(runner, self.centre)
            ),
        };
        let other = match self.other_winner {
            Some(o) => format!(
                ". By the {}, {} is lowest ({}): the mean and the IQM name different winners",
                self.centre.other().short(),
                o.cell.scheme,
                centre_words(o, self.centre.other())
            ),
            None => String::new(),
        };
        format!("{head}{paired}{other}.")
    }
}
