//! The GPU engine against the CPU reference (on lavapipe in CI). Tests that need an adapter
//! fail under CI=true when none is found, and skip with a notice elsewhere.

mod common;
use common::{agree, bin, gpu, swarmplc, trials_of};

use std::fs;
use std::path::Path;

use swarmplc::engine::gpu::Gpu;
use swarmplc::engine::reference;
use swarmplc::model::outcome::TrialResult;
use swarmplc::model::real::Precision;
use swarmplc::model::rng;
use swarmplc::model::scheme::Scheme;
use swarmplc::spec::Experiment;
use swarmplc::validate::{curves, draws, early_steps, validate};

fn experiment(text: &str) -> Experiment {
    Experiment::parse(text, "test", "test").unwrap()
}

/// The tables the two backends wrote for `exp`: the same bytes on an adapter that rounds as the
/// CPU does; on a hardware GPU, the engines' trials of `exp` agree as `validate` requires.
fn same_tables(g: &Gpu, exp: &Experiment, cpu_dir: &Path, gpu_dir: &Path, what: &str) {
    if !g.rounds_as_the_cpu() {
        let plan = exp.plan();
        let (gpu_run, cpu) = both_engines(g, &plan);
        return agree(g, &plan, &gpu_run, &cpu, what);
    }
    for table in ["trials.csv", "curves.csv"] {
        let read = |d: &Path| fs::read(d.join(table)).unwrap();
        assert!(read(cpu_dir) == read(gpu_dir), "{what}: the GPU's {table} differs from the CPU's");
    }
}

/// Every trial of the plan on the GPU and on the reference engine (f32), in one chunk each.
fn both_engines(
    g: &swarmplc::engine::gpu::Gpu,
    plan: &swarmplc::model::plan::Plan,
) -> (Vec<TrialResult>, Vec<TrialResult>) {
    let (gpu_run, _) = g.run_chunk(plan, plan.trials.clone()).unwrap();
    (gpu_run, reference::run_chunk(plan, Precision::F32, plan.trials.clone()).unwrap())
}

#[test]
fn wgsl_philox_reproduces_the_known_answer_vectors() {
    let Some(g) = gpu("wgsl_philox_reproduces_the_known_answer_vectors") else { return };
    let kats = rng::kat_vectors();
    assert_eq!(kats.len(), 3);
    let got = g.philox(&kats.iter().map(|(c, k, _)| (*c, *k)).collect::<Vec<_>>()).unwrap();
    for ((c, k, want), got) in kats.iter().zip(got) {
        assert_eq!(&got, want, "counter {c:08x?} key {k:08x?}");
    }
    // And the loss-draw counters of a few packets, against the Rust generator.
    let cases: Vec<([u32; 4], [u32; 2])> =
        (0..64).map(|i| ([i, 7 * i + 1, i % 10, i / 4], rng::key_of(2015))).collect();
    let got = g.philox(&cases).unwrap();
    for ((c, k), w) in cases.iter().zip(got) {
        assert_eq!(w, rng::philox4x32_10(*c, *k));
    }
}

#[test]
fn wgsl_schemes_give_the_errata_values() {
    let Some(g) = gpu("wgsl_schemes_give_the_errata_values") else { return };
    let plan = experiment("trials = 1\n").plan();
    let x = |t: i32| (1.5 * 0.7f64.powi(t) + 0.3 * t as f64 - 2.0) as f32;
    let got = g.predict_after(&plan, &[(Scheme::Ee, vec![0.8, 1.28]), (Scheme::Eef, (0..4).map(x).collect())]).unwrap();
    assert!((got[0] - 1.568).abs() < 2e-6, "{}", got[0]);
    assert!((got[1] + 0.43985).abs() < 2e-6, "{}", got[1]);
    // |b1| < ε is outside eef's domain (MODEL.md §3): linear, 2·x3 − x2, on both schemes.
    let h: Vec<f32> =
        [-3.3852598759614283f64, -6.929445054298529, 1.7170447917887888, 10.363534637876107].map(|x| x as f32).to_vec();
    let lin = h[3] + h[3] - h[2];
    let got = g.predict_after(&plan, &[(Scheme::Eef, h.clone()), (Scheme::Eeef, h)]).unwrap();
    assert_eq!(got, [lin, lin]);
}

#[test]
fn gpu_agrees_with_cpu_on_the_default_experiment() {
    let Some(g) = gpu("gpu_agrees_with_cpu_on_the_default_experiment") else { return };
    let v = validate(&g, &Experiment::default_experiment(), 256).unwrap();
    for c in &v.checks {
        eprintln!("{} {}: {}", if c.passed { "PASS" } else { "FAIL" }, c.name, c.detail);
    }
    for (cell, frac) in &v.full_run {
        eprintln!("full run {cell}: {:.1} %", 100.0 * frac);
    }
    assert_eq!(v.checks.len(), 7);
    for c in &v.checks {
        assert!(c.passed, "{}: {}", c.name, c.detail);
    }
}

#[test]
fn the_agreement_checks_catch_disagreement() {
    // No GPU needed: CPU results against perturbed copies of themselves.
    let exp = experiment("trials = 40\nschemes = [\"zoh\", \"eef\"]\n[swarm]\nsteps = 40\n[channel]\nalpha = [0.3]\n");
    let plan = exp.plan();
    let c = reference::run_chunk(&plan, Precision::F32, 0..40).unwrap();
    assert!(draws(&c, &c).passed && early_steps(&c, &c).passed && curves(&plan, &c, &c).passed);
    let mut lost = c.clone();
    lost[3].cells[1].lost[7] += 1;
    assert!(!draws(&lost, &c).passed);
    // 2 of 80 (trial, cell) pairs off by 2e-3 at step 12: 97.5 % < 99 %.
    let mut early = c.clone();
    early[0].cells[0].l[12] += 2e-3;
    early[1].cells[1].l[12] += 2e-3;
    let e = early_steps(&early, &c);
    assert!(!e.passed && e.detail.starts_with("78 of 80"), "{}", e.detail);
    // Every trial of one cell three times as far at step 20: beyond 2 % and 3 standard errors.
    let mut high = c.clone();
    high.iter_mut().for_each(|t| t.cells[1].l[20] *= 3.0);
    assert!(!curves(&plan, &high, &c).passed);
}

#[test]
fn gpu_chunks_do_not_change_a_result() {
    let Some(g) = gpu("gpu_chunks_do_not_change_a_result") else { return };
    let plan =
        experiment("trials = 12\nschemes = [\"eef\", \"ekf\"]\n[swarm]\nsteps = 40\n[channel]\nalpha = [0.5]\n").plan();
    let (whole, _) = g.run_chunk(&plan, 0..12).unwrap();
    let mut parts = g.run_chunk(&plan, 0..5).unwrap().0;
    parts.extend(g.run_chunk(&plan, 5..12).unwrap().0);
    assert!(whole == parts, "trial results depend on the chunk");
    // The budget caps the chunk. One trial here (10 robots, 2 cells, 41 steps) needs its start
    // 10·8 + the ideal twin 41·10·8 + series 2·2·41·16 + states 2·2·16 (series and states
    // twice, with their readback copies) = 6048 bytes; the whole run is one window of steps, so
    // nothing is saved between dispatches.
    assert_eq!(g.max_chunk(&plan, 6048 * 7).unwrap(), 7);
    assert_eq!(g.max_chunk(&plan, 6048 * 7 - 1).unwrap(), 6);
    assert!(g.max_chunk(&plan, 100).is_err(), "a budget below one trial is refused");
}

const SMALL: &str = "name = \"small\"\ntrials = 20\nschemes = [\"zoh\", \"eef\", \"kf-cv\"]\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.2, 0.5]\n";

#[test]
fn run_with_the_gpu_backend_writes_what_the_cpu_backend_writes() {
    let Some(_) = gpu("run_with_the_gpu_backend_writes_what_the_cpu_backend_writes") else { return };
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    for (backend, out) in [("cpu", "c"), ("gpu", "g"), ("gpu", "g2")] {
        let mut args = vec!["run", "small.toml", "--quiet", "--trials", "150", "--backend", backend, "--out", out];
        if out == "g2" {
            // 1 MiB holds 62 of these trials (start 80 + ideal 61·80 + series 2·6·61·16 +
            // states 2·6·16 = 16 864 bytes each): 3 chunks.
            args.extend(["--gpu-memory", "1"]);
        }
        let o = swarmplc(dir.path(), &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |d: &str, f: &str| fs::read_to_string(dir.path().join(d).join(f)).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&read("g", "manifest.json")).unwrap();
    assert_eq!(manifest["engine"]["backend"], "gpu");
    assert_ne!(manifest["engine"]["device"], "");
    let chunked: serde_json::Value = serde_json::from_str(&read("g2", "manifest.json")).unwrap();
    assert_eq!(chunked["engine"]["chunk_trials"], 62, "1 MiB forces several chunks");
    assert_eq!(read("g", "trials.csv"), read("g2", "trials.csv"), "chunking changed the GPU output");
    let (c, g) = (trials_of(&dir.path().join("c")), trials_of(&dir.path().join("g")));
    assert_eq!(c.len(), 150 * 6);
    let mut close = 0;
    for (a, b) in c.iter().zip(&g) {
        assert_eq!(
            (a.trial, &a.cell, a.summary.lost_fraction),
            (b.trial, &b.cell, b.summary.lost_fraction),
            "trial, cell and realised losses match exactly"
        );
        close += ((a.summary.l_mean - b.summary.l_mean).abs() <= 1e-3) as usize;
    }
    assert!(close as f64 >= 0.99 * c.len() as f64, "l_mean within 1e-3 in only {close} of {} rows", c.len());
}

#[test]
fn bad_gpu_requests_are_refused() {
    let Some(_) = gpu("bad_gpu_requests_are_refused") else { return };
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    for (args, words) in [
        (vec!["--backend", "gpu", "--precision", "f64"], "computes in f32"),
        (vec!["--backend", "gpu", "--adapter", "no-such-adapter"], "no adapter matches \"no-such-adapter\""),
        (vec!["--backend", "gpu", "--gpu-memory", "0"], "--gpu-memory 0"),
    ] {
        let mut a = vec!["run", "small.toml", "--quiet"];
        a.extend(args);
        let o = swarmplc(dir.path(), &a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.lines().any(|l| l.starts_with("error") && l.contains(words)), "{a:?}: {err}");
        assert!(!dir.path().join("results").exists());
    }
    // A budget below one trial is a fixable request: exit 2, naming what one trial needs.
    fs::write(dir.path().join("big.toml"), "name = \"big\"\ntrials = 2\n[swarm]\nrobots = 600\nsteps = 200\n").unwrap();
    let o = swarmplc(dir.path(), &["run", "big.toml", "--quiet", "--backend", "gpu", "--gpu-memory", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        common::first_error_line(&o).contains("one trial needs")
            && common::first_error_line(&o).contains("--gpu-memory")
    );
    assert!(!dir.path().join("results").exists());
}

#[test]
fn adapters_lists_the_adapter_in_use() {
    let Some(g) = gpu("adapters_lists_the_adapter_in_use") else { return };
    let o = swarmplc(Path::new("."), &["adapters"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let name = g.describe();
    let short = name.split(" (").next().unwrap();
    assert!(out.contains(short) && out.contains("max_storage_buffer_binding_size"), "{out}");
}

#[test]
fn a_gpu_run_that_fails_mid_way_resumes_to_the_same_bytes() {
    let Some(_) = gpu("a_gpu_run_that_fails_mid_way_resumes_to_the_same_bytes") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("small.toml"), SMALL).unwrap();
    let run = |out: &str, extra: &[&str], fault: bool| {
        let mut c = bin();
        c.current_dir(d)
            .args(["run", "small.toml", "--quiet", "--backend", "gpu", "--chunk", "6", "--out", out])
            .args(extra);
        if fault {
            c.env("SWARMPLC_FAULT_AFTER_CHUNK", "2");
        }
        c.output().unwrap()
    };
    let o = run("f", &[], true);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    assert!(run("f", &["--resume"], false).status.success());
    assert!(run("whole", &[], false).status.success());
    for f in ["trials.csv", "curves.csv"] {
        assert_eq!(fs::read(d.join("f").join(f)).unwrap(), fs::read(d.join("whole").join(f)).unwrap(), "{f}");
    }
}

#[test]
fn without_any_adapter_gpu_is_an_error_and_auto_falls_back() {
    // Point the Vulkan loader at a driver that does not exist: wgpu then sees no adapter.
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let run = |backend: &str| {
        bin()
            .current_dir(dir.path())
            .args(["run", "small.toml", "--backend", backend, "--out", backend])
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("WGPU_BACKEND", "vulkan")
            .output()
            .unwrap()
    };
    let o = run("gpu");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--backend gpu: no GPU adapter found") && err.contains("--backend cpu"), "{err}");
    assert!(!dir.path().join("gpu").exists());
    let o = run("auto");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("backend auto: using the CPU engine"), "{err}");
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("auto/manifest.json")).unwrap()).unwrap();
    assert_eq!(m["engine"]["backend"], "cpu");
    assert_eq!(m["backend_requested"], "auto");
}

#[test]
fn a_divergent_run_is_the_same_bytes_on_both_engines() {
    // lavapipe rounds as the CPU does, so freezing happens at the same step on both engines.
    let Some(g) = gpu("a_divergent_run_is_the_same_bytes_on_both_engines") else { return };
    let dir = tempfile::tempdir().unwrap();
    let exp =
        "name = \"dv\"\ntrials = 16\nschemes = [\"zoh\", \"linear\", \"eef\", \"eeef\"]\n[channel]\nalpha = [0.9]\n";
    fs::write(dir.path().join("dv.toml"), exp).unwrap();
    for backend in ["cpu", "gpu"] {
        let o = swarmplc(
            dir.path(),
            &["run", "dv.toml", "--quiet", "--bootstrap", "0", "--backend", backend, "--out", backend],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let rows = trials_of(&dir.path().join("gpu"));
    assert!(rows.iter().filter(|r| r.summary.diverge_step.is_some()).count() >= 24, "most runaway cells diverge");
    same_tables(&g, &experiment(exp), &dir.path().join("cpu"), &dir.path().join("gpu"), "divergent run");
}

/// Every shipped experiment (Gilbert–Elliott, sensor noise, the conceal horizon, a finite
/// range, divergence at high α, parameter sweeps, the global frame) runs on the GPU engine to
/// the CPU engine's bytes on lavapipe, at a few trials each.
#[test]
fn every_shipped_experiment_runs_on_the_gpu_to_the_cpu_bytes() {
    let Some(g) = gpu("every_shipped_experiment_runs_on_the_gpu_to_the_cpu_bytes") else { return };
    let dir = tempfile::tempdir().unwrap();
    let experiments = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments");
    let mut names: Vec<_> = fs::read_dir(&experiments)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 9, "{names:?}");
    for path in names {
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        for backend in ["cpu", "gpu"] {
            let out = format!("{stem}-{backend}");
            let file = path.to_str().unwrap();
            let o =
                swarmplc(dir.path(), &["run", file, "--quiet", "--trials", "6", "--backend", backend, "--out", &out]);
            assert!(o.status.success(), "{stem} on {backend}: {}", String::from_utf8_lossy(&o.stderr));
        }
        let exp = Experiment::load(&path, &["trials=6".parse().unwrap()]).unwrap();
        let out = |b: &str| dir.path().join(format!("{stem}-{b}"));
        same_tables(&g, &exp, &out("cpu"), &out("gpu"), &stem);
    }
}

/// A run in windows of steps (forced to 7 steps a window, on any adapter; llvmpipe needs them
/// for 70 robots anyway) saves every robot's position, link memories and flags between them
/// (filters, Gilbert–Elliott chains, horizon counts, range freshness). The result is the
/// reference engine's.
#[test]
fn a_run_in_windows_of_steps_is_the_reference_engines_run() {
    let Some(g) = gpu("a_run_in_windows_of_steps_is_the_reference_engines_run") else { return };
    g.cap_window(7);
    let plan = experiment(
        "trials = 3\nschemes = [\"eef\", \"ekf\"]\n[swarm]\nrobots = 70\nsteps = 210\nrange = 4.0\nconceal_horizon = 3\n[channel]\nmodel = \"gilbert-elliott\"\nburst = 3.0\nnoise = 0.01\nalpha = [0.3]\n",
    )
    .plan();
    let (gpu_run, cpu) = both_engines(&g, &plan);
    agree(&g, &plan, &gpu_run, &cpu, "the windowed run");
    assert!(cpu.iter().all(|t| t.cells.iter().all(|c| c.packets > 0)), "losses were drawn");
}

/// `validate` holds the GPU to the CPU check by check on the experiments with the channel and
/// swarm extensions too: the one-step check loads each link's chain state, loss run and range
/// freshness along with its memory.
#[test]
fn validate_passes_on_the_extensions() {
    let Some(g) = gpu("validate_passes_on_the_extensions") else { return };
    for name in ["bursty", "noise", "horizon", "range"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments").join(format!("{name}.toml"));
        let v = validate(&g, &Experiment::load(&path, &[]).unwrap(), 16).unwrap();
        assert_eq!(v.checks.len(), 7);
        for c in &v.checks {
            assert!(c.passed, "{name}: {}: {}", c.name, c.detail);
        }
    }
}

/// The GPU engine's results equal the reference engine's in the global frame, for the smallest
/// swarm, and where extrapolation overflows f32 (the discarded step of MODEL.md §6) rather than
/// crossing the divergence limit.
#[test]
fn the_gpu_run_is_the_reference_run_in_the_global_frame_at_overflow_and_for_three_robots() {
    let Some(g) = gpu("the_gpu_run_is_the_reference_run_in_the_global_frame_at_overflow_and_for_three_robots") else {
        return;
    };
    let all = common::every_scheme();
    let cases = [
        format!("trials = 5\n{all}\n[swarm]\nsteps = 60\nframe = \"global\"\n[channel]\nalpha = [0.5]\n"),
        "trials = 6\nschemes = [\"linear\", \"eeef\"]\n[swarm]\ndiverge_limit = 1e9\n[channel]\nalpha = [0.95]\n"
            .into(),
        format!("trials = 5\n{all}\n[swarm]\nrobots = 3\nsteps = 50\n[channel]\nalpha = [0.5]\n"),
    ];
    let mut diverged = 0;
    for text in &cases {
        let plan = experiment(text).plan();
        let (gpu_run, cpu) = both_engines(&g, &plan);
        agree(&g, &plan, &gpu_run, &cpu, text);
        diverged += cpu.iter().flat_map(|t| &t.cells).filter(|c| c.diverge_step.is_some()).count();
    }
    assert!(diverged > 0, "the overflow case diverges");
}

/// A dispatch of more workgroups than a row holds (65 535) folds into rows: two cells of one
/// scheme with enough trials for the adapter's workgroup size (8 trials on llvmpipe, 32 on a
/// hardware GPU) make one dispatch past a row. The results are the reference engine's.
#[test]
fn a_dispatch_beyond_65535_workgroups_folds_into_rows() {
    let Some(g) = gpu("a_dispatch_beyond_65535_workgroups_folds_into_rows") else { return };
    let per_group = g.trials_per_group(3) as u64;
    let trials = ((g.dispatch_row() as u64 / 2 + 1) * per_group).next_power_of_two();
    assert!(2 * trials / per_group > g.dispatch_row() as u64, "the dispatch is past one row");
    let plan = experiment(&format!(
        "trials = {trials}\nschemes = [\"zoh\"]\n[swarm]\nrobots = 3\nsteps = 2\n[channel]\nalpha = [0.2, 0.5]\n"
    ))
    .plan();
    assert_eq!(g.max_chunk(&plan, 1 << 30).unwrap(), trials, "one chunk");
    let (gpu_run, cpu) = both_engines(&g, &plan);
    agree(&g, &plan, &gpu_run, &cpu, "the folded dispatch");
}
