//! `summary.csv` and `pairs.csv` from `trials.csv`: per cell the per-trial columns in trial
//! order, so every comparison is paired by trial. Pairs compare the schemes of one group (one
//! point of a sweep and one α); Holm's adjustment is taken within each group, so a group's
//! verdicts do not depend on what else the experiment holds.

use crate::model::rng;
use crate::model::scheme::Scheme;
use crate::report::stats::{
    bootstrap, hodges_lehmann, holm, iqm, mean, median, sd, signed_rank, SignedRank, Statistic, Stream,
};
use crate::report::tables::{read_each, trial_keys, Describe, Layout, PairRow, SummaryRow, TrialRow};
use crate::spec::Experiment;
use anyhow::Result;
use std::ops::Range;
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

/// Kinds of bootstrap stream (`stats::Stream`). A column's intervals resample the trials of
/// its group (point and α) with one stream per group and statistic, the same for every scheme
/// of the group: the intervals of a group are paired (every scheme sees the same resampled
/// trials) and stratified (each group resampled on its own). The mean difference of each row
/// of pairs.csv has a stream of its own (`id` = its row).
const L_MEAN_STREAM: u32 = 0;
const L_FINAL_STREAM: u32 = 2;
const EST_ERR_STREAM: u32 = 4;
/// A column's IQM: its mean's kind + 1.
const IQM_OFFSET: u32 = 1;
const PAIR_STREAM: u32 = 6;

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

/// mean, sd, median, IQM and the bootstrap intervals of the mean and the IQM of one column;
/// `stream` is the mean's, the IQM's kind follows it.
fn describe(x: &[f64], resamples: usize, key: [u32; 2], stream: Stream) -> Describe {
    let ci = bootstrap(x, Statistic::Mean, resamples, key, stream);
    let iqm_stream = Stream { kind: stream.kind + IQM_OFFSET, ..stream };
    let iqm_ci = bootstrap(x, Statistic::Iqm, resamples, key, iqm_stream);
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

/// The paired comparison of A's and B's per-trial values (lower is better), on d = a − b:
/// the signed-rank test and its rank-biserial r, the Hodges–Lehmann estimate with its
/// interval, the mean difference (descriptive) with a bootstrap interval from `stream`
/// (none when `resamples` is 0), and the paired probability that A is better.
pub fn compare(a: &[f64], b: &[f64], resamples: usize, key: [u32; 2], stream: Stream) -> PairStats {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len() as u64;
    let wins = d.iter().filter(|&&v| v < 0.0).count() as u64;
    let ties = d.iter().filter(|&&v| v == 0.0).count() as u64;
    let hl = hodges_lehmann(&d);
    PairStats {
        n,
        mean_diff: mean(&d),
        ci: bootstrap(&d, Statistic::Mean, resamples, key, stream),
        test: signed_rank(&d),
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
    pub ci: Option<(f64, f64)>,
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
    let (mut summary, mut pairs) = (Vec::new(), Vec::new());
    for (gi, (group, cols)) in layout.groups.iter().zip(all.chunks(schemes.len())).enumerate() {
        let stream = |kind: u32| Stream { kind, id: gi as u32 };
        let iqms: Vec<f64> = cols.iter().map(|c| iqm(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
        for (k, c) in cols.iter().enumerate() {
            let converged: Vec<f64> = c.converge.iter().flatten().copied().collect();
            let trials = c.converge.len();
            summary.push(SummaryRow {
                cell: layout.cells[layout.cell(gi, k)].clone(),
                trials: trials as u64,
                l_mean: describe(&c.l_mean, resamples, key, stream(L_MEAN_STREAM)),
                l_final: describe(&c.l_final, resamples, key, stream(L_FINAL_STREAM)),
                est_err: describe(&c.est_err, resamples, key, stream(EST_ERR_STREAM)),
                converge_step_median: median(&converged),
                converged_fraction: (trials > 0).then(|| converged.len() as f64 / trials as f64),
                diverged_fraction: (trials > 0).then(|| c.diverged as f64 / trials as f64),
                rank: 1 + iqms.iter().filter(|&&m| m < iqms[k]).count(),
            });
        }
        let first = pairs.len();
        for a in 0..cols.len() {
            for b in a + 1..cols.len() {
                let id = pairs.len() as u32;
                let s = compare(&cols[a].l_mean, &cols[b].l_mean, resamples, key, Stream { kind: PAIR_STREAM, id });
                pairs.push(PairRow {
                    group: group.clone(),
                    a: schemes[a],
                    b: schemes[b],
                    trials: s.n,
                    mean_diff: s.mean_diff,
                    ci_low: s.ci.map(|c| c.0),
                    ci_high: s.ci.map(|c| c.1),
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
        }
        // Holm within the group, over the pairs that have a p-value (identical schemes have none).
        let group_pairs = &mut pairs[first..];
        let defined: Vec<f64> = group_pairs.iter().filter_map(|p| p.p_wilcoxon).collect();
        let mut adjusted = holm(&defined).into_iter();
        for p in group_pairs.iter_mut().filter(|p| p.p_wilcoxon.is_some()) {
            p.p_holm = adjusted.next();
        }
    }
    Ok(Stats { summary, pairs, columns: all, resamples })
}
