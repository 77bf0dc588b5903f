//! `summary.csv` and `pairs.csv` from `trials.csv`: read back one α at a time (all its
//! schemes, every trial), never the whole table at once. `swarmplc report DIR` rebuilds them,
//! the figures and `report.html` without rerunning a trial.

use crate::output::write_atomic;
use crate::real::{fmt_num, fmt_opt};
use crate::stats::{bootstrap_ci, holm, iqm, mean, median, sd, wilcoxon_p};
use crate::spec::Experiment;
use anyhow::{bail, Context, Result};
use std::path::Path;

pub const DEFAULT_BOOTSTRAP: usize = 2000;

pub const SUMMARY_HEADER: &str = "alpha,scheme,trials,l_mean_mean,l_mean_sd,l_mean_median,l_mean_iqm,l_mean_ci_low,l_mean_ci_high,\
l_final_mean,l_final_sd,l_final_median,l_final_iqm,l_final_ci_low,l_final_ci_high,est_err_mean,converge_step_median,converged_fraction,rank";
pub const PAIRS_HEADER: &str =
    "alpha,scheme_a,scheme_b,trials,mean_diff,ci_low,ci_high,p_wilcoxon,p_holm,prob_improvement,wins,ties,losses";

/// One scheme's per-trial values at one α, in trial order.
#[derive(Default)]
struct Column {
    l_mean: Vec<f64>,
    l_final: Vec<f64>,
    est_err: Vec<f64>,
    converge: Vec<Option<f64>>,
}

fn read_alpha(trials_csv: &Path, alpha: f64, schemes: &[String]) -> Result<Vec<Column>> {
    let mut cols: Vec<Column> = schemes.iter().map(|_| Column::default()).collect();
    let mut r = csv::Reader::from_path(trials_csv).with_context(|| format!("cannot read {}", trials_csv.display()))?;
    for row in r.records() {
        let row = row?;
        let a: f64 = row[1].parse().context("trials.csv: alpha")?;
        if a != alpha {
            continue;
        }
        let Some(k) = schemes.iter().position(|s| s == &row[2]) else { bail!("trials.csv: unknown scheme {}", &row[2]) };
        let num = |i: usize| -> Result<Option<f64>> {
            if row[i].is_empty() {
                Ok(None)
            } else {
                Ok(Some(row[i].parse().with_context(|| format!("trials.csv: column {i}"))?))
            }
        };
        let c = &mut cols[k];
        c.l_mean.push(num(3)?.context("trials.csv: l_mean empty")?);
        c.l_final.push(num(4)?.context("trials.csv: l_final empty")?);
        if let Some(e) = num(5)? {
            c.est_err.push(e);
        }
        c.converge.push(num(7)?);
    }
    Ok(cols)
}

/// mean, sd, median, IQM, CI of one column, as six fields.
fn describe(x: &[f64], bootstrap: usize, key: [u32; 2], stream: u32) -> Vec<String> {
    let ci = bootstrap_ci(x, bootstrap, key, stream);
    [mean(x), sd(x), median(x), iqm(x), ci.map(|c| c.0), ci.map(|c| c.1)].into_iter().map(fmt_opt).collect()
}

struct PairRow {
    fields: Vec<String>,
    p: Option<f64>,
    rest: Vec<String>,
}

/// Writes `summary.csv` and `pairs.csv` of the experiment's `trials.csv` into `dir`.
pub fn write_stats(trials_csv: &Path, exp: &Experiment, dir: &Path, bootstrap: usize) -> Result<()> {
    let key = crate::rng::key_of(exp.seed);
    let schemes: Vec<String> = exp.schemes.iter().map(|s| s.to_string()).collect();
    let mut summary = vec![SUMMARY_HEADER.to_string()];
    let mut pairs: Vec<PairRow> = Vec::new();
    for (ai, &alpha) in exp.alphas.iter().enumerate() {
        let cols = read_alpha(trials_csv, alpha, &schemes)?;
        let stream = |k: usize, what: usize| ((ai * schemes.len() + k) * 4 + what) as u32;
        let means: Vec<f64> = cols.iter().map(|c| mean(&c.l_mean).unwrap_or(f64::INFINITY)).collect();
        for (k, c) in cols.iter().enumerate() {
            let rank = 1 + means.iter().filter(|&&m| m < means[k]).count();
            let converged: Vec<f64> = c.converge.iter().flatten().copied().collect();
            let mut f = vec![fmt_num(alpha), schemes[k].clone(), c.l_mean.len().to_string()];
            f.extend(describe(&c.l_mean, bootstrap, key, stream(k, 0)));
            f.extend(describe(&c.l_final, bootstrap, key, stream(k, 1)));
            f.push(fmt_opt(mean(&c.est_err)));
            f.push(fmt_opt(median(&converged)));
            f.push(fmt_opt((!c.converge.is_empty()).then(|| converged.len() as f64 / c.converge.len() as f64)));
            f.push(rank.to_string());
            summary.push(f.join(","));
        }
        for a in 0..cols.len() {
            for b in a + 1..cols.len() {
                let d: Vec<f64> = cols[a].l_mean.iter().zip(&cols[b].l_mean).map(|(x, y)| x - y).collect();
                let (wins, ties) = (d.iter().filter(|&&v| v < 0.0).count(), d.iter().filter(|&&v| v == 0.0).count());
                let ci = bootstrap_ci(&d, bootstrap, key, stream(a * cols.len() + b, 2) + 0x0010_0000);
                let n = d.len();
                pairs.push(PairRow {
                    fields: vec![fmt_num(alpha), schemes[a].clone(), schemes[b].clone(), n.to_string(), fmt_opt(mean(&d)), fmt_opt(ci.map(|c| c.0)), fmt_opt(ci.map(|c| c.1))],
                    p: wilcoxon_p(&d),
                    rest: vec![
                        fmt_opt((n > 0).then(|| (wins as f64 + 0.5 * ties as f64) / n as f64)),
                        wins.to_string(),
                        ties.to_string(),
                        (n - wins - ties).to_string(),
                    ],
                });
            }
        }
    }
    // Holm over every pair of the experiment that has a p-value (identical schemes have none).
    let defined: Vec<f64> = pairs.iter().filter_map(|p| p.p).collect();
    let mut adjusted = holm(&defined).into_iter();
    let mut lines = vec![PAIRS_HEADER.to_string()];
    for p in &pairs {
        let h = p.p.map(|_| adjusted.next().expect("one adjusted p per p"));
        let mut f = p.fields.clone();
        f.push(fmt_opt(p.p));
        f.push(fmt_opt(h));
        f.extend(p.rest.iter().cloned());
        lines.push(f.join(","));
    }
    for (name, rows) in [("summary.csv", summary), ("pairs.csv", lines)] {
        write_atomic(&dir.join(name), |w| {
            for r in &rows {
                writeln!(w, "{r}")?;
            }
            Ok(())
        })?;
    }
    Ok(())
}

/// The statistics, figures and page of the result folder `dir` (which holds `trials.csv` and
/// `curves.csv`).
pub fn write_report(dir: &Path, exp: &Experiment, bootstrap: usize) -> Result<()> {
    write_stats(&dir.join("trials.csv"), exp, dir, bootstrap)?;
    crate::page::write_page(dir, exp)
}

/// `swarmplc report DIR`: rebuilds the statistics, figures and page of a finished run from
/// its own files.
pub fn rebuild(dir: &Path, bootstrap: usize) -> Result<()> {
    let manifest: serde_json::Value = crate::provenance::read_json(&dir.join("manifest.json"))
        .map_err(|e| crate::error::InputError(format!("{} is not a swarmplc result folder: {e:#}", dir.display())))?;
    let exp: Experiment = serde_json::from_value(manifest["experiment"].clone()).context("manifest.json: experiment")?;
    write_report(dir, &exp, bootstrap)
}
