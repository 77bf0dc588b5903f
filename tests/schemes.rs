//! Schemes of the experiment file's own (docs/schemes.md): the paper's six written as programs
//! give their built-ins' bytes on every engine, a bad program is refused at load with its line
//! and column, and random programs agree between the CPU engines.

mod common;
use common::{agree, bin, first_error_line, gpu, stderr, stdout, swarmplc};

use proptest::prelude::*;
use std::fs;
use std::path::Path;
use swarmplc::engine::{CpuEngine, Engine};
use swarmplc::model::outcome::TrialResult;
use swarmplc::model::plan::Plan;
use swarmplc::model::real::Precision;
use swarmplc::model::scheme::Scheme;
use swarmplc::spec::document::Set;
use swarmplc::spec::Experiment;

const PAPER: [&str; 6] = ["zoh", "linear", "ee", "eee", "eef", "eeef"];

fn custom(sets: &[&str]) -> Experiment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/custom_schemes.toml");
    let sets: Vec<Set> = sets.iter().map(|s| s.parse().unwrap()).collect();
    Experiment::load(&path, &sets).unwrap()
}

fn run(engine: &Engine, plan: &Plan, precision: Precision) -> Vec<TrialResult> {
    engine.run_chunk(plan, precision, plan.trials.clone()).unwrap().0
}

/// Every cell of `my_NAME` equals the cell of built-in NAME at the same point and α.
fn programs_equal_builtins(exp: &Experiment, plan: &Plan, results: &[TrialResult], what: &str) {
    let mut checked = 0;
    for (c, cell) in plan.cells.iter().enumerate() {
        let Some(builtin) = cell.scheme.name().strip_prefix("my_") else { continue };
        let twin = plan
            .cells
            .iter()
            .position(|o| o.point == cell.point && o.alpha == cell.alpha && o.scheme.name() == builtin)
            .unwrap_or_else(|| panic!("{what}: no cell of {builtin} beside {}", cell.scheme));
        for t in results {
            assert!(
                t.cells[c] == t.cells[twin],
                "{what}: trial {}, {} differs from {builtin} at α = {}",
                t.trial,
                cell.scheme,
                cell.alpha
            );
            checked += 1;
        }
    }
    assert_eq!(checked, PAPER.len() * exp.alphas.len() * exp.points.len() * results.len(), "{what}: every pair");
}

#[test]
fn the_paper_schemes_as_programs_give_the_builtins_bytes_on_both_cpu_engines() {
    // The plain step, and the step with range and a conceal horizon (the other code path).
    for sets in [&["trials=24"][..], &["trials=16", "swarm.range=4.0", "swarm.conceal_horizon=3", "channel.noise=0.01"]]
    {
        let exp = custom(sets);
        let plan = exp.plan();
        for engine in [CpuEngine::Simd, CpuEngine::Reference] {
            for precision in [Precision::F32, Precision::F64] {
                let what = format!("{} {} {sets:?}", engine.name(), precision.name());
                programs_equal_builtins(&exp, &plan, &run(&Engine::Cpu(engine), &plan, precision), &what);
            }
        }
    }
}

#[test]
fn the_paper_schemes_as_programs_give_the_builtins_bytes_on_the_gpu() {
    let Some(g) = gpu("the_paper_schemes_as_programs_give_the_builtins_bytes_on_the_gpu") else { return };
    let exp = custom(&["trials=6", "swarm.steps=120"]);
    let plan = exp.plan();
    let (gpu_run, _) = g.run_chunk(&plan, plan.trials.clone()).unwrap();
    let cpu = run(&Engine::Cpu(CpuEngine::Reference), &plan, Precision::F32);
    // Every cell against the CPU (the bytes on lavapipe, `validate`'s checks on hardware),
    // then the programs against their built-ins on the GPU itself.
    agree(&g, &plan, &gpu_run, &cpu, "custom_schemes on the GPU");
    if g.rounds_as_the_cpu() {
        programs_equal_builtins(&exp, &plan, &gpu_run, "gpu");
    }
}

/// An experiment file holding `[scheme.NAME]` with `needs` and `predict`.
fn file_with(dir: &Path, name: &str, needs: &str, predict: &str) -> String {
    let path = dir.join("e.toml");
    let needs = if needs.is_empty() { String::new() } else { format!("needs = {needs}\n") };
    let text = format!(
        "trials = 4\nschemes = [\"zoh\", \"{name}\"]\n[swarm]\nrobots = 4\nsteps = 12\n[channel]\nalpha = [0.5]\n[scheme.{name}]\n{needs}predict = {}\n",
        toml::Value::String(predict.into())
    );
    fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn a_bad_program_is_refused_at_load_with_its_line_column_and_what_was_expected() {
    let dir = tempfile::tempdir().unwrap();
    let deep = format!("{}x3{}", "(".repeat(70), ")".repeat(70));
    let long = format!("x3{}", " + é".repeat(900));
    let cases: Vec<(&str, &str, &str, &str)> = vec![
        // (name, needs, program, what the error line says)
        ("mine", "2", "x3 +", "line 1, column 5: expected a number, a name, a call, `(` or `if`, found the end"),
        ("mine", "2", "x3 + y", "line 1, column 6: unknown name y"),
        ("mine", "2", "foo(x3)", "line 1, column 1: unknown function foo"),
        ("mine", "2", "min(x3)", "line 1, column 1: min takes 2 arguments, got 1"),
        ("mine", "2", "let a = x3\nx0 + a", "line 2, column 1: x0 is not in memory: with needs = 2"),
        ("mine", "2", "x3 < 1", "line 1, column 1: expected a number here, found a condition"),
        ("mine", "2", "if x3 then 1 else 2", "line 1, column 4: expected a condition here"),
        ("mine", "2", "if x3 < 1 then 1", "line 1, column 17: expected `else`"),
        ("mine", "2", "let a = 1; let a = 2; a", "line 1, column 16: a is already bound"),
        ("mine", "2", "let x3 = 1; x3", "line 1, column 5: x3 is a built-in name"),
        ("mine", "2", "x3 x2", "line 1, column 4: expected an operator or the end of the program"),
        ("mine", "2", "let a = x3 a", "line 1, column 12: expected an operator, or `;` or a new line"),
        ("mine", "2", "(x3 + x2", "line 1, column 9: expected `)`"),
        ("mine", "2", "1e999", "line 1, column 1: this number is beyond the float range"),
        ("mine", "2", "x3 × 2", "line 1, column 4: expected an operator or the end of the program, found `×"),
        ("mine", "2", &deep, "at most 64 levels of nesting"),
        ("mine", "2", &long, "over the limit of 4096"),
        ("eef", "2", "x3", "scheme.eef: \"eef\" is a built-in scheme's name"),
        ("mine", "5", "x3", "scheme.mine.needs = 5 is out of range: allowed 1 ≤ needs ≤ 4"),
    ];
    for (name, needs, program, want) in cases {
        let file = file_with(dir.path(), name, needs, program);
        let out = swarmplc(dir.path(), &["run", &file, "--backend", "cpu", "--out", "out"]);
        let line = first_error_line(&out);
        assert_eq!(out.status.code(), Some(2), "{program:?}: {}", stderr(&out));
        assert!(
            line.contains(&format!("scheme.{name}")) && line.contains(want),
            "{program:?}: got {line:?}, want {want:?}"
        );
        assert!(!dir.path().join("out").exists(), "{program:?}: nothing is written");
    }
    // The line of the program and a caret under the place follow the message.
    let file = file_with(dir.path(), "mine", "2", "let a = x3\nx3 + 0.5 * y");
    let err = stderr(&swarmplc(dir.path(), &["show", &file]));
    assert!(err.contains("line 2, column 12: unknown name y"), "{err}");
    assert!(err.contains("\n    x3 + 0.5 * y\n               ^"), "{err}");
}

#[test]
fn a_program_is_evaluated_as_written() {
    let dir = tempfile::tempdir().unwrap();
    // Closed forms of samples 1, 2, 4, 8 (x0 … x3), in f64.
    let cases = [
        ("x3 - x2 - x1", 2.0),
        ("x3 - (x2 - x1)", 6.0),
        ("2 + x3 * x1 / x0", 18.0),
        ("-x3 * 2", -16.0),
        ("- - x3", 8.0),
        ("if x3 > x2 and not (x0 == 2) then x3 else x0", 8.0),
        ("if x3 < x2 or x0 != 1 then 1 else if x1 >= 2 then 2 else 3", 2.0),
        (
            "let a = x3 - x2; let b = a * a\n# a comment\nb + min(a, x0) + max(dt, du) + eps / eps",
            16.0 + 1.0 + 1.0 + 1.0,
        ),
        ("sqrt(x3 + x3) + abs(x0 - x1)", 5.0),
        ("ln(exp(x1))", 2.0),
        // A new line ends a line (a `let`), but not inside parentheses.
        ("let a = x3\n- x2 + 0 * a", -4.0),
        ("(x3\n- x2)", 4.0),
        // Not finite: hold (the last value).
        ("x3 / (x2 - x2)", 8.0),
        ("sqrt(-x3)", 8.0),
    ];
    for (program, want) in cases {
        let file = file_with(dir.path(), "mine", "4", program);
        let out = swarmplc(dir.path(), &["predict", "--scheme", "mine", &file, "1", "2", "4", "8"]);
        assert!(out.status.success(), "{program}: {}", stderr(&out));
        assert_eq!(stdout(&out).trim(), format!("mine\t{}", swarmplc::model::real::fmt_num(want)), "{program}");
    }
    // Without needs, as many as the oldest x named.
    let file = file_with(dir.path(), "mine", "", "x3 + x1");
    let shown = stdout(&swarmplc(dir.path(), &["show", &file]));
    assert!(shown.contains("[scheme.mine]\nneeds = 3\npredict = \"x3 + x1\""), "{shown}");
}

#[test]
fn a_user_scheme_goes_wherever_a_scheme_name_goes() {
    let dir = tempfile::tempdir().unwrap();
    let file = file_with(dir.path(), "damped", "2", "x3 + 0.5 * (x3 - x2)");
    let ok = |args: &[&str]| {
        let out = swarmplc(dir.path(), args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        stdout(&out)
    };
    ok(&["trace", &file, "--trial", "1", "--alpha", "0.5", "--scheme", "damped", "--out", "t.csv"]);
    assert!(fs::read_to_string(dir.path().join("t.csv")).unwrap().lines().count() > 12);
    let bench = ok(&["bench", "--trials", "8", "--repeat", "1", "--scheme", "eef,damped", "--file", &file]);
    assert!(bench.contains("simd damped/eef rate ratio"), "{bench}");
    ok(&["run", &file, "--backend", "cpu", "--out", "r"]);
    let r = dir.path().join("r");
    let summary = fs::read_to_string(r.join("summary.csv")).unwrap();
    assert!(summary.lines().any(|l| l.contains(",damped,")), "{summary}");
    let claims = fs::read_to_string(r.join("claims.csv")).unwrap();
    assert!(claims.contains("damped against every other scheme"), "{claims}");
    let manifest = fs::read_to_string(r.join("manifest.json")).unwrap();
    assert!(manifest.contains("x3 + 0.5 * (x3 - x2)"), "the manifest holds the program");
    // The report rebuilds from the folder alone.
    ok(&["report", "r"]);
    // Shards of different programs do not merge.
    ok(&["run", &file, "--backend", "cpu", "--shard", "0/2", "--out", "s0"]);
    let other = file_with(dir.path(), "damped", "2", "x3 + 0.25 * (x3 - x2)");
    ok(&["run", &other, "--backend", "cpu", "--shard", "1/2", "--out", "s1"]);
    let out = swarmplc(dir.path(), &["merge", "s0", "s1", "--out", "m"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!dir.path().join("m").exists());
    let _ = bin;
}

/// A random well-formed program over x1 .. x3 of `depth` levels at most.
fn program(depth: u32) -> BoxedStrategy<String> {
    let leaf = prop_oneof![
        Just("x1".to_string()),
        Just("x2".to_string()),
        Just("x3".to_string()),
        Just("eps".to_string()),
        Just("dt".to_string()),
        (-4.0f64..4.0).prop_map(|x| format!("{x:.3}")),
    ];
    leaf.prop_recursive(depth, 24, 3, |inner| {
        let cond = (inner.clone(), inner.clone(), 0..6usize)
            .prop_map(|(a, b, k)| format!("({a}) {} ({b})", ["<", "<=", ">", ">=", "==", "!="][k]));
        prop_oneof![
            (inner.clone(), inner.clone(), 0..4usize)
                .prop_map(|(a, b, k)| format!("({a}) {} ({b})", ["+", "-", "*", "/"][k])),
            inner.clone().prop_map(|a| format!("-({a})")),
            (inner.clone(), 0..4usize).prop_map(|(a, k)| format!("{}({a})", ["abs", "sqrt", "exp", "ln"][k])),
            (inner.clone(), inner.clone(), any::<bool>())
                .prop_map(|(a, b, m)| format!("{}({a}, {b})", if m { "min" } else { "max" })),
            (cond.clone(), cond, inner.clone(), inner.clone(), any::<bool>()).prop_map(|(c, d, a, b, and)| {
                format!("if ({c}) {} not ({d}) then {a} else {b}", if and { "and" } else { "or" })
            }),
        ]
    })
    .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_programs_agree_between_the_cpu_engines(p in program(4), needs in 3usize..=4) {
        let text = format!(
            "trials = 9\nschemes = [\"mine\"]\n[swarm]\nrobots = 5\nsteps = 40\n[channel]\nalpha = [0.4]\n[scheme.mine]\nneeds = {needs}\npredict = {}\n",
            toml::Value::String(format!("let a = x3 - x2\n{p} + a * 0"))
        );
        let exp = Experiment::parse(&text, "random", "random").unwrap();
        let plan = exp.plan();
        prop_assert!(exp.schemes[0].program().is_some());
        for precision in [Precision::F32, Precision::F64] {
            let simd = run(&Engine::Cpu(CpuEngine::Simd), &plan, precision);
            let reference = run(&Engine::Cpu(CpuEngine::Reference), &plan, precision);
            prop_assert!(simd == reference, "{} {p}", precision.name());
        }
    }
}

#[test]
fn the_schemes_page_and_the_file_name_the_same_programs() {
    // docs/schemes.md's eef is the file's my_eef, word for word.
    let doc = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schemes.md")).unwrap();
    let exp = custom(&[]);
    let my_eef = exp.definitions.iter().find(|s| s.name() == "my_eef").unwrap().program().unwrap();
    assert!(doc.contains(my_eef.source.trim()), "docs/schemes.md shows my_eef as the file has it");
    assert!(exp.schemes.iter().filter(|s| matches!(s, Scheme::User(_))).count() == 8);
}

#[test]
fn exp_and_ln_agree_between_the_gpu_and_the_cpu_within_1e_6_relative() {
    let Some(g) = gpu("exp_and_ln_agree_between_the_gpu_and_the_cpu_within_1e_6_relative") else { return };
    let text =
        "trials = 4\nschemes = [\"growth\"]\n[scheme.growth]\nneeds = 2\npredict = \"exp(x3) + ln(abs(x2) + 1)\"\n";
    let exp = Experiment::parse(text, "test", "test").unwrap();
    let plan = exp.plan();
    let s = exp.schemes[0];
    let cases: Vec<(Scheme, Vec<f32>)> =
        (0..500).map(|i| (s, vec![(i as f32 * 0.37).sin() * 3.0, (i as f32 * 0.11).cos() * 3.0])).collect();
    let got = g.predict_after(&plan, &cases).unwrap();
    let k = swarmplc::model::params::Consts::<f32>::new(&plan.points[0].swarm);
    for ((_, h), g) in cases.iter().zip(got) {
        let want = swarmplc::model::conceal::predict_after(s, h, &k);
        assert!(((g - want) / want).abs() <= 1e-6, "{h:?}: GPU {g}, CPU {want}");
    }
}

#[test]
fn every_scheme_of_the_file_has_a_look_of_its_own() {
    let exp = custom(&[]);
    let looks: Vec<_> = exp.schemes.iter().map(|s| s.style()).collect();
    for (i, a) in looks.iter().enumerate() {
        for (j, b) in looks.iter().enumerate().skip(i + 1) {
            assert!(a != b, "{} and {} are drawn alike", exp.schemes[i], exp.schemes[j]);
        }
    }
}
