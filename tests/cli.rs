//! The binary, black-box: outputs, `predict`, `trace`, and one test per bad input (exit code 2,
//! one line naming the field, nothing written).

mod common;
use common::{first_error_line, stderr, stdout, swarmplc, trials_of};
use swarmplc::model::scheme::Scheme;
use swarmplc::report::tables::{read_all, robot_keys, TraceRow};

use std::fs;
use std::path::Path;

/// Everything under `dir` except the experiment files the test wrote itself.
fn written(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".toml"))
        .collect();
    v.sort();
    v
}

/// The text of every <text> element of an SVG, trimmed.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim().to_string())
        .collect()
}

/// What a run of SMALL writes: its tables, state and page, and five figures in three formats.
fn small_files() -> Vec<String> {
    let mut v: Vec<String> = [
        "accumulators.json",
        "claims.csv",
        "claims.tex",
        "curves.csv",
        "manifest.json",
        "pairs.csv",
        "report.html",
        "summary.csv",
        "summary.tex",
        "trials.csv",
    ]
    .map(String::from)
    .to_vec();
    for fig in [
        "fig_est_err_vs_alpha",
        "fig_improvement",
        "fig_l_alpha",
        "fig_l_mean_vs_alpha",
        "fig_profile",
        "fig_convergence",
    ] {
        v.extend(["pdf", "png", "svg"].map(|ext| format!("{fig}.{ext}")));
    }
    v.sort();
    v
}

const SMALL: &str =
    "name = \"small\"\ntrials = 6\nschemes = [\"zoh\", \"eef\"]\n[swarm]\nsteps = 30\n[channel]\nalpha = [0.2, 0.5]\n";

/// Runs `args` on an experiment file with `toml`, expects exit 2, an error line containing
/// every one of `words`, and nothing written.
fn refused(toml: &str, extra: &[&str], words: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("e.toml"), toml).unwrap();
    let mut args = vec!["run", "e.toml", "--quiet"];
    args.extend_from_slice(extra);
    let o = swarmplc(dir.path(), &args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{toml:?} {extra:?}: {err}");
    let line = err.lines().next().unwrap_or("");
    assert!(line.starts_with("error"), "{line}");
    for w in words {
        assert!(line.contains(w), "{toml:?}: the message {line:?} should name {w:?}");
    }
    assert!(written(dir.path()).is_empty(), "{toml:?} wrote {:?}", written(dir.path()));
}

#[test]
fn a_run_writes_its_files_with_the_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let o = swarmplc(dir.path(), &["run", "small.toml", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("results/small");
    assert_eq!(written(&out), small_files());
    let trials = fs::read_to_string(out.join("trials.csv")).unwrap();
    let mut lines = trials.lines();
    assert_eq!(
        lines.next().unwrap(),
        "trial,alpha,scheme,l_mean,l_final,est_err_mean,form_err_final,converge_step,lost_fraction,diverge_step"
    );
    assert_eq!(lines.count(), 6 * 4);
    assert!(trials.contains("\n0,0.2,zoh,") && trials.contains("\n5,0.5,eef,"));
    let curves = fs::read_to_string(out.join("curves.csv")).unwrap();
    let mut lines = curves.lines();
    assert_eq!(lines.next().unwrap(), "alpha,scheme,step,trials,l_mean,l_sd,l_sem,est_err_mean,form_err_mean");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4 * 31);
    // Step 0: nothing lost yet, l = 0, no est_err; 6 trials.
    assert!(rows[0].starts_with("0.2,zoh,0,6,0,0,0,,"), "{}", rows[0]);
    let manifest: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["engine"]["backend"], "cpu");
    assert_eq!(manifest["seed"], 2015);
    assert_eq!(manifest["robot_steps"], 6 * 5 * 30 * 10);
    assert!(manifest["robot_steps_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(
        manifest["command"],
        serde_json::json!([env!("CARGO_BIN_EXE_swarmplc"), "run", "small.toml", "--quiet"])
    );
    let started = humantime::parse_rfc3339(manifest["started_utc"].as_str().unwrap()).unwrap();
    let age = std::time::SystemTime::now().duration_since(started).unwrap();
    assert!(age.as_secs() < 600, "started {age:?} ago");
    // Every file but the manifest itself, each once.
    let mut listed: Vec<String> =
        manifest["files"].as_array().unwrap().iter().map(|f| f["name"].as_str().unwrap().to_string()).collect();
    listed.push("manifest.json".into());
    listed.sort();
    assert_eq!(listed, small_files());
    for ext in ["png", "pdf"] {
        let bytes = fs::read(out.join(format!("fig_l_alpha.{ext}"))).unwrap();
        let magic: &[u8] = if ext == "png" { b"\x89PNG" } else { b"%PDF" };
        assert!(bytes.starts_with(magic), "fig_l_alpha.{ext} is a {ext}");
    }
}

#[test]
fn same_seed_same_bytes_and_the_seed_matters() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let read = |d: &str| fs::read(dir.path().join(d).join("trials.csv")).unwrap();
    for (out, seed, threads) in [("a", "7", "1"), ("b", "7", "2"), ("c", "8", "2")] {
        let o =
            swarmplc(dir.path(), &["run", "small.toml", "--quiet", "--out", out, "--seed", seed, "--threads", threads]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(read("a"), read("b"));
    assert_ne!(read("a"), read("c"));
    let curves = |d: &str| fs::read(dir.path().join(d).join("curves.csv")).unwrap();
    assert_eq!(curves("a"), curves("b"));
}

#[test]
fn an_existing_output_folder_is_refused_unless_forced_and_replaced_whole() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["run", "small.toml", "--quiet", "--out", "out", "--seed", "7"];
        a.extend(extra);
        swarmplc(dir.path(), &a)
    };
    assert!(run(&[]).status.success());
    let before = fs::read(dir.path().join("out/trials.csv")).unwrap();
    let o = swarmplc(dir.path(), &["run", "small.toml", "--quiet", "--out", "out"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(fs::read(dir.path().join("out/trials.csv")).unwrap(), before, "untouched");
    // --force replaces the result whole, with the new run's rows.
    let o = swarmplc(dir.path(), &["run", "small.toml", "--quiet", "--out", "out", "--force", "--seed", "8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(written(&dir.path().join("out")), small_files());
    assert_ne!(fs::read(dir.path().join("out/trials.csv")).unwrap(), before);
    assert_eq!(written(dir.path()), ["out"], "no staging folder or lock left behind");
}

#[test]
fn bad_experiment_files_are_refused() {
    refused("trials = [", &[], &["e.toml", "line 1"]);
    refused("trails = 5\n", &[], &["unknown key", "trails"]);
    // The bootstrap counts each trial's draws in 32 bits: refused before anything runs.
    refused("trials = 2147483648\n", &[], &["--bootstrap 2000", "trials ≤ 2147483647", "--bootstrap 0"]);
    refused("trials = 4294967296\n", &["--bootstrap", "50"], &["--bootstrap 50", "trials = 4294967296"]);
    refused("[swarm]\nrobotz = 5\n", &[], &["unknown key", "robotz"]);
    refused("[channel]\nalpha = [0.2, 1.5]\n", &[], &["channel.alpha[1]", "0 ≤ α ≤ 1"]);
    refused("[channel]\nalpha = [-0.1]\n", &[], &["channel.alpha[0]", "0 ≤ α ≤ 1"]);
    refused("[channel]\nalpha = [nan]\n", &[], &["channel.alpha[0] = NaN", "0 ≤ α ≤ 1"]);
    refused("[channel]\nalpha = []\n", &[], &["channel.alpha", "empty"]);
    refused("[channel]\nalpha = [0.2, 0.2]\n", &[], &["channel.alpha[1]", "repeats"]);
    refused("[swarm]\nrobots = 2\n", &[], &["swarm.robots = 2", "3 ≤ swarm.robots ≤ 1024"]);
    refused("[swarm]\nrobots = 1025\n", &[], &["swarm.robots = 1025", "3 ≤ swarm.robots ≤ 1024"]);
    refused("[swarm]\nsteps = 0\n", &[], &["swarm.steps = 0", "1 ≤ swarm.steps"]);
    refused("[swarm]\ndt = 0.0\n", &[], &["swarm.dt = 0", "> 0"]);
    refused("[swarm]\ndt = -0.1\n", &[], &["swarm.dt = -0.1", "> 0"]);
    refused("[swarm]\ngain_distance = -1.0\n", &[], &["swarm.gain_distance = -1", "≥ 0"]);
    refused("[swarm]\ngain_angle = -0.5\n", &[], &["swarm.gain_angle = -0.5", "≥ 0"]);
    refused("schemes = [\"zoh\", \"eeff\"]\n", &[], &["schemes[1]", "eeff", "allowed: zoh"]);
    refused("schemes = [\"zoh\", \"zoh\"]\n", &[], &["schemes[1]", "twice"]);
    refused("[swarm]\nframe = \"polar\"\n", &[], &["polar", "relative", "global"]);
    refused("trials = 0\n", &[], &["trials = 0", "1 ≤ trials"]);
}

#[test]
fn bad_command_line_values_are_refused() {
    refused(SMALL, &["--trials", "0"], &["trials = 0", "1 ≤ trials"]);
    refused(SMALL, &["--chunk", "0"], &["--chunk"]);
    refused(SMALL, &["--backend", "tpu"], &["tpu", "--backend"]);
    // A too-dense swarm is found while placing robots: refused, nothing left behind.
    refused("[swarm]\nrobots = 100\ninit_side = 1.0\nmin_separation = 0.5\n", &[], &["too dense", "init_side"]);
}

#[test]
fn an_output_path_that_is_a_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    fs::write(dir.path().join("taken"), "x").unwrap();
    let o = swarmplc(dir.path(), &["run", "small.toml", "--out", "taken", "--force"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("taken is a file"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.path().join("taken")).unwrap(), "x");
}

#[test]
fn predict_prints_the_errata_values() {
    let dir = tempfile::tempdir().unwrap();
    // In f32, as a run computes, by default; stderr says so.
    let o = swarmplc(dir.path(), &["predict", "--scheme", "linear", "0.1", "0.4"]);
    assert!(o.status.success());
    assert_eq!(stdout(&o), format!("linear\t{}\n", 2.0f32 * 0.4 - 0.1), "f32's 0.7");
    assert!(stderr(&o).contains("predict: in f32 (a run's precision"), "{}", stderr(&o));
    let o = swarmplc(dir.path(), &["predict", "--scheme", "linear", "--precision", "f64", "0.1", "0.4"]);
    assert_eq!(stdout(&o), format!("linear\t{}\n", 2.0f64 * 0.4 - 0.1));
    assert_eq!(stderr(&o), "predict: in f64\n");
    let o = swarmplc(dir.path(), &["predict", "--scheme", "ee", "0.8", "1.28"]);
    assert!(o.status.success());
    assert_eq!(stdout(&o), "ee\t1.568\n");
    let o = swarmplc(
        dir.path(),
        &["predict", "--scheme", "eef", "--precision", "f64", "-0.5", "-0.65", "-0.665", "-0.5855"],
    );
    let v: f64 = stdout(&o).trim().split('\t').nth(1).unwrap().parse().unwrap();
    assert!((v + 0.43985).abs() < 1e-12, "{v}");
    let o = swarmplc(dir.path(), &["predict", "--scheme", "all", "1", "2"]);
    let lines: Vec<String> = stdout(&o).lines().map(String::from).collect();
    assert_eq!(lines.len(), swarmplc::model::scheme::Scheme::ALL.len(), "one line per scheme");
    assert_eq!(lines[0], "zoh\t2");
    assert_eq!(lines[1], "linear\t3");
    assert_eq!(lines[4], "eef\t2", "eef holds with only two samples");
}

#[test]
fn eef_and_eeef_extrapolate_linearly_where_b1_is_below_eps() {
    // The history after a linear estimate: b1 = x1 − 2·x2 + x3 is 0 in exact arithmetic and
    // rounding noise here (MODEL.md §3, erratum of 2026-12-16). Both schemes give the linear
    // 2·x3 − x2 = 19.010024483963425 in either precision.
    let dir = tempfile::tempdir().unwrap();
    let h = ["-3.3852598759614283", "-6.929445054298529", "1.7170447917887888", "10.363534637876107"];
    for precision in ["f64", "f32"] {
        for scheme in ["eef", "eeef"] {
            let mut args = vec!["predict", "--scheme", scheme, "--precision", precision, "--"];
            args.extend(h);
            let o = swarmplc(dir.path(), &args);
            assert!(o.status.success(), "{}", stderr(&o));
            let v: f64 = stdout(&o).trim().split('\t').nth(1).unwrap().parse().unwrap();
            assert!((v - 19.010024483963425).abs() < 2e-5, "{scheme} in {precision}: {v}");
        }
    }
}

#[test]
fn predict_refuses_bad_samples() {
    let dir = tempfile::tempdir().unwrap();
    for (args, words) in [
        (vec!["predict", "--scheme", "eef", "1", "2", "3"], vec!["eef needs at least 4 samples, got 3"]),
        (vec!["predict", "--scheme", "linear", "1"], vec!["linear needs at least 2"]),
        (vec!["predict", "--scheme", "ee", "1", "abc"], vec!["abc", "not a finite number"]),
        (vec!["predict", "--scheme", "ee", "1", "nan"], vec!["nan", "not a finite number"]),
        (vec!["predict", "--scheme", "bogus", "1", "2"], vec!["bogus", "allowed"]),
        (vec!["predict", "--scheme", "zoh"], vec!["required"]),
    ] {
        let o = swarmplc(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let line = stderr(&o).lines().next().unwrap_or("").to_string();
        for w in words {
            assert!(line.contains(w), "{args:?}: {line}");
        }
        assert!(stdout(&o).is_empty());
    }
}

#[test]
fn trace_writes_every_robot_at_every_step() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let o = swarmplc(
        dir.path(),
        &["trace", "small.toml", "--trial", "3", "--alpha", "0.5", "--scheme", "eef", "--out", "t.csv"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = fs::read_to_string(dir.path().join("t.csv")).unwrap();
    assert!(text.starts_with("step,robot,x_ideal,y_ideal,x_lossy,y_lossy,n1,n2,frozen\n"), "the documented header");
    let rows: Vec<TraceRow<f32>> = read_all(&dir.path().join("t.csv"), &[], robot_keys(30, 10)).unwrap();
    // Step 0 is the common start; the last step has no neighbors.
    assert_eq!(rows[0].ideal, rows[0].lossy);
    assert_eq!(rows[309].neighbors, None);
    // The trace's l_α at the last step equals the run's l_final for trial 3.
    let l: f64 = rows[300..]
        .iter()
        .map(|r| ((r.ideal[0] - r.lossy[0]) as f64).hypot((r.ideal[1] - r.lossy[1]) as f64))
        .sum::<f64>()
        / 10.0;
    let o = swarmplc(dir.path(), &["run", "small.toml", "--quiet"]);
    assert!(o.status.success());
    let trials = trials_of(&dir.path().join("results/small"));
    let row = trials.iter().find(|r| (r.trial, r.cell.alpha, r.cell.scheme) == (3, 0.5, Scheme::Eef)).unwrap();
    assert!((l - row.summary.l_final).abs() < 1e-5 * row.summary.l_final.max(1e-3), "{l} vs {}", row.summary.l_final);
}

#[test]
fn trace_refuses_bad_requests() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    for (args, word) in [
        (vec!["--trial", "6", "--alpha", "0.2", "--scheme", "eef"], "--trial 6 is outside the experiment"),
        (vec!["--trial", "0", "--alpha", "1.2", "--scheme", "eef"], "--alpha = 1.2"),
        (vec!["--trial", "0", "--alpha", "0.2", "--scheme", "fee"], "fee"),
    ] {
        let mut a = vec!["trace", "small.toml", "--out", "t.csv"];
        a.extend(args);
        let o = swarmplc(dir.path(), &a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        assert!(stderr(&o).lines().next().unwrap().contains(word), "{}", stderr(&o));
        assert_eq!(written(dir.path()), Vec::<String>::new());
    }
}

#[test]
fn bench_reports_a_rate() {
    let dir = tempfile::tempdir().unwrap();
    let o = swarmplc(dir.path(), &["bench", "--trials", "16,32", "--repeat", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    // A row per batch size and CPU engine: 16 trials × 2 runs × 10 robots × 210 steps
    // robot-steps; then the ratio of the two engines' rates.
    let rate = |trials: &str, engine: &str, steps: &str| {
        out.lines().find_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() >= 5 && w[0] == trials && w[1] == engine && w[2] == steps).then(|| w[4].parse::<f64>().unwrap())
        })
    };
    for (trials, steps) in [("16", "6.7200e4"), ("32", "1.3440e5")] {
        let simd = rate(trials, "simd", steps).unwrap_or_else(|| panic!("no simd row for {trials}: {out}"));
        let reference = rate(trials, "reference", steps).unwrap_or_else(|| panic!("no reference row: {out}"));
        assert!(simd > 0.0 && reference > 0.0, "{out}");
        let ratio = out
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{trials:>7} reference/simd rate ratio ")))
            .unwrap_or_else(|| panic!("no ratio line for {trials}: {out}"));
        let ratio: f64 = ratio.parse().unwrap();
        assert!((ratio - reference / simd).abs() < 2e-3 * ratio.max(1.0), "{ratio} against {reference}/{simd}");
    }
}

#[test]
fn trace_draws_formation_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let args = [
        "trace",
        "small.toml",
        "--trial",
        "1",
        "--alpha",
        "0.2",
        "--scheme",
        "zoh",
        "--out",
        "t.csv",
        "--snapshot",
        "0,10,30",
    ];
    let o = swarmplc(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = fs::read_to_string(dir.path().join("t.snapshots.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("step 0") && svg.contains("step 10") && svg.contains("step 30"));
    let t = texts(&svg);
    assert!(t.iter().any(|x| x == "step 0, l_α = 0") && t.contains(&"x (d_u)".into()), "axes and l_α: {t:?}");
    // 10 robots: 10 rings (ideal) and 10 dots (lossy) per panel; 20 neighbor edges at steps 0
    // and 10 (none at the last step, which chooses no neighbors).
    assert_eq!(svg.matches("r=\"6\"").count(), 30);
    assert_eq!(svg.matches("r=\"3\"").count(), 30);
    assert_eq!(svg.matches("opacity=\"0.55\"").count(), 40);
    assert!(fs::read(dir.path().join("t.snapshots.png")).unwrap().starts_with(b"\x89PNG"));
    let mut bad = args.to_vec();
    bad[11] = "0,31";
    bad.push("--force");
    let o = swarmplc(dir.path(), &bad);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--snapshot 31 is outside the run"), "{}", stderr(&o));
}

#[test]
fn bench_schemes_plots_cost_against_accuracy() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    assert!(swarmplc(dir.path(), &["run", "small.toml", "--quiet", "--backend", "cpu", "--bootstrap", "50"])
        .status
        .success());
    let o =
        swarmplc(dir.path(), &["bench", "--schemes", "--trials", "4", "--repeat", "1", "--accuracy", "results/small"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for s in swarmplc::model::scheme::Scheme::ALL.map(|s| s.name()) {
        assert!(out.lines().any(|l| l.split_whitespace().next() == Some(s)), "{s} missing:\n{out}");
    }
    let out = dir.path().join("results/small");
    let svg = fs::read_to_string(out.join("fig_cost_vs_accuracy.svg")).unwrap();
    // The run has zoh and eef at α 0.2 and 0.5: a panel per α, each scheme one named point.
    let t = texts(&svg);
    let count = |s: &str| t.iter().filter(|x| *x == s).count();
    assert!(count("α = 0.2") == 1 && count("α = 0.5") == 1, "{t:?}");
    assert_eq!(count("zoh"), 2 + 1, "a name per point and one in the legend");
    assert_eq!(count("eef"), 2 + 1);
    // zoh's marker is a circle: one per panel and one in the legend.
    assert_eq!(svg.matches("<circle").count(), 3);
    // The folder's manifest lists the figure, and `report` keeps it.
    let listed = |name: &str| fs::read_to_string(out.join("manifest.json")).unwrap().contains(&format!("\"{name}\""));
    assert!(listed("fig_cost_vs_accuracy.png"));
    assert!(swarmplc(dir.path(), &["report", "results/small", "--bootstrap", "50"]).status.success());
    assert!(listed("fig_cost_vs_accuracy.svg") && out.join("fig_cost_vs_accuracy.pdf").is_file());
    // The cost claim quotes the measurement: cost.csv's eef over zoh, in the page and claims.csv.
    assert!(listed("cost.csv"));
    let mut costs = csv::Reader::from_path(out.join("cost.csv")).unwrap();
    let ns: std::collections::HashMap<String, f64> =
        costs.records().map(|r| r.unwrap()).map(|r| (r[0].to_string(), r[1].parse().unwrap())).collect();
    let mut claims = csv::Reader::from_path(out.join("claims.csv")).unwrap();
    let head = claims.headers().unwrap().clone();
    let cost =
        claims.records().map(|r| r.unwrap()).find(|r| &r[head.iter().position(|h| h == "metric").unwrap()] == "cost");
    let estimate: f64 = cost.unwrap()[head.iter().position(|h| h == "estimate").unwrap()].parse().unwrap();
    assert!((estimate - ns["eef"] / ns["zoh"]).abs() < 1e-9 * estimate, "{estimate} against {ns:?}");
    let page = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(page.contains("ns per concealment against zoh") && !page.contains("not measured for this folder"));
}

#[test]
fn bench_robots_writes_cost_against_swarm_size() {
    let dir = tempfile::tempdir().unwrap();
    let o = swarmplc(dir.path(), &["bench", "--robots", "10,20", "--trials", "64", "--repeat", "1", "--out", "sizes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = fs::read_to_string(dir.path().join("sizes/cost_vs_robots.csv")).unwrap();
    let rows: Vec<Vec<&str>> = table.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "two sizes × two engines:\n{table}");
    for r in &rows {
        let (n, trials, steps, wall) = (
            r[1].parse::<f64>().unwrap(),
            r[2].parse::<u64>().unwrap(),
            r[3].parse::<f64>().unwrap(),
            r[4].parse::<f64>().unwrap(),
        );
        // A trial is the twin and one lossy run of n robots over 210 steps; at 20 robots the
        // trials are a quarter (as many link updates), but at least one block per thread.
        assert_eq!(steps, 2.0 * n * 210.0 * trials as f64, "{r:?}");
        if n == 20.0 {
            assert!(trials >= 16, "{r:?}");
        }
        let (rate, ns) = (r[5].parse::<f64>().unwrap(), r[6].parse::<f64>().unwrap());
        assert!((rate * wall / steps - 1.0).abs() < 1e-3, "{r:?}");
        assert!((ns * rate * (n - 1.0) / 1e9 - 1.0).abs() < 1e-2, "{r:?}");
        assert!(r[8].parse::<f64>().unwrap() > 0.0, "the counting allocator saw the trials' memory: {r:?}");
    }
    for ext in ["svg", "png", "pdf"] {
        assert!(dir.path().join(format!("sizes/fig_cost_vs_robots.{ext}")).is_file());
    }
    let o = swarmplc(dir.path(), &["bench", "--robots", "10,2000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("--robots"), "{}", stderr(&o));
}
