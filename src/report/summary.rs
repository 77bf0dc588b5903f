//! `summary.csv` and `pairs.csv` from `trials.csv`: per cell the per-trial columns in trial
//! order, so every comparison is paired by trial.

use crate::model::rng;
use crate::model::scheme::Scheme;
use crate::report::stats::{bootstrap_ci, holm, iqm, mean, median, sd, wilcoxon_p};
use crate::report::tables::{read_each, trial_keys, CellKey, Describe, PairRow, SummaryRow, TrialRow};
use crate::spec::Experiment;
use anyhow::Result;
use std::ops::Range;
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

/// One cell's per-trial values, in trial order.
#[derive(Clone, Default)]
struct Column {
    l_mean: Vec<f64>,
    l_final: Vec<f64>,
    est_err: Vec<f64>,
    converge: Vec<Option<f64>>,
    diverged: usize,
}

/// The statistics of an experiment's trials.
pub struct Stats {
    pub summary: Vec<SummaryRow>,
    pub pairs: Vec<PairRow>,
}

/// The cells of the experiment as the tables label them, in plan order.
pub fn cell_keys(exp: &Experiment) -> Vec<CellKey> {
    exp.plan().cells.iter().map(|c| CellKey { alpha: c.alpha, scheme: c.scheme }).collect()
}

fn columns(trials_csv: &Path, exp: &Experiment, trials: Range<u64>) -> Result<Vec<Column>> {
    let cells = cell_keys(exp);
    let mut cols = vec![Column::default(); cells.len()];
    let mut k = 0;
    read_each::<TrialRow>(trials_csv, trial_keys(trials, &cells), |r| {
        let (c, s) = (&mut cols[k % cells.len()], &r.summary);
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

/// mean, sd, median, IQM and bootstrap interval of one column.
fn describe(x: &[f64], bootstrap: usize, key: [u32; 2], stream: u32) -> Describe {
    let ci = bootstrap_ci(x, bootstrap, key, stream);
    Describe {
        mean: mean(x),
        sd: sd(x),
        median: median(x),
        iqm: iqm(x),
        ci_low: ci.map(|c| c.0),
        ci_high: ci.map(|c| c.1),
    }
}

/// The summary and paired comparisons of `trials.csv`, which holds the trials `trials` of the
/// experiment. Every bootstrap draws from its own Philox stream of the experiment's seed, so
/// the tables are reproducible.
pub fn stats(trials_csv: &Path, exp: &Experiment, trials: Range<u64>, bootstrap: usize) -> Result<Stats> {
    let key = rng::key_of(exp.seed);
    let all = columns(trials_csv, exp, trials)?;
    let schemes: &[Scheme] = &exp.schemes;
    let (mut summary, mut pairs) = (Vec::new(), Vec::new());
    for (ai, (&alpha, cols)) in exp.alphas.iter().zip(all.chunks(schemes.len())).enumerate() {
        let stream = |k: usize, what: usize| ((ai * schemes.len() + k) * 4 + what) as u32;
        let means: Vec<f64> = cols.iter().map(|c| mean(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
        for (k, c) in cols.iter().enumerate() {
            let converged: Vec<f64> = c.converge.iter().flatten().copied().collect();
            summary.push(SummaryRow {
                cell: CellKey { alpha, scheme: schemes[k] },
                trials: c.l_mean.len() as u64,
                l_mean: describe(&c.l_mean, bootstrap, key, stream(k, 0)),
                l_final: describe(&c.l_final, bootstrap, key, stream(k, 1)),
                est_err_mean: mean(&c.est_err),
                converge_step_median: median(&converged),
                converged_fraction: (!c.converge.is_empty()).then(|| converged.len() as f64 / c.converge.len() as f64),
                diverged_fraction: (!c.converge.is_empty()).then(|| c.diverged as f64 / c.converge.len() as f64),
                rank: 1 + means.iter().filter(|&&m| m < means[k]).count(),
            });
        }
        for a in 0..cols.len() {
            for b in a + 1..cols.len() {
                let d: Vec<f64> = cols[a].l_mean.iter().zip(&cols[b].l_mean).map(|(x, y)| x - y).collect();
                let n = d.len() as u64;
                let wins = d.iter().filter(|&&v| v < 0.0).count() as u64;
                let ties = d.iter().filter(|&&v| v == 0.0).count() as u64;
                let ci = bootstrap_ci(&d, bootstrap, key, stream(a * cols.len() + b, 2) + 0x0010_0000);
                pairs.push(PairRow {
                    alpha,
                    a: schemes[a],
                    b: schemes[b],
                    trials: n,
                    mean_diff: mean(&d),
                    ci_low: ci.map(|c| c.0),
                    ci_high: ci.map(|c| c.1),
                    p_wilcoxon: wilcoxon_p(&d),
                    p_holm: None,
                    prob_improvement: (n > 0).then(|| (wins as f64 + 0.5 * ties as f64) / n as f64),
                    wins,
                    ties,
                    losses: n - wins - ties,
                });
            }
        }
    }
    // Holm over every pair of the experiment that has a p-value (identical schemes have none).
    let defined: Vec<f64> = pairs.iter().filter_map(|p| p.p_wilcoxon).collect();
    let mut adjusted = holm(&defined).into_iter();
    for p in pairs.iter_mut().filter(|p| p.p_wilcoxon.is_some()) {
        p.p_holm = adjusted.next();
    }
    Ok(Stats { summary, pairs })
}
