//! Results that stay right under divergence, tampering, concurrent runs, signals and bad
//! requests, through the binary: each case checks the exit code, the message and what is on
//! disk afterwards.

mod common;
use common::{bin, first_error_line, stderr, swarmplc, trials_of};

use std::fs;
use std::path::Path;
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Runs `args` in `dir` and expects exit 2 with an error line containing every one of `words`.
fn refused(dir: &Path, args: &[&str], words: &[&str]) -> String {
    let o = swarmplc(dir, args);
    let line = first_error_line(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    for w in words {
        assert!(line.contains(w), "{args:?}: {line:?} should say {w:?}");
    }
    assert_eq!(stderr(&o).lines().filter(|l| l.starts_with("error")).count(), 1, "one line: {}", stderr(&o));
    line
}

/// Everything in `dir`, hidden files included, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

fn wait_for(path: &Path, child: &mut Child) {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "{} did not appear", path.display());
        assert!(child.try_wait().unwrap().is_none(), "the run ended before {} appeared", path.display());
        std::thread::sleep(Duration::from_millis(5));
    }
}

const SWEEP: &str =
    "name = \"sw\"\ntrials = 12\nschemes = [\"zoh\", \"linear\", \"eef\"]\n[channel]\nalpha = [0.2, 0.9]\n";
const LONG: &str =
    "name = \"long\"\ntrials = 400\nschemes = [\"eef\", \"ekf\", \"kf-cv\"]\n[channel]\nalpha = [0.2, 0.5]\n";

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("sw.toml"), SWEEP).unwrap();
    fs::write(dir.path().join("long.toml"), LONG).unwrap();
    dir
}

/// The long run in the background, a chunk of 8 trials at a time.
fn start_long(dir: &Path, out: &str) -> Child {
    bin()
        .current_dir(dir)
        .args(["run", "long.toml", "--quiet", "--backend", "cpu", "--chunk", "8", "--threads", "1", "--out", out])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_divergent_sweep_writes_finite_tables_and_counts_its_divergences() {
    let dir = setup();
    let d = dir.path();
    ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--bootstrap", "100"]));
    let out = d.join("results/sw");
    for f in ["trials.csv", "curves.csv", "summary.csv", "pairs.csv"] {
        let text = fs::read_to_string(out.join(f)).unwrap();
        assert!(!text.contains("inf") && !text.contains("NaN"), "{f} holds a non-finite number");
    }
    // Every aggregate reads back as a number (a NaN would have been written as null).
    let acc: swarmplc::run::checkpoint::Accumulators =
        swarmplc::run::json::read_json(&out.join("accumulators.json")).unwrap();
    assert!(acc
        .curves
        .cells
        .iter()
        .flat_map(|c| c.l.iter().chain(&c.form_err))
        .all(|w| w.mean.is_finite() && w.m2.is_finite()));
    swarmplc::run::rebuild::read_manifest(&out).unwrap();
    let trials = trials_of(&out);
    let diverged = |alpha: f64, scheme: &str| {
        trials
            .iter()
            .filter(|r| r.cell.alpha == alpha && r.cell.scheme.name() == scheme && r.summary.diverge_step.is_some())
            .count()
    };
    assert_eq!((diverged(0.2, "linear"), diverged(0.2, "zoh"), diverged(0.9, "zoh")), (0, 0, 0));
    assert!(diverged(0.9, "linear") >= 10 && diverged(0.9, "eef") >= 10, "linear and eef run away at α = 0.9");
    for r in common::summary_of(&out) {
        let want = diverged(r.cell.alpha, r.cell.scheme.name()) as f64 / 12.0;
        assert_eq!(r.diverged.fraction, Some(want), "{}", r.cell);
    }
}

#[test]
fn a_killed_divergent_run_resumes_and_its_shards_merge() {
    let dir = setup();
    let d = dir.path();
    let run = |extra: &[&str], fault: bool| {
        let mut c = bin();
        c.current_dir(d)
            .args(["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "4", "--bootstrap", "50"])
            .args(extra);
        if fault {
            c.env("SWARMPLC_FAULT_AFTER_CHUNK", "2");
        }
        c.output().unwrap()
    };
    assert_eq!(run(&["--out", "r"], true).status.code(), Some(1));
    ok(&run(&["--out", "r", "--resume"], false));
    ok(&run(&["--out", "whole"], false));
    for k in 0..3 {
        ok(&run(&["--shard", &format!("{k}/3")], false));
    }
    let shards: Vec<String> = (0..3).map(|k| format!("results/sw.shard-{k}-of-3")).collect();
    let mut merge = vec!["merge"];
    merge.extend(shards.iter().map(String::as_str));
    merge.extend(["--out", "merged", "--bootstrap", "50"]);
    ok(&swarmplc(d, &merge));
    for f in ["trials.csv", "curves.csv", "summary.csv"] {
        assert_eq!(fs::read(d.join("r").join(f)).unwrap(), fs::read(d.join("whole").join(f)).unwrap(), "resumed {f}");
    }
    assert_eq!(fs::read(d.join("merged/trials.csv")).unwrap(), fs::read(d.join("whole/trials.csv")).unwrap());
}

/// Records the file `name` of the result folder `dir` in its manifest as it is now, as someone
/// covering an edit would.
fn rerecord(dir: &Path, name: &str) {
    let mut m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let record = swarmplc::run::integrity::FileRecord::of(dir, name).unwrap();
    for f in m["files"].as_array_mut().unwrap() {
        if f["name"] == name {
            *f = serde_json::to_value(&record).unwrap();
        }
    }
    fs::write(dir.join("manifest.json"), serde_json::to_string(&m).unwrap()).unwrap();
}

#[test]
fn report_refuses_tables_that_were_changed() {
    let dir = setup();
    let d = dir.path();
    ok(&swarmplc(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--bootstrap", "50", "--out", "r"]));
    let path = d.join("r/trials.csv");
    let good = fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let summary = fs::read(d.join("r/summary.csv")).unwrap();
    let nan = {
        let mut fields: Vec<&str> = lines[5].split(',').collect();
        fields[3] = "NaN"; // l_mean
        [&lines[..5], &[fields.join(",").as_str()][..], &lines[6..]].concat().join("\n") + "\n"
    };
    let deleted = [&lines[..5], &lines[6..]].concat().join("\n") + "\n";
    let duplicated = [&lines[..6], &lines[5..]].concat().join("\n") + "\n";
    for (what, text) in [
        ("a NaN row", nan),
        ("a deleted row", deleted),
        ("a duplicated row", duplicated),
        ("a cut file", good[..good.len() / 2].to_string()),
    ] {
        fs::write(&path, &text).unwrap();
        let start = Instant::now();
        let line = refused(
            d,
            &["report", "r", "--bootstrap", "0"],
            &["trials.csv does not match its manifest.json", "recorded", "found"],
        );
        assert!(start.elapsed() < Duration::from_secs(20), "{what}: report must not hang");
        assert!(line.contains("rows"), "{what}: {line}");
        assert_eq!(fs::read(d.join("r/summary.csv")).unwrap(), summary, "{what}: nothing rewritten");
    }
    // Even with its manifest entry edited to match, a duplicated row is refused by the tables.
    fs::write(&path, [&lines[..6], &lines[5..]].concat().join("\n") + "\n").unwrap();
    rerecord(&d.join("r"), "trials.csv");
    refused(d, &["report", "r"], &["trials.csv, line 7", "repeated row"]);
    fs::write(&path, &good).unwrap();
    rerecord(&d.join("r"), "trials.csv");
    ok(&swarmplc(d, &["report", "r", "--bootstrap", "50"]));
    assert_eq!(fs::read(d.join("r/summary.csv")).unwrap(), summary, "the restored table rebuilds the same statistics");
}

#[test]
fn merge_refuses_a_shard_with_missing_rows() {
    let dir = setup();
    let d = dir.path();
    for k in 0..2 {
        ok(&swarmplc(
            d,
            &["run", "sw.toml", "--quiet", "--backend", "cpu", "--bootstrap", "0", "--shard", &format!("{k}/2")],
        ));
    }
    let path = d.join("results/sw.shard-1-of-2/trials.csv");
    let text = fs::read_to_string(&path).unwrap();
    fs::write(&path, text.lines().take(10).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    let args = ["merge", "results/sw.shard-0-of-2", "results/sw.shard-1-of-2", "--out", "merged"];
    refused(d, &args, &["sw.shard-1-of-2/trials.csv does not match its manifest.json"]);
    assert!(!d.join("merged").exists());
    assert_eq!(listing(d), ["long.toml", "results", "sw.toml"], "no staging folder or lock left");
}

#[test]
fn resume_refuses_a_checkpoint_that_does_not_match_its_table() {
    let dir = setup();
    let d = dir.path();
    let fault = |out: &str| {
        let o = bin()
            .current_dir(d)
            .args(["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "3", "--out", out])
            .env("SWARMPLC_FAULT_AFTER_CHUNK", "2")
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1));
    };
    // An edit that also reseals the checkpoint (its own hash recomputed, as a hostile user
    // could): the checks against the table must still refuse it.
    let edit = |out: &str, key: &str, value: serde_json::Value| {
        use sha2::Digest;
        let path = d.join(format!(".{out}.partial/checkpoint.json"));
        let mut c: serde_json::Value = serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
        c["content"][key] = value;
        let content = serde_json::to_string(&c["content"]).unwrap();
        let sha = swarmplc::run::integrity::hex(sha2::Sha256::digest(content.as_bytes()));
        fs::write(&path, format!("{{\"content\":{content},\"sha256\":\"{sha}\"}}")).unwrap();
    };
    let resume = |out: &str| {
        vec!["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", out, "--resume"]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    fault("a");
    edit("a", "next_trial", 3.into());
    let a = resume("a");
    refused(
        d,
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        &["trials.csv does not match its checkpoint", "next trial 3"],
    );
    fault("b");
    let bytes = fs::metadata(d.join(".b.partial/trials.csv")).unwrap().len();
    edit("b", "trials_csv_bytes", (bytes + 100).into());
    let b = resume("b");
    refused(
        d,
        &b.iter().map(String::as_str).collect::<Vec<_>>(),
        &["trials.csv does not match its checkpoint", "bytes on disk"],
    );
    assert_eq!(fs::metadata(d.join(".b.partial/trials.csv")).unwrap().len(), bytes, "not padded");
    fault("c");
    fs::write(d.join(".c.partial/checkpoint.json"), "{ not json").unwrap();
    let c = resume("c");
    refused(d, &c.iter().map(String::as_str).collect::<Vec<_>>(), &["checkpoint.json is not a valid checkpoint.json"]);
    fault("e");
    let e = ["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", "e", "--resume", "--shard", "0/2"];
    refused(d, &e, &["the interrupted run is the whole experiment, this request shard 0/2"]);
}

#[test]
fn a_second_run_into_a_live_folder_is_refused_at_once() {
    let dir = setup();
    let d = dir.path();
    let mut first = start_long(d, "r");
    wait_for(&d.join(".r.partial/checkpoint.json"), &mut first);
    for extra in [&[][..], &["--force"], &["--resume"]] {
        let mut args = vec!["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "r"];
        args.extend(extra);
        let start = Instant::now();
        refused(d, &args, &["r is held by another swarmplc run", ".r.lock"]);
        assert!(start.elapsed() < Duration::from_secs(5), "refused at once");
    }
    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(trials_of(&d.join("r")).len(), 400 * 6, "the first run finished whole");
    assert!(!d.join(".r.lock").exists() && !d.join(".r.partial").exists());
}

#[test]
fn force_replaces_only_a_result_folder() {
    let dir = setup();
    let d = dir.path();
    fs::create_dir(d.join("thesis")).unwrap();
    fs::write(d.join("thesis/thesis.tex"), "\\documentclass{article}").unwrap();
    refused(
        d,
        &["run", "sw.toml", "--quiet", "--out", "thesis", "--force"],
        &["thesis is not a swarmplc result", "thesis.tex"],
    );
    assert_eq!(listing(&d.join("thesis")), ["thesis.tex"], "untouched");
    fs::create_dir(d.join("empty")).unwrap();
    ok(&swarmplc(
        d,
        &["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", "empty", "--force", "--bootstrap", "0"],
    ));
    for place in [".", "..", "/"] {
        let start = Instant::now();
        refused(
            d,
            &["run", "sw.toml", "--quiet", "--out", place, "--force"],
            &["is not allowed", "a folder of its own"],
        );
        assert!(start.elapsed() < Duration::from_secs(5), "{place}: refused before any trial");
    }
    let cwd = d.display().to_string();
    refused(d, &["run", "sw.toml", "--quiet", "--out", &cwd, "--force"], &["a folder of its own"]);
    assert_eq!(listing(d), ["empty", "long.toml", "sw.toml", "thesis"]);
}

#[test]
fn sigint_and_sigterm_keep_the_checkpoint_and_say_how_to_resume() {
    let dir = setup();
    let d = dir.path();
    for (sig, code, name) in [(libc::SIGINT, 130, "SIGINT"), (libc::SIGTERM, 143, "SIGTERM")] {
        let out = format!("r{sig}");
        let mut child = start_long(d, &out);
        wait_for(&d.join(format!(".{out}.partial/checkpoint.json")), &mut child);
        // SAFETY: signalling our own child process.
        unsafe { libc::kill(child.id() as i32, sig) };
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(code), "{name}: {err}");
        let line = err.lines().last().unwrap_or("");
        assert!(
            line.starts_with(&format!("interrupted by {name}: "))
                && line.contains("trials are kept in")
                && line.contains("--resume"),
            "{line}"
        );
        let kept: u64 = line.split(": ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert!(kept > 0 && kept < 400 && kept.is_multiple_of(8), "whole chunks kept: {kept}");
        assert!(d.join(format!(".{out}.partial/checkpoint.json")).is_file() && !d.join(&out).exists());
    }
    ok(&swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "r2", "--resume"]));
    ok(&swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "whole"]));
    assert_eq!(fs::read(d.join("r2/trials.csv")).unwrap(), fs::read(d.join("whole/trials.csv")).unwrap());
}

#[test]
fn bounds_and_messages() {
    let dir = setup();
    let d = dir.path();
    fn run<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        [&["run", "sw.toml", "--quiet", "--backend", "cpu"][..], extra].concat()
    }
    let start = Instant::now();
    refused(d, &run(&["--threads", "100000"]), &["--threads 100000 is out of range", "4 × the"]);
    refused(d, &run(&["--threads", "3000"]), &["--threads 3000 is out of range"]);
    refused(d, &run(&["--threads", "0"]), &["--threads 0 is out of range"]);
    assert!(start.elapsed() < Duration::from_secs(5), "refused before any thread is spawned");
    refused(
        d,
        &run(&["--gpu-memory", "18446744073709551615"]),
        &["--gpu-memory 18446744073709551615 is out of range", "1 ≤ MiB ≤ 1048576"],
    );
    refused(
        d,
        &run(&["--seed", "9223372036854775808"]),
        &["--seed = 9223372036854775808 is out of range", "0 ≤ --seed ≤ 9223372036854775807"],
    );
    let toml = |name: &str| format!("name = \"{name}\"\ntrials = 2\n");
    // TOML escapes: the names hold a real newline and a real NUL, shown escaped on one line.
    for (name, shown) in
        [("a\\nb", "name = \"a\\nb\" is not allowed"), ("a\\u0000b", "name = \"a\\0b\" is not allowed")]
    {
        fs::write(d.join("n.toml"), toml(name)).unwrap();
        refused(d, &["run", "n.toml", "--quiet"], &[shown]);
    }
    fs::write(d.join("n.toml"), toml(&"x".repeat(250))).unwrap();
    refused(d, &["run", "n.toml", "--quiet"], &["use 1 to 100 letters"]);
    fs::write(d.join("n.toml"), toml(&"x".repeat(100))).unwrap();
    ok(&swarmplc(d, &["run", "n.toml", "--quiet", "--backend", "cpu", "--bootstrap", "0"]));
    refused(d, &["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "0"], &["--chunk 0"]);
    fs::write(d.join("big.toml"), "name = \"big\"\ntrials = 2\n[swarm]\ninit_side = 1e12\n").unwrap();
    refused(d, &["run", "big.toml", "--quiet"], &["swarm.init_side = 1000000000000 is out of range", "≤ 1e9"]);
    fs::write(d.join("big.toml"), "name = \"big\"\ntrials = 2\n[swarm]\ndiverge_limit = 0\n").unwrap();
    refused(d, &["run", "big.toml", "--quiet"], &["swarm.diverge_limit = 0 is out of range"]);
    assert_eq!(
        listing(d).iter().filter(|n| !n.ends_with(".toml")).count(),
        1,
        "only the valid run wrote: {:?}",
        listing(d)
    );
}

#[test]
fn trace_never_overwrites_and_draws_under_its_own_name() {
    let dir = setup();
    let d = dir.path();
    let trace = |out: &str, extra: &[&str]| {
        let args = [
            &[
                "trace",
                "sw.toml",
                "--trial",
                "1",
                "--alpha",
                "0.2",
                "--scheme",
                "zoh",
                "--out",
                out,
                "--snapshot",
                "0,5",
            ][..],
            extra,
        ]
        .concat();
        swarmplc(d, &args)
    };
    ok(&trace("t.svg", &[]));
    assert!(fs::read_to_string(d.join("t.svg")).unwrap().starts_with("step,robot,"), "the trace is where --out says");
    assert!(fs::read_to_string(d.join("t.snapshots.svg")).unwrap().starts_with("<svg"), "the drawing has its own name");
    fs::write(d.join("u.snapshots.svg"), "mine").unwrap();
    let o = trace("u.csv", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("u.snapshots.svg exists: pass --force"), "{}", first_error_line(&o));
    assert!(
        !d.join("u.csv").exists() && fs::read_to_string(d.join("u.snapshots.svg")).unwrap() == "mine",
        "nothing written"
    );
    ok(&trace("u.csv", &["--force"]));
}

#[test]
fn the_report_escapes_what_the_experiment_says() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp = "name = \"esc\"\ndescription = \"<script>alert(1)</script> & <b>bold</b>\"\ntrials = 3\nschemes = [\"zoh\"]\n[swarm]\nsteps = 10\n";
    fs::write(d.join("esc.toml"), exp).unwrap();
    ok(&swarmplc(d, &["run", "esc.toml", "--quiet", "--backend", "cpu", "--bootstrap", "0"]));
    let page = fs::read_to_string(d.join("results/esc/report.html")).unwrap();
    assert!(!page.contains("<script>") && !page.contains("<b>bold"), "raw markup in the page");
    assert!(
        page.contains("&lt;script&gt;alert(1)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;"),
        "the description, escaped"
    );
}

#[test]
fn json_writing_refuses_a_non_finite_number() {
    use swarmplc::report::curves::{Curves, Welford};
    let plan = swarmplc::spec::Experiment::parse(
        "schemes = [\"zoh\"]\n[swarm]\nsteps = 2\n[channel]\nalpha = [0.2]\n",
        "t",
        "t",
    )
    .unwrap()
    .plan();
    let mut c = Curves::new(&plan);
    c.cells[0].l[1] = Welford { n: 1, mean: f64::NAN, m2: 0.0 };
    let err = swarmplc::run::json::finite_check(&c).unwrap_err().to_string();
    assert_eq!(err, "cells.0.l.1.1 is NaN, not a finite number");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.json");
    assert!(swarmplc::run::json::write_json(&path, &c, false).is_err());
    assert!(!path.exists(), "nothing written");
    c.cells[0].l[1].mean = 0.5;
    swarmplc::run::json::write_json(&path, &c, false).unwrap();
}
