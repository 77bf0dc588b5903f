//! `summary.csv` and `pairs.csv` from `trials.csv`: per cell the per-trial columns in trial
//! order, so every comparison is paired by trial. Pairs compare the schemes of one group (one
//! point of a sweep and one α); Holm's adjustment is taken within each group, so a group's
//! verdicts do not depend on what else the experiment holds.

use crate::model::rng;
use crate::model::scheme::Scheme;
use crate::report::stats::{
    hodges_lehmann, holm, intervals, iqm, mean, median, sd, signed_rank, Job, SignedRank, Statistic, Stream,
};
use crate::report::tables::{read_each, trial_keys, Describe, GroupKey, Layout, PairRow, SummaryRow, TrialRow};
use crate::spec::Experiment;
use anyhow::Result;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

/// Kinds of bootstrap stream (`stats::Stream`). Every interval of a group (point and α)
/// resamples the group's trials with one set of indices (`id` = the group): every column,
/// scheme and paired difference sees the same resampled trials (paired, as the design is),
/// and each group is resampled on its own (stratified). A cell whose est_err column is shorter
/// (trials that lost no packet have none) resamples it with a set of its own (`id` = the cell).
const GROUP_STREAM: u32 = 8;
const EST_ERR_STREAM: u32 = 9;

/// One cell's per-trial values, in trial order.
#[derive(Clone, Default)]
pub struct Column {
    pub l_mean: Vec<f64>,
    pub l_final: Vec<f64>,
    pub est_err: Vec<f64>,
    /// The step from which the swarm stayed formed; None when it never did.
    pub converge: Vec<Option<f64>>,
    pub diverged: usize,
}

/// The statistics of an experiment's trials, and the columns they came from.
pub struct Stats {
    pub summary: Vec<SummaryRow>,
    pub pairs: Vec<PairRow>,
    pub columns: Vec<Column>,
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
        c.diverged += usize::from(s.diverge_step.is_some());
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
fn differences(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// The paired comparison of A's and B's per-trial values (lower is better), on d = a − b:
/// the signed-rank test and its rank-biserial r, the Hodges–Lehmann estimate with its
/// interval, the mean difference (descriptive), and the paired probability that A is better.
pub fn compare(a: &[f64], b: &[f64]) -> PairStats {
    paired(&differences(a, b))
}

fn paired(d: &[f64]) -> PairStats {
    let n = d.len() as u64;
    let wins = d.iter().filter(|&&v| v < 0.0).count() as u64;
    let ties = d.iter().filter(|&&v| v == 0.0).count() as u64;
    let hl = hodges_lehmann(d);
    PairStats {
        n,
        mean_diff: mean(d),
        test: signed_rank(d),
        hl: hl.map(|h| h.0),
        hl_ci: hl.and_then(|h| h.1),
        wins,
        ties,
    }
}

/// What `compare` finds.
pub struct PairStats {
    pub n: u64,
    pub mean_diff: Option<f64>,
    /// None when every difference is zero.
    pub test: Option<SignedRank>,
    pub hl: Option<f64>,
    pub hl_ci: Option<(f64, f64)>,
    pub wins: u64,
    pub ties: u64,
}

impl PairStats {
    pub fn p(&self) -> Option<f64> {
        self.test.map(|t| t.p)
    }

    /// The paired probability of improvement: the fraction of trials in which A's value is
    /// below B's, ties counted half. Paired, trial by trial, unlike rliable's P(X < Y) over
    /// independent draws of the two columns.
    pub fn p_better(&self) -> Option<f64> {
        (self.n > 0).then(|| (self.wins as f64 + 0.5 * self.ties as f64) / self.n as f64)
    }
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
    // Groups in parallel (each is resampled on its own), collected in order.
    let groups: Vec<(Vec<SummaryRow>, Vec<PairRow>)> = layout
        .groups
        .par_iter()
        .zip(all.par_chunks(schemes.len()))
        .enumerate()
        .map(|(gi, (group, cols))| group_stats(layout, schemes, gi, group, cols, resamples, key))
        .collect();
    let (summary, pairs): (Vec<_>, Vec<_>) = groups.into_iter().unzip();
    Ok(Stats { summary: summary.concat(), pairs: pairs.concat(), columns: all, resamples })
}

/// The summary rows and pairs of group `gi` (one point and α), whose cells' columns are `cols`.
fn group_stats(
    layout: &Layout,
    schemes: &[Scheme],
    gi: usize,
    group: &GroupKey,
    cols: &[Column],
    resamples: usize,
    key: [u32; 2],
) -> (Vec<SummaryRow>, Vec<PairRow>) {
    let (mut summary, mut pairs) = (Vec::new(), Vec::new());
    let iqms: Vec<f64> = cols.iter().map(|c| iqm(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
    let pair_of: Vec<(usize, usize)> = (0..cols.len()).flat_map(|a| (a + 1..cols.len()).map(move |b| (a, b))).collect();
    let d: Vec<Vec<f64>> = pair_of.iter().map(|&(a, b)| differences(&cols[a].l_mean, &cols[b].l_mean)).collect();
    // Every interval of the group on the group's one index set, in this order: per cell
    // l_mean, l_final (mean, IQM), then each pair's mean difference; est_err columns as
    // long as the group join them, the others are resampled apart.
    let trials = cols.first().map_or(0, |c| c.l_mean.len());
    let full = |c: &Column| c.est_err.len() == trials;
    let mut group_jobs: Vec<Job> = Vec::new();
    for c in cols {
        group_jobs.extend(jobs(&c.l_mean).into_iter().chain(jobs(&c.l_final)));
        if full(c) {
            group_jobs.extend(jobs(&c.est_err));
        }
    }
    group_jobs.extend(d.iter().map(|x| Job { x, statistic: Statistic::Mean }));
    let mut ci = intervals(&group_jobs, resamples, key, Stream { kind: GROUP_STREAM, id: gi as u32 }).into_iter();
    let mut two = || [ci.next().flatten(), ci.next().flatten()];
    for (k, c) in cols.iter().enumerate() {
        let converged: Vec<f64> = c.converge.iter().flatten().copied().collect();
        let trials = c.converge.len();
        let cell = layout.cell(gi, k);
        let (l_mean, l_final) = (two(), two());
        let est_err = match full(c) {
            true => two(),
            false => {
                let own = Stream { kind: EST_ERR_STREAM, id: cell as u32 };
                let v = intervals(&jobs(&c.est_err), resamples, key, own);
                [v[0], v[1]]
            }
        };
        summary.push(SummaryRow {
            cell: layout.cells[cell].clone(),
            trials: trials as u64,
            l_mean: describe(&c.l_mean, l_mean),
            l_final: describe(&c.l_final, l_final),
            est_err: describe(&c.est_err, est_err),
            converge_step_median: median(&converged),
            converged_fraction: (trials > 0).then(|| converged.len() as f64 / trials as f64),
            diverged_fraction: (trials > 0).then(|| c.diverged as f64 / trials as f64),
            rank: 1 + iqms.iter().filter(|&&m| m < iqms[k]).count(),
        });
    }
    // Each pair's tests in parallel: the Walsh averages of its differences are the group's
    // longest serial work.
    let tests: Vec<_> = d.par_iter().map(|d| paired(d)).collect();
    for (&(a, b), s) in pair_of.iter().zip(tests) {
        let ci = ci.next().flatten();
        pairs.push(PairRow {
            group: group.clone(),
            a: schemes[a],
            b: schemes[b],
            trials: s.n,
            mean_diff: s.mean_diff,
            ci_low: ci.map(|c| c.0),
            ci_high: ci.map(|c| c.1),
            hl: s.hl,
            hl_ci_low: s.hl_ci.map(|c| c.0),
            hl_ci_high: s.hl_ci.map(|c| c.1),
            p_wilcoxon: s.p(),
            p_holm: None,
            rank_biserial: s.test.map(|t| t.rank_biserial()),
            p_better: s.p_better(),
            wins: s.wins,
            ties: s.ties,
            losses: s.n - s.wins - s.ties,
        });
    }
    // Holm within the group, over the pairs that have a p-value (identical schemes have none).
    let group_pairs = &mut pairs[..];
    let defined: Vec<f64> = group_pairs.iter().filter_map(|p| p.p_wilcoxon).collect();
    let mut adjusted = holm(&defined).into_iter();
    for p in group_pairs.iter_mut().filter(|p| p.p_wilcoxon.is_some()) {
        p.p_holm = adjusted.next();
    }
    (summary, pairs)
}
