//! `swarmplc merge`: shards of one experiment combined into exactly the output of one
//! unsharded run: the same `trials.csv` rows in the same order, `curves.csv` from the shards'
//! exact accumulators merged with the parallel formula, and the statistics rebuilt.

use crate::error::InputError;
use crate::report::tables::{read_each, trial_keys, write_header, write_rows, CurveRow, Layout, Record, TrialRow};
use crate::report::ReportChoices;
use crate::run::checkpoint::{same_experiment, Accumulators, ACCUMULATORS};
use crate::run::integrity::{verify, FileRecord};
use crate::run::json::{read_json, write_json};
use crate::run::manifest::{Manifest, MergedShard, Origin, MANIFEST};
use crate::run::output::{resolve, write_atomic, write_files, Staged};
use crate::run::progress::say;
use crate::run::rebuild::read_manifest;
use crate::run::shard::Shard;
use crate::spec::Experiment;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

struct Part {
    dir: PathBuf,
    shard: Shard,
    acc: Accumulators,
    manifest: Manifest,
}

fn read_part(dir: &Path) -> Result<Part> {
    for f in [MANIFEST, ACCUMULATORS, TrialRow::FILE] {
        if !dir.join(f).is_file() {
            return Err(InputError::new(format!("{} is not a finished shard: it has no {f}", dir.display())).into());
        }
    }
    let manifest = read_manifest(dir)?;
    verify(dir, &manifest.files, &[TrialRow::FILE, ACCUMULATORS], "its manifest.json")?;
    let acc: Accumulators = read_json(&dir.join(ACCUMULATORS))?;
    let shard = acc
        .shard
        .ok_or_else(|| InputError::new(format!("{} is not a shard: it was run without --shard", dir.display())))?;
    Ok(Part { dir: dir.to_path_buf(), shard, manifest, acc })
}

/// Checks that `parts` are the shards 0..N of one experiment, each once, and sorts them.
fn check_set(parts: &mut [Part]) -> Result<(), InputError> {
    let first = &parts[0];
    for p in parts.iter().skip(1) {
        same_experiment(&format!("shard {}", p.dir.display()), &first.acc.experiment, &p.acc.experiment)?;
        if p.shard.count != first.shard.count {
            return Err(InputError::new(format!(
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
            return Err(InputError::new(format!(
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
        return Err(InputError::new(format!(
            "incomplete set: missing shard{} {} of {n}",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", ")
        )));
    }
    Ok(())
}

/// Merges the shard folders `dirs` into `target`.
/// The report is made as the first shard's was, but where `choices` say otherwise.
pub fn merge(dirs: &[PathBuf], target: &Path, force: bool, choices: ReportChoices) -> Result<PathBuf> {
    let started = SystemTime::now();
    if dirs.is_empty() {
        return Err(InputError::new("merge: give the shard folders to merge").into());
    }
    let mut parts = dirs.iter().map(|d| read_part(d)).collect::<Result<Vec<_>>>()?;
    check_set(&mut parts)?;
    let exp: Experiment =
        serde_json::from_value(parts[0].acc.experiment.clone()).context("the shards' experiment does not read back")?;
    let plan = exp.plan();
    let report = choices.over(parts[0].manifest.report);
    let out = Staged::begin(&resolve(target, "--out")?, force, false)?;
    let mut curves = parts[0].acc.curves.clone();
    for p in &parts[1..] {
        curves.merge(&p.acc.curves);
    }
    // Each shard's rows, checked against its trial range, in shard order: the rows of one run.
    let layout = Layout::new(&exp, &plan);
    write_atomic(&out.path(TrialRow::FILE), |w| {
        write_header::<TrialRow, _>(w, &layout.sweep)?;
        let mut rows = Vec::with_capacity(4096);
        for p in &parts {
            let range = p.shard.range(exp.trials);
            read_each::<TrialRow>(
                &p.dir.join(TrialRow::FILE),
                &layout.sweep,
                trial_keys(range, &layout.cells),
                |row| {
                    rows.push(row);
                    if rows.len() == rows.capacity() {
                        write_rows(w, &rows)?;
                        rows.clear();
                    }
                    Ok(())
                },
            )?;
        }
        write_rows(w, &rows)
    })?;
    write_atomic(&out.path(CurveRow::FILE), |w| curves.write(w, &layout.sweep, &layout.cells))?;
    write_files(out.stage(), &crate::report::build(out.stage(), &exp, &layout, plan.trials.clone(), report, &say)?)?;
    let acc = Accumulators {
        experiment: parts[0].acc.experiment.clone(),
        shard: None,
        first_trial: 0,
        end_trial: exp.trials,
        curves,
    };
    write_json(&out.path(ACCUMULATORS), &acc, false)?;
    let merged_from = parts
        .iter()
        .map(|p| MergedShard { dir: p.dir.display().to_string(), shard: p.shard, engine: p.manifest.engine().cloned() })
        .collect();
    let records = FileRecord::all(out.stage(), &[MANIFEST], &[])?;
    let manifest = Manifest::new(started, &exp, None, [0, exp.trials], Origin::Merge { merged_from }, report, records);
    write_json(&out.path(MANIFEST), &manifest, true)?;
    out.commit()
}
