//! `summary.csv` and `pairs.csv` from `trials.csv`: per cell the per-trial columns in trial
//! order, so every comparison is paired by trial. Pairs compare the schemes of one group (one
//! point of a sweep and one α); Holm's adjustment is taken within each group (or over the
//! experiment, `[report] family`), so that by default a group's verdicts do not depend on what
//! else the experiment holds.

use crate::model::rng;
use crate::model::scheme::Scheme;
use crate::report::claims::{Centres, Verdict};
use crate::report::inference::{self, holm_family, km_median, mcnemar};
use crate::report::stats::{hl_interval, intervals, iqm, mean, median, sd, signed_rank, Job, Statistic, Stream};
use crate::report::tables::{
    read_each, trial_keys, Describe, GroupKey, Layout, PairRow, Proportion, SummaryRow, TrialRow,
};
use crate::spec::report::Family;
use crate::spec::Experiment;
use anyhow::Result;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

/// Kinds of bootstrap stream (`stats::Stream`). Every interval of a group (point and α)
/// resamples the group's trials with one set of indices (`id` = what the group is: `GroupInfo::id`):
/// every column, scheme and paired difference sees the same resampled trials (paired, as the
/// design is), and each group is resampled on its own (stratified). A cell whose est_err
/// column is shorter (trials that lost no packet have none) resamples it with a set of its own
/// (`id` = what the cell is).
pub const GROUP_STREAM: u32 = 8;
const EST_ERR_STREAM: u32 = 9;

/// One cell's per-trial values, in trial order.
#[derive(Clone, Default)]
pub struct Column {
    pub l_mean: Vec<f64>,
    pub l_final: Vec<f64>,
    pub est_err: Vec<f64>,
    /// The step from which the swarm stayed formed; None when it never did.
    pub converge: Vec<Option<f64>>,
    /// Whether the trial's cell diverged (and froze).
    pub diverged: Vec<bool>,
}

impl Column {
    /// The time to convergence restricted to `horizon` seconds, per trial: min(T, horizon),
    /// T = converge_step · dt (a trial that never converged counts the horizon).
    pub fn restricted_time(&self, dt: f64, horizon: f64) -> Vec<f64> {
        inference::restricted(&self.times(dt), horizon)
    }

    /// The time to convergence per trial, T = converge_step · dt (None: never converged).
    pub fn times(&self, dt: f64) -> Vec<Option<f64>> {
        self.converge.iter().map(|s| s.map(|s| s * dt)).collect()
    }

    pub fn diverged_count(&self) -> u64 {
        self.diverged.iter().filter(|&&d| d).count() as u64
    }
}

/// What the trials of a group ran at: the step, its horizon and L_div; `id`, what the group is.
#[derive(Clone, Copy, Debug)]
pub struct GroupInfo {
    pub dt: f64,
    /// (S + 1)·dt: where the time to convergence is censored.
    pub horizon: f64,
    pub diverge_limit: f64,
    pub id: u32,
}

impl GroupInfo {
    /// Group `g` of the experiment.
    pub fn of(exp: &Experiment, layout: &Layout, g: usize) -> GroupInfo {
        let point = &exp.points[layout.point_of(g)];
        let alpha = layout.groups[g].alpha;
        let id = stream_id(&(&point.swarm, &point.channel, alpha.to_bits()));
        GroupInfo {
            dt: point.swarm.dt,
            horizon: (point.swarm.steps + 1) as f64 * point.swarm.dt,
            diverge_limit: point.swarm.diverge_limit,
            id,
        }
    }
}

/// A stream id from what a thing is (its JSON, hashed), not from where it stands in the run:
/// the same cell of the same trials gets the same intervals in every experiment holding it.
fn stream_id(what: &impl serde::Serialize) -> u32 {
    use sha2::Digest;
    let json = serde_json::to_vec(what).expect("parameters serialise");
    let h = sha2::Sha256::digest(json);
    u32::from_le_bytes([h[0], h[1], h[2], h[3]])
}

/// A scheme as it is defined: its name, and a user scheme's program.
fn scheme_identity(s: Scheme) -> (String, Option<(usize, String)>) {
    (s.name().to_string(), s.program().map(|p| (p.needs, p.source.clone())))
}

/// The statistics of an experiment's trials, and the columns they came from.
pub struct Stats {
    pub summary: Vec<SummaryRow>,
    pub pairs: Vec<PairRow>,
    pub columns: Vec<Column>,
    pub groups: Vec<GroupInfo>,
    /// Bootstrap resamples of every interval (0: none was made).
    pub resamples: usize,
}

/// The most bootstrap resamples an interval may take (`--bootstrap`).
pub const MAX_BOOTSTRAP: usize = 100_000;

/// The most trials a bootstrap resamples: it counts each trial's draws in 32-bit lanes.
pub const MAX_BOOTSTRAP_TRIALS: u64 = i32::MAX as u64;

/// What the intervals are, for the page and the captions.
pub fn interval_words(resamples: usize) -> String {
    match resamples {
        0 => "no intervals (made with --bootstrap 0)".into(),
        b => format!("95 % percentile-bootstrap intervals ({b} resamples)"),
    }
}

/// Every cell's column of the trials `trials` in `trials.csv`.
pub fn columns(trials_csv: &Path, layout: &Layout, trials: Range<u64>) -> Result<Vec<Column>> {
    let mut cols = vec![Column::default(); layout.cells.len()];
    let mut k = 0;
    read_each::<TrialRow>(trials_csv, &layout.sweep, trial_keys(trials, &layout.cells), |r| {
        let (c, s) = (&mut cols[k % layout.cells.len()], &r.summary);
        c.l_mean.push(s.l_mean);
        c.l_final.push(s.l_final);
        c.est_err.extend(s.est_err_mean);
        c.converge.push(s.converge_step.map(|s| s as f64));
        c.diverged.push(s.diverge_step.is_some());
        k += 1;
        Ok(())
    })?;
    Ok(cols)
}

/// The bootstrap jobs of one column: its mean and its IQM.
fn jobs(x: &[f64]) -> [Job<'_>; 2] {
    [Job { x, statistic: Statistic::Mean }, Job { x, statistic: Statistic::Iqm }]
}

type Interval = Option<(f64, f64)>;

/// mean, sd, median, IQM of one column, with the bootstrap intervals of its mean and IQM.
fn describe(x: &[f64], [ci, iqm_ci]: [Interval; 2]) -> Describe {
    Describe {
        mean: mean(x),
        sd: sd(x),
        median: median(x),
        iqm: iqm(x),
        ci_low: ci.map(|c| c.0),
        ci_high: ci.map(|c| c.1),
        iqm_ci_low: iqm_ci.map(|c| c.0),
        iqm_ci_high: iqm_ci.map(|c| c.1),
    }
}

/// The paired differences d = a − b.
pub fn differences(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// Per trial, 1 where d < 0 (A better), ½ where d = 0, 0 where d > 0: its mean is the paired
/// probability of improvement, and its bootstrap the interval of that.
pub fn better_indicator(d: &[f64]) -> Vec<f64> {
    d.iter()
        .map(|&v| {
            if v < 0.0 {
                1.0
            } else if v == 0.0 {
                0.5
            } else {
                0.0
            }
        })
        .collect()
}

/// The paired probability of improvement: the fraction of trials in which A's value is below
/// B's, ties counted half. Paired, trial by trial, unlike rliable's P(X < Y) over independent
/// draws of the two columns.
pub fn p_better(d: &[f64]) -> Option<f64> {
    mean(&better_indicator(d))
}

/// The summary and paired comparisons of `trials.csv`, which holds the trials `trials` of the
/// experiment. Every bootstrap draws from its own Philox stream of the experiment's seed, so
/// the tables are reproducible.
pub fn stats(
    trials_csv: &Path,
    exp: &Experiment,
    layout: &Layout,
    trials: Range<u64>,
    resamples: usize,
) -> Result<Stats> {
    let key = rng::key_of(exp.seed);
    let all = columns(trials_csv, layout, trials)?;
    let schemes: &[Scheme] = &exp.schemes;
    let info: Vec<GroupInfo> = (0..layout.groups.len()).map(|g| GroupInfo::of(exp, layout, g)).collect();
    // Groups in parallel (each is resampled on its own), collected in order.
    let groups: Vec<(Vec<SummaryRow>, Vec<PairRow>)> = layout
        .groups
        .par_iter()
        .zip(all.par_chunks(schemes.len()))
        .enumerate()
        .map(|(gi, (group, cols))| group_stats(layout, schemes, gi, group, cols, resamples, key, &info[gi]))
        .collect();
    let (summary, pairs): (Vec<_>, Vec<_>) = groups.into_iter().unzip();
    let mut pairs = pairs.concat();
    judge_pairs(&mut pairs, &all, exp, layout);
    Ok(Stats { summary: summary.concat(), pairs, columns: all, groups: info, resamples })
}

/// The pairs (A, B), A before B, of `n` schemes: the order of a group's rows in pairs.csv.
fn pair_order(n: usize) -> Vec<(usize, usize)> {
    (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b))).collect()
}

/// The pairs' Holm levels (per group, or over the experiment), each pair's Hodges–Lehmann
/// interval at its level and its verdict with the l_mean margin.
fn judge_pairs(pairs: &mut [PairRow], all: &[Column], exp: &Experiment, layout: &Layout) {
    let order = pair_order(exp.schemes.len());
    if order.is_empty() {
        return;
    }
    let p: Vec<Option<f64>> = pairs.iter().map(|r| r.p_wilcoxon).collect();
    let judged: Vec<(f64, Option<f64>)> = match exp.report.family() {
        Family::Alpha => p.chunks(order.len()).flat_map(holm_family).collect(),
        Family::Experiment => holm_family(&p),
    };
    let margin = exp.report.margin.l_mean();
    // Each pair's Walsh averages in parallel: the longest serial work of the statistics.
    pairs.par_chunks_mut(order.len()).zip(judged.par_chunks(order.len())).enumerate().for_each(
        |(g, (rows, judged))| {
            for ((r, &(a, b)), &(level, adjusted)) in rows.iter_mut().zip(&order).zip(judged) {
                let (ca, cb) = (&all[layout.cell(g, a)].l_mean, &all[layout.cell(g, b)].l_mean);
                let hl = hl_interval(&differences(ca, cb), level);
                let interval = hl.and_then(|h| h.1);
                let significant = r.p_wilcoxon.is_some_and(|p| p < level);
                // The test's direction: W⁺ < W⁻, A closer.
                let a_better = r.rank_biserial.map(|rb| rb < 0.0);
                r.hl = hl.map(|h| h.0);
                r.hl_ci_low = interval.map(|c| c.0);
                r.hl_ci_high = interval.map(|c| c.1);
                r.hl_confidence = Some(1.0 - level);
                r.p_holm = adjusted;
                r.margin = margin;
                r.verdict = Verdict::judge(significant, a_better, interval, Some(margin)).compared_words().into();
                let centres = Centres { robust: interval, mean: r.ci_low.zip(r.ci_high) };
                r.centres_disagree = centres.disagree(iqm(ca).zip(iqm(cb)), mean(ca).zip(mean(cb)));
            }
        },
    );
}

/// The summary rows and pairs of group `gi` (one point and α), whose cells' columns are `cols`;
/// the pairs' Hodges–Lehmann intervals and verdicts wait for their Holm levels (`judge_pairs`).
#[allow(clippy::too_many_arguments)]
fn group_stats(
    layout: &Layout,
    schemes: &[Scheme],
    gi: usize,
    group: &GroupKey,
    cols: &[Column],
    resamples: usize,
    key: [u32; 2],
    info: &GroupInfo,
) -> (Vec<SummaryRow>, Vec<PairRow>) {
    let (mut summary, mut pairs) = (Vec::new(), Vec::new());
    let iqms: Vec<f64> = cols.iter().map(|c| iqm(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
    let pair_of = pair_order(cols.len());
    let d: Vec<Vec<f64>> = pair_of.iter().map(|&(a, b)| differences(&cols[a].l_mean, &cols[b].l_mean)).collect();
    let better: Vec<Vec<f64>> = d.iter().map(|d| better_indicator(d)).collect();
    let restricted: Vec<Vec<f64>> = cols.iter().map(|c| c.restricted_time(info.dt, info.horizon)).collect();
    // Every interval of the group on the group's one index set, in this order: per cell
    // l_mean, l_final (mean, IQM), the restricted time's mean, then each pair's mean difference
    // and probability of improvement; est_err columns as long as the group join them, the others
    // are resampled apart.
    let trials = cols.first().map_or(0, |c| c.l_mean.len());
    let full = |c: &Column| c.est_err.len() == trials;
    let mut group_jobs: Vec<Job> = Vec::new();
    for (c, r) in cols.iter().zip(&restricted) {
        group_jobs.extend(jobs(&c.l_mean).into_iter().chain(jobs(&c.l_final)));
        group_jobs.push(Job { x: r, statistic: Statistic::Mean });
        if full(c) {
            group_jobs.extend(jobs(&c.est_err));
        }
    }
    for (d, w) in d.iter().zip(&better) {
        group_jobs.push(Job { x: d, statistic: Statistic::Mean });
        group_jobs.push(Job { x: w, statistic: Statistic::Mean });
    }
    let mut ci = intervals(&group_jobs, resamples, key, Stream { kind: GROUP_STREAM, id: info.id }).into_iter();
    let mut next = || ci.next().flatten();
    for (k, c) in cols.iter().enumerate() {
        let trials = c.converge.len() as u64;
        let cell = layout.cell(gi, k);
        let (l_mean, l_final) = ([next(), next()], [next(), next()]);
        let rmst_ci = next();
        let est_err = match full(c) {
            true => [next(), next()],
            false => {
                let id = stream_id(&(info.id, scheme_identity(schemes[k])));
                let v = intervals(&jobs(&c.est_err), resamples, key, Stream { kind: EST_ERR_STREAM, id });
                [v[0], v[1]]
            }
        };
        let converged = c.converge.iter().flatten().count() as u64;
        summary.push(SummaryRow {
            cell: layout.cells[cell].clone(),
            trials,
            l_mean: describe(&c.l_mean, l_mean),
            l_final: describe(&c.l_final, l_final),
            est_err: describe(&c.est_err, est_err),
            converged: Proportion::of(converged, trials),
            horizon: info.horizon,
            rmst: mean(&restricted[k]),
            rmst_ci_low: rmst_ci.map(|c| c.0),
            rmst_ci_high: rmst_ci.map(|c| c.1),
            km_median: km_median(&c.times(info.dt), info.horizon),
            diverge_limit: info.diverge_limit,
            diverged_trials: c.diverged_count(),
            diverged: Proportion::of(c.diverged_count(), trials),
            rank: 1 + iqms.iter().filter(|&&m| m < iqms[k]).count(),
        });
    }
    for (&(a, b), d) in pair_of.iter().zip(&d) {
        let (mean_ci, better_ci) = (next(), next());
        let test = signed_rank(d);
        let (wins, ties) =
            (d.iter().filter(|&&v| v < 0.0).count() as u64, d.iter().filter(|&&v| v == 0.0).count() as u64);
        let (da, db) = (&cols[a].diverged, &cols[b].diverged);
        let only = |x: &[bool], y: &[bool]| x.iter().zip(y).filter(|(p, q)| **p && !**q).count() as u64;
        pairs.push(PairRow {
            group: group.clone(),
            a: schemes[a],
            b: schemes[b],
            trials: d.len() as u64,
            mean_diff: mean(d),
            ci_low: mean_ci.map(|c| c.0),
            ci_high: mean_ci.map(|c| c.1),
            hl: None,
            hl_ci_low: None,
            hl_ci_high: None,
            hl_confidence: None,
            p_wilcoxon: test.map(|t| t.p),
            p_holm: None,
            rank_biserial: test.map(|t| t.rank_biserial()),
            p_better: p_better(d),
            p_better_ci_low: better_ci.map(|c| c.0),
            p_better_ci_high: better_ci.map(|c| c.1),
            wins,
            ties,
            losses: d.len() as u64 - wins - ties,
            margin: 0.0,
            verdict: String::new(),
            centres_disagree: false,
            diverged_a: cols[a].diverged_count(),
            diverged_b: cols[b].diverged_count(),
            p_mcnemar_diverged: mcnemar(only(da, db), only(db, da)),
        });
    }
    (summary, pairs)
}
