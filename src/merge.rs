//! `swarmplc merge`: shards of one experiment combined into exactly the output of one
//! unsharded run: the same `trials.csv` rows in the same order, `curves.csv` from the shards'
//! exact accumulators merged with the parallel formula, and the statistics rebuilt.

use crate::error::InputError;
use crate::output::{write_atomic, Staged};
use crate::plan::{Plan, Shard};
use crate::provenance::{read_json, same_experiment, Accumulators, ACCUMULATORS};
use crate::spec::Experiment;
use crate::tables::write_curves;
use anyhow::{Context, Result};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

struct Part {
    dir: PathBuf,
    shard: Shard,
    acc: Accumulators,
    manifest: serde_json::Value,
}

fn read_part(dir: &Path) -> Result<Part> {
    for f in ["manifest.json", ACCUMULATORS, "trials.csv"] {
        if !dir.join(f).is_file() {
            return Err(InputError(format!("{} is not a finished shard: it has no {f}", dir.display())).into());
        }
    }
    let acc: Accumulators = read_json(&dir.join(ACCUMULATORS))?;
    let shard = acc.shard.ok_or_else(|| InputError(format!("{} is not a shard: it was run without --shard", dir.display())))?;
    Ok(Part { dir: dir.to_path_buf(), shard, manifest: read_json(&dir.join("manifest.json"))?, acc })
}

/// Checks that `parts` are the shards 0..N of one experiment, each once, and sorts them.
fn check_set(parts: &mut [Part]) -> Result<(), InputError> {
    let first = &parts[0];
    for p in parts.iter().skip(1) {
        same_experiment(&format!("shard {}", p.dir.display()), &first.acc.experiment, &p.acc.experiment)?;
        if p.shard.count != first.shard.count {
            return Err(InputError(format!(
                "{} is shard {} of {}, but {} is of {}: shards of different splits do not merge",
                p.dir.display(),
                p.shard.index,
                p.shard.count,
                first.dir.display(),
                first.shard.count
            )));
        }
    }
    parts.sort_by_key(|p| p.shard.index);
    for w in parts.windows(2) {
        if w[0].shard.index == w[1].shard.index {
            return Err(InputError(format!(
                "shard {} of {} is given twice ({} and {}): shards overlap",
                w[0].shard.index,
                w[0].shard.count,
                w[0].dir.display(),
                w[1].dir.display()
            )));
        }
    }
    let n = parts[0].shard.count;
    let have: Vec<u64> = parts.iter().map(|p| p.shard.index).collect();
    let missing: Vec<String> = (0..n).filter(|k| !have.contains(k)).map(|k| k.to_string()).collect();
    if !missing.is_empty() {
        return Err(InputError(format!("incomplete set: missing shard{} {} of {n}", if missing.len() > 1 { "s" } else { "" }, missing.join(", "))));
    }
    Ok(())
}

/// Merges the shard folders `dirs` into `target`.
pub fn merge(dirs: &[PathBuf], target: &Path, force: bool, bootstrap: usize) -> Result<PathBuf> {
    if dirs.is_empty() {
        return Err(InputError::new("merge: give the shard folders to merge").into());
    }
    let mut parts = dirs.iter().map(|d| read_part(d)).collect::<Result<Vec<_>>>()?;
    check_set(&mut parts)?;
    let exp: Experiment = serde_json::from_value(parts[0].acc.experiment.clone()).context("the shards' experiment does not read back")?;
    let plan = Plan::new(&exp);
    let out = Staged::begin(target, force, false)?;
    let mut curves = parts[0].acc.curves.clone();
    for p in &parts[1..] {
        curves.merge(&p.acc.curves);
    }
    write_atomic(&out.path("trials.csv"), |w| {
        for (k, p) in parts.iter().enumerate() {
            let f = std::fs::File::open(p.dir.join("trials.csv"))?;
            // Every shard starts with the header; the merged table keeps the first.
            for line in BufReader::new(f).lines().skip(usize::from(k > 0)) {
                writeln!(w, "{}", line?)?;
            }
        }
        Ok(())
    })?;
    write_atomic(&out.path("curves.csv"), |w| write_curves(w, &plan, &curves))?;
    crate::report::write_report(out.stage(), &exp, bootstrap)?;
    let acc = Accumulators { experiment: parts[0].acc.experiment.clone(), shard: None, first_trial: 0, end_trial: exp.trials, curves };
    write_atomic(&out.path(ACCUMULATORS), |w| Ok(serde_json::to_writer(w, &acc)?))?;
    let merged_from: Vec<serde_json::Value> = parts
        .iter()
        .map(|p| serde_json::json!({ "dir": p.dir.display().to_string(), "shard": p.shard, "engine": p.manifest["engine"] }))
        .collect();
    let manifest = serde_json::json!({
        "swarmplc_version": env!("CARGO_PKG_VERSION"),
        "experiment": parts[0].acc.experiment,
        "seed": exp.seed,
        "trials": exp.trials,
        "shard": null,
        "trial_range": [0, exp.trials],
        "merged_from": merged_from,
        "files": ["trials.csv", "curves.csv", "summary.csv", "pairs.csv", "report.html", ACCUMULATORS, "manifest.json"],
    });
    write_atomic(&out.path("manifest.json"), |w| Ok(serde_json::to_writer_pretty(w, &manifest)?))?;
    out.commit()
}
