//! The shipped Slurm script on a real cluster (`.ci/slurm-up` starts a one-node one in CI):
//! a small sweep that diverges at α = 0.9, in 3 shards, merged by the dependent job, must be
//! the unsharded run byte for byte, and a requeued task of a complete shard succeeds without
//! recomputing. Fails under CI=true when no cluster answers; skips with a
//! notice elsewhere.

mod common;
use common::{notice, swarmplc};

use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const EXP: &str =
    "name = \"sweep\"\ntrials = 24\nschemes = [\"zoh\", \"linear\", \"eef\"]\n[channel]\nalpha = [0.2, 0.5, 0.9]\n";

/// Whether a Slurm node is up and idle.
fn cluster() -> bool {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("idle"));
    match (up, std::env::var("CI").as_deref() == Ok("true")) {
        (true, _) => true,
        (false, true) => panic!("CI=true and no Slurm node answers (.ci/slurm-up starts one)"),
        (false, false) => {
            notice("the_shipped_sbatch_script_merges_to_the_unsharded_run: skipped: no Slurm cluster (run .ci/slurm-up as root)");
            false
        }
    }
}

/// Waits until none of `jobs` is queued or running.
fn wait_for(jobs: &[&str]) {
    let start = Instant::now();
    loop {
        let o = Command::new("squeue").args(["-h", "-o", "%i", "-j", &jobs.join(",")]).output().unwrap();
        if String::from_utf8_lossy(&o.stdout).trim().is_empty() {
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(600), "jobs {jobs:?} still queued after 10 minutes");
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn logs(dir: &Path) -> String {
    let mut all = String::new();
    for e in fs::read_dir(dir.join("results")).into_iter().flatten().flatten() {
        if e.file_name().to_string_lossy().ends_with(".out") {
            all += &format!("--- {}\n{}", e.path().display(), fs::read_to_string(e.path()).unwrap_or_default());
        }
    }
    all
}

#[test]
fn the_shipped_sbatch_script_merges_to_the_unsharded_run() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("sweep.toml"), EXP).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/slurm/alpha_sweep.sbatch");
    // The script with the sweep's settings, run by `program` (bash, or sbatch for one task).
    let script_by = |program: &str, args: &[&str]| {
        Command::new(program)
            .args(args)
            .arg(script)
            .current_dir(d)
            .env("SHARDS", "3")
            .env("EXPERIMENT", "sweep.toml")
            .env("SWARMPLC", env!("CARGO_BIN_EXE_swarmplc"))
            .output()
            .unwrap()
    };
    let o = script_by("bash", &[]);
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{said}{}", String::from_utf8_lossy(&o.stderr));
    // "submitted array job A (…) and merge job M (…)"
    let id = |after: &str| -> String {
        let rest = said.split(after).nth(1).unwrap_or_else(|| panic!("no {after:?} in {said:?}"));
        rest.chars().take_while(char::is_ascii_digit).collect()
    };
    let (array, merge) = (id("array job "), id("merge job "));
    assert!(!array.is_empty() && !merge.is_empty(), "{said}");
    wait_for(&[&array, &merge]);
    let merged = d.join("results/sweep");
    assert!(merged.join("manifest.json").is_file(), "the merge job wrote nothing:\n{}", logs(d));
    let o = swarmplc(d, &["run", "sweep.toml", "--quiet", "--backend", "cpu", "--out", "whole"]);
    assert!(o.status.success());
    for f in ["trials.csv", "summary.csv", "pairs.csv"] {
        assert!(
            fs::read(merged.join(f)).unwrap() == fs::read(d.join("whole").join(f)).unwrap(),
            "{f} differs:\n{}",
            logs(d)
        );
    }
    let rows = common::trials_of(&merged);
    assert!(rows.iter().any(|r| r.summary.diverge_step.is_some()), "the sweep diverges at α = 0.9");
    // A requeued task whose shard is complete succeeds without recomputing, so a dependent
    // merge would run.
    let shard = d.join("results/sweep.shard-0-of-3/manifest.json");
    let before = fs::read(&shard).unwrap();
    let o = script_by("sbatch", &["--wait", "--array=0", "--export=ALL"]);
    assert!(o.status.success(), "the rerun failed: {}{}", String::from_utf8_lossy(&o.stderr), logs(d));
    assert_eq!(fs::read(&shard).unwrap(), before, "the complete shard is left as it was");
}
