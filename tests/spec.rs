//! Experiment files beyond their single keys: `[sweep]`, `--set` and `show`.

mod common;
use common::{first_error_line, stderr, stdout, swarmplc, trials_of};

use std::fs;
use swarmplc::spec::document::{to_toml, Set};
use swarmplc::spec::Experiment;

const SWEEP: &str = "name = \"sw\"\ntrials = 4\nschemes = [\"zoh\", \"eef\"]\n[swarm]\nsteps = 20\n[channel]\nalpha = [0.2, 0.5]\n[sweep]\nswarm.dt = [0.05, 0.1, 0.2]\nswarm.frame = [\"relative\", \"global\"]\nchannel.noise = [0.0]\n";

#[test]
fn a_sweep_is_every_combination_first_key_slowest() {
    let e = Experiment::parse(SWEEP, "t", "t").unwrap();
    let keys: Vec<&str> = e.sweep.iter().map(|a| a.key.as_str()).collect();
    assert_eq!(keys, ["swarm.dt", "swarm.frame", "channel.noise"], "the file's order");
    let points: Vec<String> =
        e.points.iter().map(|p| p.values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")).collect();
    assert_eq!(
        points,
        ["0.05 relative 0", "0.05 global 0", "0.1 relative 0", "0.1 global 0", "0.2 relative 0", "0.2 global 0"]
    );
    assert_eq!(e.points[3].swarm.dt, 0.1);
    assert_eq!(e.points[3].swarm.frame.name(), "global");
    // Cells: point × α × scheme.
    let plan = e.plan();
    assert_eq!(plan.cells.len(), 6 * 2 * 2);
    assert_eq!((plan.cells[5].point, plan.cells[5].alpha, plan.cells[5].scheme.name()), (1, 0.2, "eef"));
    // The points' own defaults: robots swept without init_side get 2√n each.
    let r = Experiment::parse("[sweep]\nswarm.robots = [4, 16]\n", "t", "t").unwrap();
    assert_eq!((r.points[0].swarm.init_side, r.points[1].swarm.init_side), (4.0, 8.0));
}

#[test]
fn a_sweep_writes_one_column_per_key() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("sw.toml"), SWEEP).unwrap();
    let o = swarmplc(dir.path(), &["run", "sw.toml", "--quiet", "--backend", "cpu", "--bootstrap", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("results/sw");
    for (f, head) in [
        ("trials.csv", "trial,dt,frame,noise,alpha,scheme,"),
        ("curves.csv", "dt,frame,noise,alpha,scheme,step,"),
        ("summary.csv", "dt,frame,noise,alpha,scheme,trials,"),
        ("pairs.csv", "dt,frame,noise,alpha,scheme_a,scheme_b,"),
    ] {
        assert!(fs::read_to_string(out.join(f)).unwrap().starts_with(head), "{f}");
    }
    let rows = trials_of(&out);
    assert_eq!(rows.len(), 4 * 6 * 2 * 2);
    assert_eq!(rows[7].cell.to_string(), "dt 0.05, frame global, noise 0, alpha 0.5, scheme eef");
}

#[test]
fn set_overrides_any_key_and_show_prints_what_reads_back() {
    let sets: Vec<Set> = [
        "swarm.robots=12",
        "channel.alpha=[0.1, 0.3]",
        "name=renamed",
        "swarm.frame=global",
        "sweep.swarm.dt=[0.05,0.1]",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect();
    let e = Experiment::parse_with(SWEEP, "t", "t", &sets).unwrap();
    assert_eq!(
        (e.swarm.robots, e.alphas.clone(), e.name.as_str(), e.swarm.frame.name()),
        (12, vec![0.1, 0.3], "renamed", "global")
    );
    assert_eq!(e.sweep[0].values.len(), 2, "the sweep's dt list replaced");
    // show: the resolved experiment as a file, which reads back to the same experiment.
    for exp in [e, Experiment::default_experiment(), Experiment::parse(SWEEP, "t", "t").unwrap()] {
        let text = to_toml(&exp);
        let back = Experiment::parse(&text, "shown", "x").unwrap();
        assert_eq!(back, exp, "{text}");
    }
    let dir = tempfile::tempdir().unwrap();
    let o = swarmplc(dir.path(), &["show", "--set", "trials=7"]);
    assert!(o.status.success());
    // Another experiment than the file's: another name, so another folder.
    assert!(
        stdout(&o).contains("trials = 7\n") && stdout(&o).contains("name = \"default-trials-7\""),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_scalar_is_a_one_element_list_and_set_names_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("one.toml"), "schemes = \"ee\"\ntrials = 3\n[swarm]\nsteps = 5\n[channel]\nalpha = 0.3\n")
        .unwrap();
    let listed = "schemes = [\"ee\"]\ntrials = 3\n[swarm]\nsteps = 5\n[channel]\nalpha = [0.3]\n";
    assert_eq!(
        Experiment::parse(&fs::read_to_string(d.join("one.toml")).unwrap(), "one", "one").unwrap(),
        Experiment::parse(listed, "one", "one").unwrap()
    );
    let run = |args: &[&str]| {
        let o = swarmplc(d, &[&["run", "one.toml", "--quiet", "--bootstrap", "0", "--backend", "cpu"], args].concat());
        assert!(o.status.success(), "{}", stderr(&o));
    };
    run(&[]);
    run(&["--set", "channel.alpha=0.1", "--set", "schemes=[\"ee\", \"zoh\"]"]);
    run(&["--set", "channel.alpha=0.1", "--set", "name=mine"]);
    for folder in ["one", "one-alpha-0.1-schemes-ee_zoh", "mine"] {
        assert!(d.join("results").join(folder).join("manifest.json").is_file(), "{folder}");
    }
    let long = format!("sweep.swarm.robots=[{}]", (3..60).map(|n| n.to_string()).collect::<Vec<_>>().join(","));
    let o = swarmplc(d, &["show", "one.toml", "--set", &long]);
    let name = stdout(&o).lines().find(|l| l.starts_with("name = ")).unwrap().to_string();
    assert!(name.starts_with("name = \"one-set-") && name.len() == "name = \"one-set-12345678\"".len(), "{name}");
}

#[test]
fn bad_sweeps_and_sets_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (sweep, words) in [
        ("swarm.robotz = [3]", "sweep.swarm.robotz: unknown key; allowed: robots"),
        ("channel.alpha = [0.1]", "sweep.channel.alpha is not allowed: list α in channel.alpha"),
        ("swarm.dt = []", "sweep.swarm.dt must be a list of at least one value"),
        ("swarm.dt = 0.1", "sweep.swarm.dt must be a list"),
        ("swarm.dt = [0.1, 0.1]", "sweep.swarm.dt[1] = 0.1 repeats an earlier value"),
        ("swarm.robots = [5, 2000]", "sweep swarm.robots[1]: swarm.robots = 2000 is out of range: allowed 3 ≤ swarm.robots ≤ 1024"),
        ("swarm.dt = [0.1, -1.0]", "sweep swarm.dt[1]: swarm.dt = -1 is not allowed"),
        ("robots = [3]", "sweep.robots is not allowed"),
        ("swarm.dt = [0.1, true]", "sweep.swarm.dt[1] = true is not allowed"),
        ("swarm.steps = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]\nswarm.dt = [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1]\nswarm.robots = [3, 4, 5, 6, 7, 8, 9, 10, 11, 12]", "[sweep] makes more than 1024 points"),
    ] {
        fs::write(dir.path().join("e.toml"), format!("trials = 2\n[sweep]\n{sweep}\n")).unwrap();
        let o = swarmplc(dir.path(), &["run", "e.toml", "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{sweep}: {}", stderr(&o));
        assert!(first_error_line(&o).contains(words), "{sweep}: {}", first_error_line(&o));
        assert!(!dir.path().join("results").exists());
    }
    for (set, words) in [
        ("robots", "--set robots is not allowed: write KEY=VALUE"),
        ("swarm..robots=3", "--set swarm..robots=3 is not allowed"),
        ("trials.x=3", "--set trials.x: trials is not a table"),
        ("swarm.robots=2", "swarm.robots = 2 is out of range"),
        ("swarm.robotz=2", "--set swarm.robotz=2: unknown key `robotz`"),
    ] {
        let o = swarmplc(dir.path(), &["run", "--quiet", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(words), "{set}: {}", stderr(&o));
    }
}

#[test]
fn bad_margins_and_families_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for (report, words) in [
        ("margin.l_mean = -1", "report.margin.l_mean = -1 is not allowed: a finite number ≥ 0"),
        ("margin.convergence = nan", "report.margin.convergence = NaN is not allowed: a finite number ≥ 0"),
        ("margin.convergence = inf", "report.margin.convergence = inf is not allowed: a finite number ≥ 0"),
        ("margin.width = 2", "unknown key `width`, expected `l_mean` or `convergence`"),
        ("family = \"both\"", "report.family = \"both\" is not allowed: \"alpha\""),
        ("precision.l_mean = 0", "report.precision.l_mean = 0 is not allowed: a finite number > 0"),
        ("precision.convergence = -0.5", "report.precision.convergence = -0.5 is not allowed: a finite number > 0"),
        ("precision.l_mean = nan", "report.precision.l_mean = NaN is not allowed: a finite number > 0"),
    ] {
        fs::write(dir.path().join("e.toml"), format!("trials = 2\n[report]\n{report}\n")).unwrap();
        let o = swarmplc(dir.path(), &["run", "e.toml", "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{report}: {}", stderr(&o));
        assert!(first_error_line(&o).contains(words), "{report}: {}", first_error_line(&o));
        assert_eq!(stderr(&o).lines().filter(|l| l.starts_with("error")).count(), 1, "{report}: {}", stderr(&o));
        assert!(!dir.path().join("results").exists());
    }
    let o = swarmplc(dir.path(), &["run", "--quiet", "--set", "report.margin.l_mean=-2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("report.margin.l_mean = -2 is not allowed"), "{}", stderr(&o));
    assert!(!dir.path().join("results").exists());
}
