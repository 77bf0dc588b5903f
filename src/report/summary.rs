//! `summary.csv` and `pairs.csv` from `trials.csv`: per cell the per-trial columns in trial
//! order, so every comparison is paired by trial. Pairs compare the schemes of one group (one
//! point of a sweep and one α); Holm's adjustment is taken within each group, so a group's
//! verdicts do not depend on what else the experiment holds.

use crate::model::rng;
use crate::model::scheme::Scheme;
use crate::report::stats::{bootstrap, holm, iqm, mean, median, sd, wilcoxon_p, Statistic};
use crate::report::tables::{read_each, trial_keys, Describe, Layout, PairRow, SummaryRow, TrialRow};
use crate::spec::Experiment;
use anyhow::Result;
use std::ops::Range;
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

/// Counter words c0 of the bootstrap streams beyond each cell's own four (which the mean
/// intervals and the paired differences use, as they always have).
const IQM_STREAMS: u32 = 0x0020_0000;
const EST_ERR_STREAMS: u32 = 0x0030_0000;
const PAIR_STREAMS: u32 = 0x0010_0000;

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

/// mean, sd, median, IQM and the bootstrap intervals of the mean and the IQM of one column.
fn describe(x: &[f64], resamples: usize, key: [u32; 2], stream: u32) -> Describe {
    let ci = bootstrap(x, Statistic::Mean, resamples, key, stream);
    let iqm_ci = bootstrap(x, Statistic::Iqm, resamples, key, stream + IQM_STREAMS);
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

/// The paired comparison of two columns of one group on l_mean.
pub fn compare(a: &[f64], b: &[f64], resamples: usize, key: [u32; 2], stream: u32) -> PairStats {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len() as u64;
    let wins = d.iter().filter(|&&v| v < 0.0).count() as u64;
    let ties = d.iter().filter(|&&v| v == 0.0).count() as u64;
    PairStats {
        n,
        mean_diff: mean(&d),
        ci: bootstrap(&d, Statistic::Mean, resamples, key, stream),
        p: wilcoxon_p(&d),
        wins,
        ties,
    }
}

/// What `compare` finds.
pub struct PairStats {
    pub n: u64,
    pub mean_diff: Option<f64>,
    pub ci: Option<(f64, f64)>,
    pub p: Option<f64>,
    pub wins: u64,
    pub ties: u64,
}

/// The summary and paired comparisons of `trials.csv`, which holds the trials `trials` of the
/// experiment. Every bootstrap draws from its own Philox stream of the experiment's seed, so
/// the tables are reproducible.
pub fn stats(trials_csv: &Path, exp: &Experiment, trials: Range<u64>, resamples: usize) -> Result<Stats> {
    let key = rng::key_of(exp.seed);
    let layout = Layout::of(exp);
    let all = columns(trials_csv, &layout, trials)?;
    let schemes: &[Scheme] = &exp.schemes;
    let (mut summary, mut pairs) = (Vec::new(), Vec::new());
    for (gi, (group, cols)) in layout.groups.iter().zip(all.chunks(schemes.len())).enumerate() {
        let stream = |k: usize, what: usize| ((gi * schemes.len() + k) * 4 + what) as u32;
        let means: Vec<f64> = cols.iter().map(|c| mean(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
        for (k, c) in cols.iter().enumerate() {
            let converged: Vec<f64> = c.converge.iter().flatten().copied().collect();
            let trials = c.converge.len();
            let est_ci = bootstrap(&c.est_err, Statistic::Mean, resamples, key, stream(k, 0) + EST_ERR_STREAMS);
            summary.push(SummaryRow {
                cell: layout.cells[gi * schemes.len() + k].clone(),
                trials: trials as u64,
                l_mean: describe(&c.l_mean, resamples, key, stream(k, 0)),
                l_final: describe(&c.l_final, resamples, key, stream(k, 1)),
                est_err_mean: mean(&c.est_err),
                est_err_ci_low: est_ci.map(|c| c.0),
                est_err_ci_high: est_ci.map(|c| c.1),
                converge_step_median: median(&converged),
                converged_fraction: (trials > 0).then(|| converged.len() as f64 / trials as f64),
                diverged_fraction: (trials > 0).then(|| c.diverged as f64 / trials as f64),
                rank: 1 + means.iter().filter(|&&m| m < means[k]).count(),
            });
        }
        let first = pairs.len();
        for a in 0..cols.len() {
            for b in a + 1..cols.len() {
                let s = compare(
                    &cols[a].l_mean,
                    &cols[b].l_mean,
                    resamples,
                    key,
                    stream(a * cols.len() + b, 2) + PAIR_STREAMS,
                );
                pairs.push(PairRow {
                    group: group.clone(),
                    a: schemes[a],
                    b: schemes[b],
                    trials: s.n,
                    mean_diff: s.mean_diff,
                    ci_low: s.ci.map(|c| c.0),
                    ci_high: s.ci.map(|c| c.1),
                    p_wilcoxon: s.p,
                    p_holm: None,
                    prob_improvement: (s.n > 0).then(|| (s.wins as f64 + 0.5 * s.ties as f64) / s.n as f64),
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
    Ok(Stats { summary, pairs, columns: all })
}
