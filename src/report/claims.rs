//! The paper's claims set against the measurements. Each claim is a family of paired
//! comparisons fixed by this table (not by what else the experiment holds): every comparison is
//! a Wilcoxon signed-rank test on per-trial differences, Holm-adjusted within its family, and a
//! verdict is "supported" or "contradicted" only where the adjusted p is below 0.05.

use crate::model::scheme::Scheme;
use crate::report::stats::holm;
use crate::report::summary::{compare, Column, PairStats, Stats};
use crate::report::tables::Layout;
use crate::spec::Experiment;
use sha2::{Digest, Sha256};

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

/// One row of the claims table.
pub struct Claim {
    pub claim: String,
    pub measured: String,
    pub statistic: String,
    pub verdict: Verdict,
}

/// A p-value as the page writes it.
pub fn p_words(p: f64) -> String {
    if p == 0.0 {
        "< 1e−300".into()
    } else if p < 1e-3 {
        format!("{p:.1e}").replace('-', "−")
    } else {
        format!("{p:.3}")
    }
}

/// A signed value with its interval, as the page writes it.
fn diff_words(s: &PairStats, unit: &str) -> String {
    // Three significant digits of the largest of the three, the same decimals for all.
    let top =
        [s.mean_diff, s.ci.map(|c| c.0), s.ci.map(|c| c.1)].into_iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let decimals = if top > 0.0 { (2 - top.log10().floor() as i32).max(0) as usize } else { 0 };
    let v = |x: f64| {
        if top < 1e-3 && x != 0.0 {
            format!("{x:+.1e}").replace('-', "−")
        } else {
            format!("{x:+.decimals$}").replace('-', "−")
        }
    };
    match (s.mean_diff, s.ci) {
        (Some(d), Some((lo, hi))) => format!("{}{unit} [{}, {}]", v(d), v(lo), v(hi)),
        (Some(d), None) => format!("{}{unit}", v(d)),
        _ => "no trials".into(),
    }
}

/// The verdict on "lower is better for A" from a mean difference A − B and its adjusted p.
fn verdict(mean_diff: Option<f64>, p_holm: Option<f64>) -> Verdict {
    match (mean_diff, p_holm) {
        (Some(d), Some(p)) if p < 0.05 && d < 0.0 => Verdict::Supported,
        (Some(d), Some(p)) if p < 0.05 && d > 0.0 => Verdict::Contradicted,
        _ => Verdict::NoDifference,
    }
}

/// Bootstrap streams of the claims' intervals (counter word c0), apart from the tables':
/// 0x0040_0000 to 0x007F_FFFF.
const CLAIM_STREAMS: u32 = 0x0040_0000;

/// The bootstrap stream of one comparison, from what it compares where (`id`), so that a claim's
/// interval does not move when the experiment gains other cells.
fn stream_of(id: &str) -> u32 {
    let h = Sha256::digest(id.as_bytes());
    CLAIM_STREAMS | (u32::from_le_bytes([h[0], h[1], h[2], h[3]]) & 0x003F_FFFF)
}

/// Tests a family of comparisons (what, A's values, B's values) and adjusts within it; `id`
/// names the family (its claim and group).
fn family<T: std::fmt::Debug>(
    tests: Vec<(T, &[f64], &[f64])>,
    resamples: usize,
    key: [u32; 2],
    id: &str,
) -> Vec<(T, PairStats, Option<f64>)> {
    let stats: Vec<(T, PairStats)> = tests
        .into_iter()
        .map(|(label, a, b)| {
            let stream = stream_of(&format!("{id}|{label:?}"));
            (label, compare(a, b, resamples, key, stream))
        })
        .collect();
    let defined: Vec<f64> = stats.iter().filter_map(|(_, s)| s.p).collect();
    let mut adjusted = holm(&defined).into_iter();
    stats
        .into_iter()
        .map(|(l, s)| {
            let h = s.p.map(|_| adjusted.next().expect("one adjusted p per p"));
            (l, s, h)
        })
        .collect()
}

/// Convergence steps of a column, a trial that never converged counting as S + 1.
fn converge_steps(c: &Column, steps: usize) -> Vec<f64> {
    c.converge.iter().map(|s| s.unwrap_or((steps + 1) as f64)).collect()
}

/// Rows of the paper-vs-measured table that the experiment's cells allow.
pub fn claims(exp: &Experiment, stats: &Stats, resamples: usize) -> Vec<Claim> {
    use Scheme::{Ee, Eee, Eeef, Eef, Ekf};
    let key = crate::model::rng::key_of(exp.seed);
    let layout = Layout::of(exp);
    let n = exp.schemes.len();
    let col = |g: usize, s: Scheme| {
        exp.schemes.iter().position(|&x| x == s).map(|k| (&stats.columns[g * n + k], layout.steps[g * n + k]))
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
            let values = |c: &Column, steps: usize| if faster { converge_steps(c, steps) } else { c.l_mean.clone() };
            let mut data = Vec::new();
            for better in [Eef, Eeef] {
                for worse in [Ee, Eee, Ekf] {
                    if let (Some((a, sa)), Some((b, sb))) = (col(g, better), col(g, worse)) {
                        data.push(((better, worse), values(a, sa), values(b, sb)));
                    }
                }
            }
            let size = data.len();
            let tests = data.iter().map(|(pair, a, b)| (*pair, &a[..], &b[..])).collect();
            let id = format!("{}|{at}", if faster { "converge" } else { "l_mean" });
            for ((a, b), s, h) in family(tests, resamples, key, &id) {
                let (claim, measured) = if faster {
                    (
                        format!("{a} forms the lattice faster than {b} ({at})"),
                        format!("convergence step {a} − {b} = {} (never converged: S + 1)", diff_words(&s, " steps")),
                    )
                } else {
                    (
                        format!("{a} keeps the swarm closer to its lossless twin than {b} ({at})"),
                        format!("l_mean {a} − {b} = {}", diff_words(&s, " d_u")),
                    )
                };
                out.push(Claim {
                    claim,
                    measured,
                    statistic: format!(
                        "paired Wilcoxon, Holm p = {} (family of {size})",
                        h.map_or("no test".into(), p_words)
                    ),
                    verdict: verdict(s.mean_diff, h),
                });
            }
        }
    }
    // "Larger α hurts every scheme": per point, each scheme at α = 0.5 against itself at 0.2.
    let per_point = exp.alphas.len();
    if let (Some(lo), Some(hi)) = (exp.alphas.iter().position(|&a| a == 0.2), exp.alphas.iter().position(|&a| a == 0.5))
    {
        for p in 0..exp.points.len() {
            let (g_lo, g_hi) = (p * per_point + lo, p * per_point + hi);
            let tests = exp
                .schemes
                .iter()
                .filter_map(|&s| Some((s, &col(g_lo, s)?.0.l_mean[..], &col(g_hi, s)?.0.l_mean[..])))
                .collect();
            let point = layout.groups[g_lo].point();
            let results = family(tests, resamples, key, &format!("alpha|{point}"));
            let worse = results.iter().filter(|(_, s, h)| verdict(s.mean_diff, *h) == Verdict::Supported).count();
            let better: Vec<&str> = results
                .iter()
                .filter(|(_, s, h)| verdict(s.mean_diff, *h) == Verdict::Contradicted)
                .map(|r| r.0.name())
                .collect();
            let largest = results.iter().filter_map(|r| r.2).fold(0.0f64, f64::max);
            let m = results.len();
            out.push(Claim {
                claim: format!("larger α hurts every scheme ({}α = 0.2 against 0.5)", point),
                measured: format!(
                    "l_mean significantly higher at α = 0.5 for {worse} of {m} schemes{}",
                    if better.is_empty() { String::new() } else { format!("; lower for {}", better.join(", ")) }
                ),
                statistic: format!(
                    "paired Wilcoxon per scheme, Holm over the {m} schemes; largest Holm p = {}",
                    p_words(largest)
                ),
                verdict: if !better.is_empty() {
                    Verdict::Contradicted
                } else if worse == m {
                    Verdict::Supported
                } else {
                    Verdict::NoDifference
                },
            });
        }
    }
    out.push(Claim {
        claim: "EEF costs about what zero-order hold costs".into(),
        measured: "see BENCHMARKS.md, Scheme cost (swarmplc bench --schemes)".into(),
        statistic: "a benchmark, not part of this run".into(),
        verdict: Verdict::Descriptive,
    });
    out
}
