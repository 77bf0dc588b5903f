//! Shards, merge, resume and faults, through the binary: no split or interruption may lose or
//! change a trial.

mod common;
use common::{bin, curves_of, first_error_line, swarmplc, trials_of};

use std::fs;
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const EXP: &str = "name = \"sw\"\ntrials = 45\nschemes = [\"zoh\", \"eef\", \"ekf\"]\n[swarm]\nsteps = 50\n[channel]\nalpha = [0.2, 0.5]\n";

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("sw.toml"), EXP).unwrap();
    dir
}

fn read(dir: &Path, f: &str) -> String {
    fs::read_to_string(dir.join(f)).unwrap()
}

/// Every number of two curves tables within `rel` relative; keys and counts exact.
fn curves_close(a: &Path, b: &Path, rel: f64) {
    let (a, b) = (curves_of(a), curves_of(b));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x.cell, x.step, x.trials),
            (&y.cell, y.step, y.trials),
            "alpha, scheme, step and trial count are exact"
        );
        for (u, v) in [
            (x.l_mean, y.l_mean),
            (x.l_sd, y.l_sd),
            (x.l_sem, y.l_sem),
            (x.est_err_mean, y.est_err_mean),
            (x.form_err_mean, y.form_err_mean),
        ] {
            match (u, v) {
                (Some(u), Some(v)) => assert!((u - v).abs() <= rel * v.abs(), "{u} vs {v}"),
                _ => assert_eq!(u, v),
            }
        }
    }
}

#[test]
fn four_shards_merge_into_the_unsharded_run() {
    let dir = setup();
    let d = dir.path();
    ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu"]));
    for k in 0..4 {
        ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--shard", &format!("{k}/4")]));
    }
    // Shard 1 of 4 of 45 trials holds trials 11..=21.
    let trials: Vec<u64> = trials_of(&d.join("results/sw.shard-1-of-4")).iter().map(|r| r.trial).collect();
    assert_eq!((trials.first(), trials.last(), trials.len()), (Some(&11), Some(&21), 11 * 6));
    // Shards given in any order.
    let shards: Vec<String> = [2, 0, 3, 1].iter().map(|k| format!("results/sw.shard-{k}-of-4")).collect();
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", "merged"]);
    ok(&swarmplc(d, &args));
    assert_eq!(read(d, "merged/trials.csv"), read(d, "results/sw/trials.csv"), "the same rows in the same order");
    curves_close(&d.join("merged"), &d.join("results/sw"), 1e-12);
    let m: serde_json::Value = serde_json::from_str(&read(d, "merged/manifest.json")).unwrap();
    assert_eq!(m["merged_from"].as_array().unwrap().len(), 4);
    assert_eq!(m["trial_range"], serde_json::json!([0, 45]));
}

#[test]
fn merge_refuses_sets_that_are_not_one_whole_experiment() {
    let dir = setup();
    let d = dir.path();
    for k in 0..3 {
        ok(&swarmplc(
            d,
            &["run", "sw.toml", "--quiet", "--backend", "cpu", "--trials", "12", "--shard", &format!("{k}/3")],
        ));
    }
    ok(&swarmplc(
        d,
        &[
            "run",
            "sw.toml",
            "--quiet",
            "--backend",
            "cpu",
            "--trials",
            "12",
            "--shard",
            "1/3",
            "--seed",
            "9",
            "--out",
            "other-seed",
        ],
    ));
    ok(&swarmplc(
        d,
        &["run", "sw.toml", "--quiet", "--backend", "cpu", "--trials", "12", "--shard", "1/2", "--out", "halves"],
    ));
    ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--trials", "12", "--out", "whole"]));
    let s = |k: u32| format!("results/sw.shard-{k}-of-3");
    for (dirs, words) in [
        (vec![s(0), s(2)], "missing shard 1 of 3"),
        (vec![s(0), s(1), s(1), s(2)], "shard 1 of 3 is given twice"),
        (vec![s(0), "other-seed".into(), s(2)], "different experiment: experiment.seed: 2015 vs 9"),
        (vec![s(0), "halves".into(), s(2)], "is shard 1 of 2"),
        (vec![s(0), "whole".into()], "was run without --shard"),
        (vec![s(0), "nowhere".into()], "nowhere is not a finished shard"),
    ] {
        let mut args: Vec<&str> = vec!["merge"];
        args.extend(dirs.iter().map(String::as_str));
        args.extend(["--out", "merged"]);
        let o = swarmplc(d, &args);
        assert_eq!(o.status.code(), Some(2), "{dirs:?}");
        assert!(first_error_line(&o).contains(words), "{dirs:?}: {}", first_error_line(&o));
        assert!(!d.join("merged").exists(), "nothing written");
    }
}

#[test]
fn bad_shards_are_refused() {
    let dir = setup();
    for bad in ["4/4", "0/0", "x", "1/", "-1/4", "2/1"] {
        let o = swarmplc(dir.path(), &["run", "sw.toml", "--quiet", &format!("--shard={bad}")]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(
            first_error_line(&o).contains(&format!("--shard {bad} is not allowed")),
            "{bad}: {}",
            first_error_line(&o)
        );
        assert!(!dir.path().join("results").exists());
    }
}

#[test]
fn a_killed_run_resumes_to_the_same_bytes() {
    let dir = setup();
    let d = dir.path();
    let exp = "name = \"long\"\ntrials = 400\nschemes = [\"eef\", \"ekf\", \"kf-cv\"]\n[channel]\nalpha = [0.2, 0.5]\n";
    fs::write(d.join("long.toml"), exp).unwrap();
    let args = ["run", "long.toml", "--quiet", "--backend", "cpu", "--chunk", "8", "--threads", "1", "--out", "r"];
    let mut child = bin().current_dir(d).args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let checkpoint = d.join(".r.partial/checkpoint.json");
    let start = Instant::now();
    while !checkpoint.exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint within a minute");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!d.join("r").exists(), "an interrupted run leaves no result folder");
    let o = swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "r"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("--resume"), "{}", first_error_line(&o));
    let mut resume = args.to_vec();
    resume[6] = "13"; // a different chunk size changes nothing
    resume.push("--resume");
    ok(&swarmplc(d, &resume));
    ok(&swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "whole"]));
    for f in ["trials.csv", "curves.csv", "accumulators.json"] {
        assert!(read(d, &format!("r/{f}")) == read(d, &format!("whole/{f}")), "{f} differs after resume");
    }
    let m: serde_json::Value = serde_json::from_str(&read(d, "r/manifest.json")).unwrap();
    assert!(m["resumed_at_trial"].as_u64().unwrap() > 0);
    assert!(!d.join(".r.partial").exists());
}

#[test]
fn a_fault_keeps_finished_chunks_and_resume_finishes() {
    let dir = setup();
    let d = dir.path();
    let run = |extra: &[&str], fault: Option<&str>| {
        let mut c = bin();
        c.current_dir(d)
            .args(["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "10", "--out", "f"])
            .args(extra);
        if let Some(k) = fault {
            c.env("SWARMPLC_FAULT_AFTER_CHUNK", k);
        }
        c.output().unwrap()
    };
    let o = run(&[], Some("2"));
    assert_eq!(o.status.code(), Some(1));
    let e = first_error_line(&o);
    assert!(
        e.contains("stopped after trial 20") && e.contains("--resume") && e.contains("injected fault after chunk 2"),
        "{e}"
    );
    let layout = swarmplc::report::tables::Layout::of(&swarmplc::spec::Experiment::parse(EXP, "sw", "sw").unwrap());
    let kept = swarmplc::report::tables::read_all::<swarmplc::report::tables::TrialRow>(
        &d.join(".f.partial/trials.csv"),
        &layout.sweep,
        swarmplc::report::tables::trial_keys(0..20, &layout.cells),
    );
    assert_eq!(kept.unwrap().len(), 20 * 6, "the two finished chunks are kept, whole");
    // A second fault during the resumed run, then a clean finish.
    assert_eq!(run(&["--resume"], Some("1")).status.code(), Some(1));
    ok(&run(&["--resume"], None));
    ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", "whole"]));
    assert_eq!(read(d, "f/trials.csv"), read(d, "whole/trials.csv"));
    assert_eq!(read(d, "f/curves.csv"), read(d, "whole/curves.csv"));
}

#[test]
fn resume_needs_an_interrupted_run_of_the_same_experiment() {
    let dir = setup();
    let d = dir.path();
    let o = swarmplc(d, &["run", "sw.toml", "--quiet", "--out", "x", "--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("no interrupted run"), "{}", first_error_line(&o));
    let o = bin()
        .current_dir(d)
        .args(["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "10", "--out", "x"])
        .env("SWARMPLC_FAULT_AFTER_CHUNK", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let o = swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", "x", "--resume", "--seed", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("experiment.seed: 2015 vs 3"), "{}", first_error_line(&o));
}

#[test]
fn an_unwritable_output_fails_before_any_trial() {
    let dir = setup();
    fs::write(dir.path().join("plain-file"), "x").unwrap();
    let start = Instant::now();
    let o = swarmplc(
        dir.path(),
        &["run", "sw.toml", "--quiet", "--backend", "cpu", "--trials", "100000", "--out", "plain-file/out"],
    );
    assert!(!o.status.success());
    assert!(first_error_line(&o).contains("cannot write to plain-file"), "{}", first_error_line(&o));
    // 10⁵ trials would take minutes: it failed before running them.
    assert!(start.elapsed() < Duration::from_secs(20));
    assert_eq!(fs::read_to_string(dir.path().join("plain-file")).unwrap(), "x");
}
