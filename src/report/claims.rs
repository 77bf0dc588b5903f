//! The paper's claims set against the measurements, and each user scheme against every other.
//! Every claim is a family of paired comparisons fixed by this table (not by what else the
//! experiment holds), Holm-adjusted within its family (or over the experiment, `[report]
//! family`). Each comparison has one procedure (`report::inference`): a test, its estimate and
//! the interval that inverts the same test at the comparison's Holm level, so that significant
//! means the interval leaves zero out. Against a declared margin the same interval gives
//! equivalence, and five verdicts: supported or contradicted (significant, not within the
//! margin), negligible (significant, within it), equivalent (not significant, within it),
//! undecided (neither).
//!
//! - l_mean: Pratt's signed-rank test and the Hodges–Lehmann interval, margin in d_u.
//! - Time to convergence: the restricted mean E[min(T, (S + 1)·dt)] in seconds (a trial that
//!   never converged counts the horizon), by the paired t test and its interval, margin in s;
//!   the fraction converged by S beside it, by McNemar's test (no margin).
//! - "EEF is less affected by α": the difference in differences (A at 0.5 − A at 0.2) − (B at
//!   0.5 − B at 0.2) per trial, by the signed-rank test.
//!
//! The mean difference (a second estimand, with its paired bootstrap interval) and the paired
//! probability of improvement (with its bootstrap interval) stand beside each estimate.

use crate::model::scheme::Scheme;
use crate::report::cost::SchemeCost;
use crate::report::inference::{hl_interval, holm_family, mcnemar, paired_t, signed_rank, ALPHA};
use crate::report::stats::{intervals, iqm, mean, Job, Statistic, Stream};
use crate::report::summary::{better_indicator, differences, Column, GroupInfo, Stats, GROUP_STREAM};
use crate::report::tables::{ClaimRow, GroupKey, Layout};
use crate::spec::report::{Family, Margins};
use crate::spec::sweep::SweepValue;
use crate::spec::Experiment;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Supported,
    Contradicted,
    Negligible,
    Equivalent,
    Undecided,
    Descriptive,
}

impl Verdict {
    /// The verdicts a comparison can get, in the order the page counts them.
    pub const JUDGED: [Verdict; 5] =
        [Verdict::Supported, Verdict::Contradicted, Verdict::Negligible, Verdict::Equivalent, Verdict::Undecided];

    /// The verdict on "A is better": `significant` at the comparison's Holm level, in the
    /// direction `a_better`, and whether `interval` lies within ±`margin`.
    pub fn judge(significant: bool, a_better: Option<bool>, interval: Option<(f64, f64)>, margin: Option<f64>) -> Self {
        let equivalent = matches!((interval, margin), (Some((lo, hi)), Some(m)) if lo > -m && hi < m);
        match (significant, equivalent) {
            (true, true) => Verdict::Negligible,
            (true, false) if a_better == Some(true) => Verdict::Supported,
            (true, false) => Verdict::Contradicted,
            (false, true) => Verdict::Equivalent,
            (false, false) => Verdict::Undecided,
        }
    }

    /// As a verdict on a claim of the paper.
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::Contradicted => "contradicted",
            Verdict::Negligible => "negligible",
            Verdict::Equivalent => "equivalent",
            Verdict::Undecided => "undecided",
            Verdict::Descriptive => "descriptive",
        }
    }

    /// As a comparison of A with B on l_mean, which claims nothing: A closer or farther.
    pub fn compared_words(self) -> &'static str {
        match self {
            Verdict::Supported => "closer",
            Verdict::Contradicted => "farther",
            other => other.words(),
        }
    }

    /// The weakest of a claim's rows, for a claim about all of them ("every scheme").
    fn weakest(verdicts: impl Iterator<Item = Verdict>) -> Verdict {
        let order =
            [Verdict::Contradicted, Verdict::Equivalent, Verdict::Undecided, Verdict::Negligible, Verdict::Supported];
        verdicts.min_by_key(|v| order.iter().position(|o| o == v).unwrap_or(order.len())).unwrap_or(Verdict::Undecided)
    }
}

/// The intervals of the robust centre and of the mean of one comparison.
pub struct Centres {
    pub robust: Option<(f64, f64)>,
    pub mean: Option<(f64, f64)>,
}

impl Centres {
    /// The two intervals leave zero out on opposite sides, or the lower of the two columns by
    /// IQM is not the lower by mean (`iqms`, `means`: A's and B's).
    pub fn disagree(&self, iqms: Option<(f64, f64)>, means: Option<(f64, f64)>) -> bool {
        use std::cmp::Ordering::{Equal, Greater, Less};
        // Where an interval lies: above 0, below 0, or across it.
        let side = |c: Option<(f64, f64)>| match c {
            Some((lo, _)) if lo > 0.0 => Greater,
            Some((_, hi)) if hi < 0.0 => Less,
            _ => Equal,
        };
        let lower = |p: Option<(f64, f64)>| p.and_then(|(a, b)| a.partial_cmp(&b)).unwrap_or(Equal);
        let opposite = |x, y| matches!((x, y), (Less, Greater) | (Greater, Less));
        opposite(side(self.robust), side(self.mean)) || opposite(lower(iqms), lower(means))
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
            Question::Loss => "Does more loss hurt every scheme, and eef least?",
            Question::Cost => "What does a scheme cost?",
            Question::Yours => "How does a scheme of the experiment's own compare with every other?",
        }
    }

    /// Its short name, for a label.
    pub fn label(self) -> &'static str {
        match self {
            Question::Closer => "closer",
            Question::Faster => "faster",
            Question::Loss => "loss",
            Question::Cost => "cost",
            Question::Yours => "yours",
        }
    }

    /// Whether the question's rows are claims of the paper (the others compare, claiming nothing).
    pub fn of_the_paper(self) -> bool {
        self != Question::Yours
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
pub(crate) fn signed_words(x: Option<f64>, ci: Option<(f64, f64)>, unit: &str) -> String {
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

fn percent(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{:.0} %", 100.0 * v))
}

/// What a comparison compares, which fixes its test, its direction and its margin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Metric {
    /// Per-trial l_mean: Pratt's signed rank with the Hodges–Lehmann interval.
    LMean,
    /// The difference in differences of l_mean between two α: the same procedure.
    LMeanDid,
    /// The restricted time to convergence (s): the paired t test with its interval.
    ConvergeTime,
    /// Converged by the horizon, yes (1) or no (0): McNemar's test, no interval. Higher is
    /// better.
    Converged,
}

impl Metric {
    /// Its name in claims.csv.
    fn name(self) -> &'static str {
        match self {
            Metric::LMean => "l_mean",
            Metric::LMeanDid => "l_mean_did",
            Metric::ConvergeTime => "converge_time",
            Metric::Converged => "converged",
        }
    }

    /// `[report] precision` of the metric, where it is set (None: `trials_to_decide`'s rule).
    fn target(self, p: &Margins) -> Option<f64> {
        match self {
            Metric::LMean | Metric::LMeanDid => p.l_mean,
            Metric::ConvergeTime => p.convergence,
            Metric::Converged => None,
        }
    }

    fn lower_better(self) -> bool {
        self != Metric::Converged
    }

    /// The margin of practical equivalence in its unit (None: no equivalence verdict).
    fn margin(self, m: &Margins) -> Option<f64> {
        match self {
            Metric::LMean | Metric::LMeanDid => Some(m.l_mean()),
            Metric::ConvergeTime => Some(m.convergence()),
            Metric::Converged => None,
        }
    }

    /// The test of `d`: its p (None: nothing to test) and whether it found A better.
    fn test(self, d: &[f64]) -> (Option<f64>, Option<bool>) {
        match self {
            Metric::LMean | Metric::LMeanDid => {
                let t = signed_rank(d);
                (t.map(|t| t.p), t.map(|t| t.w_plus < t.w_minus))
            }
            Metric::ConvergeTime => {
                let t = paired_t(d, ALPHA);
                (t.as_ref().and_then(|t| t.p), t.map(|t| t.mean < 0.0))
            }
            Metric::Converged => {
                let (b, c) = discordant(d);
                (mcnemar(b, c), Some(b > c))
            }
        }
    }

    /// The estimate of `d` and the interval that inverts the test at `level`.
    fn estimate(self, d: &[f64], level: f64) -> (Option<f64>, Option<(f64, f64)>) {
        match self {
            Metric::LMean | Metric::LMeanDid => {
                let hl = hl_interval(d, level);
                (hl.map(|h| h.0), hl.and_then(|h| h.1))
            }
            Metric::ConvergeTime => {
                let t = paired_t(d, level);
                (t.as_ref().map(|t| t.mean), t.and_then(|t| t.interval))
            }
            Metric::Converged => (mean(d), None),
        }
    }

    /// The verdict on `d` at `level` (its test's p `p`), against `margin`.
    fn verdict(
        self,
        d: &[f64],
        level: f64,
        (p, a_better): (Option<f64>, Option<bool>),
        margin: Option<f64>,
    ) -> (Verdict, Option<f64>, Option<(f64, f64)>) {
        let (estimate, interval) = self.estimate(d, level);
        let significant = p.is_some_and(|p| p < level);
        (Verdict::judge(significant, a_better, interval, margin), estimate, interval)
    }
}

/// One paired comparison of a claim, before it is judged.
struct Comparison {
    /// Its claim (an index into the drafts) and family (into the families).
    claim: usize,
    family: usize,
    metric: Metric,
    a: String,
    b: String,
    point: usize,
    group: GroupKey,
    alpha: Option<f64>,
    /// A − B per trial, in the metric.
    d: Vec<f64>,
    /// Per trial: A or B diverged and froze.
    frozen: Vec<bool>,
    margin: Option<f64>,
    /// `[report] precision` of its metric (None: the half-width that would decide it).
    target: Option<f64>,
    /// A's and B's IQM and mean, where the two centres of the metric can disagree.
    centres: Option<((f64, f64), (f64, f64))>,
    /// The id of its bootstrap's stream: the group's own where both sides are in one group
    /// (`summary`'s index sets, so that a claim's mean interval is its pair's), one of both
    /// groups where they differ.
    stream: u32,
}

/// A comparison judged.
struct Judged {
    estimate: Option<f64>,
    interval: Option<(f64, f64)>,
    level: f64,
    p: Option<f64>,
    holm_p: Option<f64>,
    verdict: Verdict,
    without_frozen: Option<Verdict>,
    mean_ci: Option<(f64, f64)>,
    p_better: Option<f64>,
    p_better_ci: Option<(f64, f64)>,
    centres_disagree: bool,
}

/// Trials where only A said yes (d = 1), and where only B did (d = −1).
fn discordant(d: &[f64]) -> (u64, u64) {
    (d.iter().filter(|&&x| x > 0.0).count() as u64, d.iter().filter(|&&x| x < 0.0).count() as u64)
}

/// Per comparison the 95 % bootstrap intervals of its mean difference and of its probability
/// of improvement (`better`, per trial): one draw of resample indices per stream, shared by
/// every comparison on it.
fn bootstraps(
    comparisons: &[Comparison],
    better: &[Vec<f64>],
    resamples: usize,
    key: [u32; 2],
) -> Vec<[Option<(f64, f64)>; 2]> {
    let mut out = vec![[None; 2]; comparisons.len()];
    let mut streams: Vec<u32> = comparisons.iter().map(|c| c.stream).collect();
    streams.sort_unstable();
    streams.dedup();
    for id in streams {
        let on: Vec<usize> = (0..comparisons.len()).filter(|&k| comparisons[k].stream == id).collect();
        let jobs: Vec<Job> = on
            .iter()
            .flat_map(|&k| [&comparisons[k].d, &better[k]].map(|x| Job { x, statistic: Statistic::Mean }))
            .collect();
        let ci = intervals(&jobs, resamples, key, Stream { kind: GROUP_STREAM, id });
        for (&k, two) in on.iter().zip(ci.chunks(2)) {
            out[k] = [two[0], two[1]];
        }
    }
    out
}

/// Every comparison judged: Holm levels within each family (or over all of them), then each
/// one's procedure at its level.
fn judge(comparisons: &[Comparison], family: Family, resamples: usize, key: [u32; 2]) -> Vec<Judged> {
    let tests: Vec<(Option<f64>, Option<bool>)> = comparisons.par_iter().map(|c| c.metric.test(&c.d)).collect();
    let families = match family {
        Family::Alpha => comparisons.iter().map(|c| c.family).max().map_or(0, |m| m + 1),
        Family::Experiment => 1,
    };
    let of = |c: &Comparison| if family == Family::Alpha { c.family } else { 0 };
    let mut judged = vec![(ALPHA, None); comparisons.len()];
    for f in 0..families {
        let members: Vec<usize> = (0..comparisons.len()).filter(|&k| of(&comparisons[k]) == f).collect();
        let p: Vec<Option<f64>> = members.iter().map(|&k| tests[k].0).collect();
        for (&k, j) in members.iter().zip(holm_family(&p)) {
            judged[k] = j;
        }
    }
    // "A better" trial by trial, in the metric's direction.
    let better: Vec<Vec<f64>> = comparisons
        .iter()
        .map(|c| match c.metric.lower_better() {
            true => better_indicator(&c.d),
            false => better_indicator(&c.d.iter().map(|x| -x).collect::<Vec<_>>()),
        })
        .collect();
    let cis = bootstraps(comparisons, &better, resamples, key);
    comparisons
        .par_iter()
        .enumerate()
        .map(|(k, c)| {
            let (level, holm_p) = judged[k];
            let (verdict, estimate, interval) = c.metric.verdict(&c.d, level, tests[k], c.margin);
            let without_frozen = c.frozen.iter().any(|&f| f).then(|| {
                let kept: Vec<f64> = c.d.iter().zip(&c.frozen).filter(|(_, &f)| !f).map(|(&x, _)| x).collect();
                c.metric.verdict(&kept, level, c.metric.test(&kept), c.margin).0
            });
            let [mean_ci, p_better_ci] = cis[k];
            let robust = if c.metric == Metric::LMean { interval } else { None };
            let centres_disagree = c
                .centres
                .is_some_and(|(iqms, means)| Centres { robust, mean: mean_ci }.disagree(Some(iqms), Some(means)));
            Judged {
                estimate,
                interval,
                level,
                p: tests[k].0,
                holm_p,
                verdict,
                without_frozen,
                mean_ci,
                p_better: mean(&better[k]),
                p_better_ci,
                centres_disagree,
            }
        })
        .collect()
}

/// A comparison with what it found.
type Judgement<'a> = (&'a Comparison, &'a Judged);

/// Words of a claim's measurement from its judged rows.
type Words = dyn Fn(&[Judgement]) -> String + Send + Sync;

/// What a draft claim will say: its question and words, filled in once its rows are judged.
struct Draft {
    question: Question,
    claim: String,
    /// Words of the measurement from its judged rows (in the draft's comparison order).
    measured: Box<Words>,
    /// The claim's verdict from its rows' verdicts (the first row's where it has one row).
    verdict: fn(&[(&Comparison, &Judged)]) -> Verdict,
}

/// The first row's verdict: the claim's own comparison (its other rows describe).
fn first_verdict(rows: &[(&Comparison, &Judged)]) -> Verdict {
    rows.first().map_or(Verdict::Undecided, |r| r.1.verdict)
}

fn weakest_verdict(rows: &[(&Comparison, &Judged)]) -> Verdict {
    Verdict::weakest(rows.iter().map(|r| r.1.verdict))
}

fn descriptive(_: &[(&Comparison, &Judged)]) -> Verdict {
    Verdict::Descriptive
}

/// Builds the comparisons and drafts of the claims.
struct Builder<'a> {
    exp: &'a Experiment,
    layout: &'a Layout,
    stats: &'a Stats,
    comparisons: Vec<Comparison>,
    drafts: Vec<Draft>,
    /// Each family's words.
    families: Vec<String>,
}

/// One side of a comparison: a cell's column and its group.
#[derive(Clone, Copy)]
struct Side<'a> {
    col: &'a Column,
    info: &'a GroupInfo,
}

impl<'a> Builder<'a> {
    fn side(&self, g: usize, s: Scheme) -> Option<Side<'a>> {
        let stats: &'a Stats = self.stats;
        let k = self.exp.schemes.iter().position(|&x| x == s)?;
        Some(Side { col: &stats.columns[self.layout.cell(g, k)], info: &stats.groups[g] })
    }

    fn family(&mut self, words: String) -> usize {
        self.families.push(words);
        self.families.len() - 1
    }

    fn draft(&mut self, d: Draft) -> usize {
        self.drafts.push(d);
        self.drafts.len() - 1
    }

    /// A comparison of A and B on `metric` (their values per trial `va`, `vb`).
    fn compare(
        &mut self,
        (claim, family): (usize, usize),
        metric: Metric,
        (a, b): (String, String),
        g: usize,
        (sa, sb): (Side, Side),
        (va, vb): (&[f64], &[f64]),
    ) {
        let group = self.layout.groups[g].clone();
        let same_group = sa.info.id == sb.info.id;
        let frozen = sa.col.diverged.iter().zip(&sb.col.diverged).map(|(x, y)| *x || *y).collect();
        // Only l_mean has a robust centre (its IQM) beside the mean to disagree with.
        let centres = (metric == Metric::LMean).then(|| iqm(va).zip(iqm(vb)).zip(mean(va).zip(mean(vb)))).flatten();
        self.comparisons.push(Comparison {
            claim,
            family,
            metric,
            a,
            b,
            point: self.layout.point_of(g),
            alpha: same_group.then_some(group.alpha),
            group,
            d: differences(va, vb),
            frozen,
            margin: metric.margin(&self.exp.report.margin),
            target: metric.target(&self.exp.report.precision),
            centres,
            stream: if same_group { sa.info.id } else { sa.info.id.rotate_left(16) ^ sb.info.id },
        });
    }
}

/// The restricted time to convergence of a side, in seconds.
fn time(s: Side) -> Vec<f64> {
    s.col.restricted_time(s.info.dt, s.info.horizon)
}

/// 1 per trial that converged by the horizon, else 0.
fn converged(s: Side) -> Vec<f64> {
    s.col.converge.iter().map(|t| f64::from(u8::from(t.is_some()))).collect()
}

/// "+0.0012 d_u [+0.0004, +0.0020] (99.2 % interval); mean …", and what else a reader must know.
fn words_of(c: &Comparison, j: &Judged, unit: &str) -> String {
    let frozen = match j.without_frozen {
        Some(v) if v != j.verdict => format!(
            "; {} trials froze (diverged at L_div), and without them the verdict is {}",
            c.frozen.iter().filter(|&&f| f).count(),
            v.words()
        ),
        _ => String::new(),
    };
    let centres = if j.centres_disagree { "; the mean and the robust centre point different ways" } else { "" };
    format!(
        "{} ({:.1} % interval); mean {}{centres}{frozen}",
        signed_words(j.estimate, j.interval, unit),
        100.0 * (1.0 - j.level),
        signed_words(mean(&c.d), j.mean_ci, unit),
    )
}

/// Rows of the paper-vs-measured table that the experiment's cells allow; the cost claim from
/// `cost` where `bench --schemes --accuracy` measured it into the folder.
pub fn claims(exp: &Experiment, layout: &Layout, stats: &Stats, cost: Option<&[SchemeCost]>) -> Vec<Claim> {
    let mut b = Builder { exp, layout, stats, comparisons: Vec::new(), drafts: Vec::new(), families: Vec::new() };
    let pairs: Vec<(Scheme, Scheme)> = [Scheme::Eef, Scheme::Eeef]
        .iter()
        .flat_map(|&x| [Scheme::Ee, Scheme::Eee, Scheme::Ekf].map(|y| (x, y)))
        .collect();
    for (g, group) in layout.groups.iter().enumerate() {
        if group.alpha != 0.2 && group.alpha != 0.5 {
            continue;
        }
        let at = group.words();
        let present: Vec<(Scheme, Scheme, Side, Side)> =
            pairs.iter().filter_map(|&(x, y)| Some((x, y, b.side(g, x)?, b.side(g, y)?))).collect();
        // "EEF and EEEF estimate better than EE, EEE and EKF", on l_mean.
        let f = b.family(format!("closer, {at}"));
        for &(x, y, sx, sy) in &present {
            let d = b.draft(Draft {
                question: Question::Closer,
                claim: format!("{x} keeps the swarm closer to its lossless twin than {y} ({at})"),
                measured: Box::new(move |r| {
                    let (c, j) = r[0];
                    format!(
                        "l_mean {x} − {y}: Hodges–Lehmann {}; {x} closer in {} of paired trials",
                        words_of(c, j, " d_u"),
                        percent(j.p_better)
                    )
                }),
                verdict: first_verdict,
            });
            b.compare(
                (d, f),
                Metric::LMean,
                (x.to_string(), y.to_string()),
                g,
                (sx, sy),
                (&sx.col.l_mean, &sy.col.l_mean),
            );
        }
        // "... and let the swarm form its lattice faster": the restricted mean time, and the
        // fraction converged by the horizon beside it (its own family).
        let (ft, fc) = (b.family(format!("faster, {at}")), b.family(format!("converged by S, {at}")));
        for &(x, y, sx, sy) in &present {
            let horizon = sx.info.horizon;
            let d = b.draft(Draft {
                question: Question::Faster,
                claim: format!("{x} forms the lattice faster than {y} ({at})"),
                measured: Box::new(move |r| {
                    let ((c, j), (cc, jc)) = (r[0], r[1]);
                    let (nx, ny) = discordant(&cc.d);
                    format!(
                        "restricted mean time to convergence {x} − {y} (a trial that never converged counts the \
                         horizon {} s): {}; converged by the horizon: {x} alone in {nx}, {y} alone in {ny} trials, \
                         fraction {} (McNemar: {})",
                        crate::model::real::fmt_num(horizon),
                        words_of(c, j, " s"),
                        signed_words(jc.estimate, None, ""),
                        jc.verdict.words()
                    )
                }),
                verdict: first_verdict,
            });
            b.compare(
                (d, ft),
                Metric::ConvergeTime,
                (x.to_string(), y.to_string()),
                g,
                (sx, sy),
                (&time(sx), &time(sy)),
            );
            b.compare(
                (d, fc),
                Metric::Converged,
                (x.to_string(), y.to_string()),
                g,
                (sx, sy),
                (&converged(sx), &converged(sy)),
            );
        }
    }
    loss_claims(&mut b);
    let judged = judge(&b.comparisons, exp.report.family(), stats.resamples, crate::model::rng::key_of(exp.seed));
    let mut out = assemble(&b, &judged, exp.report.family(), Verdict::words);
    out.push(cost_claim(layout, cost));
    out.extend(yours(exp, layout, stats));
    out
}

/// "Larger α hurts every scheme" (each built-in scheme at α = 0.2 against itself at 0.5; A =
/// α 0.2, so supported is lower l_mean at 0.2) and "EEF is less affected by α" than EE, EEE and
/// EKF (the difference in differences), per point.
fn loss_claims(b: &mut Builder) {
    let exp = b.exp;
    let (Some(lo), Some(hi)) = (exp.alphas.iter().position(|&a| a == 0.2), exp.alphas.iter().position(|&a| a == 0.5))
    else {
        return;
    };
    for p in 0..exp.points.len() {
        let (g_lo, g_hi) = (b.layout.group(p, lo), b.layout.group(p, hi));
        let point = b.layout.groups[g_lo].point();
        let f = b.family(format!("larger α hurts, {point}α 0.2 against 0.5"));
        let claim = format!("larger α hurts every scheme ({point}α = 0.2 against 0.5)");
        // The paper's claim is about the built-in schemes; a user scheme has its own below.
        let built_in: Vec<Scheme> = exp.schemes.iter().copied().filter(|s| s.program().is_none()).collect();
        let d = b.draft(Draft {
            question: Question::Loss,
            claim,
            measured: Box::new(move |rows| {
                let named = |v: Verdict| -> Vec<String> {
                    rows.iter()
                        .filter(|r| r.1.verdict == v)
                        .map(|r| r.0.a.trim_end_matches(" at alpha 0.2").to_string())
                        .collect()
                };
                let worse = named(Verdict::Supported).len() + named(Verdict::Negligible).len();
                let mut s = format!("l_mean significantly higher at α = 0.5 for {worse} of {} schemes", rows.len());
                for (v, w) in [
                    (Verdict::Contradicted, "lower"),
                    (Verdict::Negligible, "negligibly higher"),
                    (Verdict::Equivalent, "equivalent"),
                    (Verdict::Undecided, "undecided"),
                ] {
                    let n = named(v);
                    if !n.is_empty() {
                        s += &format!("; {w}: {}", n.join(", "));
                    }
                }
                s
            }),
            verdict: weakest_verdict,
        });
        for s in built_in {
            if let (Some(sa), Some(sb)) = (b.side(g_lo, s), b.side(g_hi, s)) {
                let names = (format!("{s} at alpha 0.2"), format!("{s} at alpha 0.5"));
                b.compare((d, f), Metric::LMean, names, g_lo, (sa, sb), (&sa.col.l_mean, &sb.col.l_mean));
            }
        }
        let f = b.family(format!("eef less affected, {point}α 0.2 against 0.5"));
        for other in [Scheme::Ee, Scheme::Eee, Scheme::Ekf] {
            let sides =
                [(Scheme::Eef, g_lo), (Scheme::Eef, g_hi), (other, g_lo), (other, g_hi)].map(|(s, g)| b.side(g, s));
            let [Some(e_lo), Some(e_hi), Some(o_lo), Some(o_hi)] = sides else { continue };
            let d = b.draft(Draft {
                question: Question::Loss,
                claim: format!("eef is less affected by α than {other} ({point}α = 0.2 against 0.5)"),
                measured: Box::new(move |r| {
                    let (c, j) = r[0];
                    format!(
                        "(eef at 0.5 − eef at 0.2) − ({other} at 0.5 − {other} at 0.2) in l_mean: Hodges–Lehmann {}; \
                         eef less affected in {} of paired trials",
                        words_of(c, j, " d_u"),
                        percent(j.p_better)
                    )
                }),
                verdict: first_verdict,
            });
            let rise = |l: Side, h: Side| differences(&h.col.l_mean, &l.col.l_mean);
            let (ra, rb) = (rise(e_lo, e_hi), rise(o_lo, o_hi));
            // Frozen where any of the four froze.
            let frozen_a = Column { diverged: either(e_lo, e_hi), ..Column::default() };
            let frozen_b = Column { diverged: either(o_lo, o_hi), ..Column::default() };
            let (sa, sb) = (Side { col: &frozen_a, info: e_lo.info }, Side { col: &frozen_b, info: e_hi.info });
            b.compare((d, f), Metric::LMeanDid, ("eef".into(), other.to_string()), g_lo, (sa, sb), (&ra, &rb));
        }
    }
}

fn either(x: Side, y: Side) -> Vec<bool> {
    x.col.diverged.iter().zip(&y.col.diverged).map(|(a, b)| *a || *b).collect()
}

/// The claims from their judged comparisons.
/// `words` names a row's verdict.
fn assemble(b: &Builder, judged: &[Judged], family: Family, words: fn(Verdict) -> &'static str) -> Vec<Claim> {
    let size = |f: usize| match family {
        Family::Alpha => b.comparisons.iter().filter(|c| c.family == f).count(),
        Family::Experiment => b.comparisons.len(),
    };
    let family_words = |f: usize| match family {
        Family::Alpha => b.families[f].clone(),
        Family::Experiment => "experiment".to_string(),
    };
    b.drafts
        .iter()
        .enumerate()
        .map(|(k, draft)| {
            let rows: Vec<(&Comparison, &Judged)> =
                b.comparisons.iter().zip(judged).filter(|(c, _)| c.claim == k).collect();
            let verdict = (draft.verdict)(&rows);
            let statistic = statistic_words(&rows, |f| (family_words(f), size(f)));
            let claim_rows = rows
                .iter()
                .map(|(c, j)| claim_row(&draft.claim, c, j, (family_words(c.family), size(c.family)), words))
                .collect();
            Claim {
                question: draft.question,
                claim: draft.claim.clone(),
                measured: (draft.measured)(&rows),
                statistic,
                verdict,
                rows: claim_rows,
            }
        })
        .collect()
}

/// The test's words: its method, adjusted p and family.
fn statistic_words(rows: &[(&Comparison, &Judged)], family: impl Fn(usize) -> (String, usize)) -> String {
    let Some((c, j)) = rows.first() else { return "no comparison".into() };
    let (words, size) = family(c.family);
    let method = match c.metric {
        Metric::LMean | Metric::LMeanDid => "paired signed-rank (Pratt), Hodges–Lehmann interval",
        Metric::ConvergeTime => "paired t on the restricted times, t interval",
        Metric::Converged => "McNemar",
    };
    let p = j.holm_p.map_or("no test: every paired difference is zero".into(), |h| format!("Holm p = {}", p_words(h)));
    let margin = c.margin.map_or(String::new(), |m| format!(", margin ±{}", crate::model::real::fmt_num(m)));
    let more = if rows.len() > 1 {
        format!(
            "; {} comparisons, largest Holm p = {}",
            rows.len(),
            p_words(rows.iter().filter_map(|r| r.1.holm_p).fold(0.0, f64::max))
        )
    } else {
        String::new()
    };
    format!("{method}, {p} (family \"{words}\" of {size}){margin}{more}")
}

fn claim_row(
    claim: &str,
    c: &Comparison,
    j: &Judged,
    (family, family_size): (String, usize),
    words: fn(Verdict) -> &'static str,
) -> ClaimRow {
    ClaimRow {
        claim: claim.into(),
        point: Some(c.point),
        sweep: c.group.sweep.clone(),
        alpha: c.alpha,
        metric: c.metric.name().into(),
        a: c.a.clone(),
        b: c.b.clone(),
        estimate: j.estimate,
        ci_low: j.interval.map(|i| i.0),
        ci_high: j.interval.map(|i| i.1),
        confidence: (c.metric != Metric::Converged).then_some(1.0 - j.level),
        margin: c.margin,
        half_width: half_width(j.interval),
        trials_to_decide: (j.verdict == Verdict::Undecided)
            .then(|| trials_to_decide(c.d.len(), half_width(j.interval)?, j.estimate?, c.margin, c.target))
            .flatten(),
        mean_diff: mean(&c.d),
        mean_ci_low: j.mean_ci.map(|i| i.0),
        mean_ci_high: j.mean_ci.map(|i| i.1),
        p_better: j.p_better,
        p_better_ci_low: j.p_better_ci.map(|i| i.0),
        p_better_ci_high: j.p_better_ci.map(|i| i.1),
        p: j.p,
        holm_p: j.holm_p,
        family,
        family_size,
        frozen: c.frozen.iter().filter(|&&f| f).count() as u64,
        verdict_without_frozen: j.without_frozen.map_or(String::new(), |v| words(v).into()),
        centres_disagree: j.centres_disagree,
        verdict: words(j.verdict).into(),
    }
}

/// Half an interval's width.
fn half_width(interval: Option<(f64, f64)>) -> Option<f64> {
    interval.map(|(lo, hi)| (hi - lo) / 2.0)
}

/// The trials that would decide an undecided comparison of `n` trials whose interval has
/// half-width `w` about `estimate`, at the observed spread: n·(w/w_target)², since an
/// interval narrows as 1/√n. w_target is `target` where `[report] precision` sets one, else
/// the larger of the half-widths that would decide it: |estimate| (the interval then leaves 0
/// out) and margin − |estimate| (it then lies within the margin). An estimate: the spread,
/// the estimate and the Holm level all move with more trials.
pub fn trials_to_decide(n: usize, w: f64, estimate: f64, margin: Option<f64>, target: Option<f64>) -> Option<u64> {
    let e = estimate.abs();
    let goal = target.unwrap_or_else(|| margin.map_or(e, |m| e.max(m - e)));
    (goal > 0.0 && w > 0.0).then(|| (n as f64 * (w / goal).powi(2)).ceil() as u64)
}

/// Each user scheme against every other scheme of the experiment, per point and α, on
/// l_mean: one family of paired comparisons (A = the user scheme), judged as the claims are,
/// in words that claim nothing (closer, farther, negligible, equivalent, undecided).
fn yours(exp: &Experiment, layout: &Layout, stats: &Stats) -> Vec<Claim> {
    let mut b = Builder { exp, layout, stats, comparisons: Vec::new(), drafts: Vec::new(), families: Vec::new() };
    for &u in exp.schemes.iter().filter(|s| s.program().is_some()) {
        for (g, group) in layout.groups.iter().enumerate() {
            let Some(su) = b.side(g, u) else { continue };
            let f = b.family(format!("{u}, {}", group.words()));
            let d = b.draft(Draft {
                question: Question::Yours,
                claim: format!("{u} against every other scheme ({})", group.words()),
                measured: Box::new(move |rows| {
                    let named = |v: Verdict| {
                        let n: Vec<&str> = rows.iter().filter(|r| r.1.verdict == v).map(|r| r.0.b.as_str()).collect();
                        if n.is_empty() {
                            "none".to_string()
                        } else {
                            n.join(", ")
                        }
                    };
                    format!(
                        "{u} keeps the swarm closer to its lossless twin than {}; farther than {}; within the margin \
                         of {} (negligible) and {} (equivalent); undecided against {}",
                        named(Verdict::Supported),
                        named(Verdict::Contradicted),
                        named(Verdict::Negligible),
                        named(Verdict::Equivalent),
                        named(Verdict::Undecided)
                    )
                }),
                verdict: descriptive,
            });
            for &s in exp.schemes.iter().filter(|&&s| s != u) {
                if let Some(ss) = b.side(g, s) {
                    b.compare(
                        (d, f),
                        Metric::LMean,
                        (u.to_string(), s.to_string()),
                        g,
                        (su, ss),
                        (&su.col.l_mean, &ss.col.l_mean),
                    );
                }
            }
        }
    }
    let judged = judge(&b.comparisons, exp.report.family(), stats.resamples, crate::model::rng::key_of(exp.seed));
    assemble(&b, &judged, exp.report.family(), Verdict::compared_words)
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
            metric: "cost".into(),
            a: "eef".into(),
            b: "zoh".into(),
            estimate: ratio,
            verdict: Verdict::Descriptive.words().into(),
            ..ClaimRow::default()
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

    #[test]
    fn five_verdicts_from_significance_and_the_margin() {
        let m = Some(0.01);
        assert_eq!(Verdict::judge(true, Some(true), Some((-0.05, -0.02)), m), Verdict::Supported);
        assert_eq!(Verdict::judge(true, Some(false), Some((0.02, 0.05)), m), Verdict::Contradicted);
        assert_eq!(Verdict::judge(true, Some(true), Some((-0.005, -0.001)), m), Verdict::Negligible);
        assert_eq!(Verdict::judge(false, Some(true), Some((-0.005, 0.004)), m), Verdict::Equivalent);
        assert_eq!(Verdict::judge(false, Some(true), Some((-0.05, 0.004)), m), Verdict::Undecided);
        // An interval that reaches the margin is not within it; no margin, no equivalence.
        assert_eq!(Verdict::judge(false, None, Some((-0.01, 0.0)), m), Verdict::Undecided);
        assert_eq!(Verdict::judge(false, None, Some((0.0, 0.0)), None), Verdict::Undecided);
    }

    #[test]
    fn centres_disagree_on_opposite_sides_or_other_winners() {
        let c = Centres { robust: Some((0.1, 0.2)), mean: Some((-0.3, -0.1)) };
        assert!(c.disagree(None, None));
        let c = Centres { robust: Some((0.1, 0.2)), mean: Some((-0.3, 0.1)) };
        assert!(!c.disagree(Some((1.0, 2.0)), Some((1.0, 2.0))));
        assert!(c.disagree(Some((1.0, 2.0)), Some((3.0, 2.0))));
    }
}
