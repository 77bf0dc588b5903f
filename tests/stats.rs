//! Statistics against scipy, statsmodels and lifelines (fixtures made by
//! tests/fixtures/make_stats_fixtures.py), and the report tables against values recomputed from
//! trials.csv.

mod common;
use common::{pairs_of, summary_of, swarmplc, trials_of};

use std::fs;
use swarmplc::model::scheme::Scheme;
use swarmplc::report::claims::{claims, p_words, Verdict};
use swarmplc::report::inference::{hl_interval, km_median, mcnemar, paired_t, restricted, wilson};
use swarmplc::report::stats::{
    bootstrap_ci, hodges_lehmann, holm, iqm, mean, median, sd, signed_rank, wilcoxon_p, Stream,
};
use swarmplc::report::summary::{Column, Stats};
use swarmplc::report::tables::Layout;
use swarmplc::spec::Experiment;

fn fixtures() -> serde_json::Value {
    serde_json::from_str(include_str!("data/stats_fixtures.json")).unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn summaries_and_wilcoxon_match_scipy() {
    let f = fixtures();
    let cases = f["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 11);
    for c in cases {
        let x = floats(&c["x"]);
        for (name, got) in [("median", median(&x)), ("iqm", iqm(&x)), ("mean", mean(&x)), ("sd", sd(&x))] {
            let want = c[name].as_f64().unwrap();
            assert!(close(got.unwrap(), want, 1e-12), "{name} of {x:?}: {got:?} vs {want}");
        }
        let (got, want) = (wilcoxon_p(&x).unwrap(), c["wilcoxon_p"].as_f64().unwrap());
        assert!(close(got, want, 1e-9), "wilcoxon of {x:?}: {got} vs {want}");
    }
}

#[test]
fn signed_ranks_and_hodges_lehmann_match_scipy_and_brute_force() {
    for c in fixtures()["cases"].as_array().unwrap() {
        let x = floats(&c["x"]);
        let t = signed_rank(&x).unwrap();
        let w_plus = c["w_plus"].as_f64().unwrap();
        assert!(close(t.w_plus, w_plus, 1e-12), "W+ of {x:?}: {} vs {w_plus}", t.w_plus);
        // Pratt: every |d| is ranked, so W+ + W- is n(n + 1)/2 less the zeros' ranks z(z + 1)/2.
        let (n, z) = (x.len() as f64, x.iter().filter(|v| **v == 0.0).count() as f64);
        assert_eq!(t.w_plus + t.w_minus, n * (n + 1.0) / 2.0 - z * (z + 1.0) / 2.0);
        assert!(close(t.rank_biserial(), (t.w_plus - t.w_minus) / (t.w_plus + t.w_minus), 1e-15));
        let (hl, ci) = hodges_lehmann(&x).unwrap();
        let want = c["hl"].as_f64().unwrap();
        assert!(close(hl, want, 1e-12), "HL of {x:?}: {hl} vs {want}");
        match (ci, c["hl_ci"].as_array()) {
            (Some((lo, hi)), Some(w)) => {
                assert_eq!((lo, hi), (w[0].as_f64().unwrap(), w[1].as_f64().unwrap()), "HL interval of {x:?}");
                assert!(lo <= hl && hl <= hi);
            }
            (None, None) => {}
            (got, want) => panic!("HL interval of {x:?}: {got:?} vs {want:?}"),
        }
        // At other levels (a Holm level is one), the signed-rank interval by brute force and
        // the t interval by scipy.
        for at in c["hl_ci_at"].as_array().unwrap() {
            let level = at["level"].as_f64().unwrap();
            let want = at["ci"].as_array().map(|w| (w[0].as_f64().unwrap(), w[1].as_f64().unwrap()));
            assert_eq!(hl_interval(&x, level).unwrap().1, want, "HL interval of {x:?} at {level}");
        }
        let t = paired_t(&x, 0.05).unwrap();
        assert!(close(t.p.unwrap(), c["t_p"].as_f64().unwrap(), 1e-9), "t p of {x:?}");
        for at in c["t_ci_at"].as_array().unwrap() {
            let level = at["level"].as_f64().unwrap();
            let (lo, hi) = paired_t(&x, level).unwrap().interval.unwrap();
            let w = floats(&at["ci"]);
            assert!(
                close(lo, w[0], 1e-9) && close(hi, w[1], 1e-9),
                "t interval of {x:?} at {level}: {lo} {hi} vs {w:?}"
            );
        }
    }
}

#[test]
fn mcnemar_wilson_tost_and_kaplan_meier_match_statsmodels_and_lifelines() {
    let f = fixtures();
    for c in f["mcnemar"].as_array().unwrap() {
        let (b, k) = (c["b"].as_u64().unwrap(), c["c"].as_u64().unwrap());
        let (got, want) = (mcnemar(b, k).unwrap(), c["p"].as_f64().unwrap());
        assert!(close(got, want, 1e-9), "McNemar {b} {k}: {got} vs {want}");
    }
    for c in f["wilson"].as_array().unwrap() {
        let (k, n) = (c["k"].as_u64().unwrap(), c["n"].as_u64().unwrap());
        let (lo, hi) = wilson(k, n).unwrap();
        let w = floats(&c["ci"]);
        assert!((lo - w[0]).abs() < 1e-12 && (hi - w[1]).abs() < 1e-12, "Wilson {k}/{n}: {lo} {hi} vs {w:?}");
    }
    // statsmodels' TOST p: both one-sided t tests against ±margin. The t interval at twice its
    // p lies within the margin and touches it: the two are one procedure.
    for c in f["tost"].as_array().unwrap() {
        let (x, margin, p) = (floats(&c["x"]), c["margin"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        for (level, inside) in [(2.0 * p * 1.001, true), (2.0 * p * 0.999, false)] {
            if level < 1.0 {
                let (lo, hi) = paired_t(&x, level).unwrap().interval.unwrap();
                assert_eq!(lo > -margin && hi < margin, inside, "TOST p {p}, margin {margin}: [{lo}, {hi}] at {level}");
            }
        }
    }
    for c in f["km"].as_array().unwrap() {
        let times: Vec<Option<f64>> = c["times"].as_array().unwrap().iter().map(|t| t.as_f64()).collect();
        let horizon = c["horizon"].as_f64().unwrap();
        assert_eq!(km_median(&times, horizon), c["median"].as_f64(), "{times:?}");
        let rmst = mean(&restricted(&times, horizon)).unwrap();
        assert!(close(rmst, c["rmst"].as_f64().unwrap(), 1e-12), "{times:?}: {rmst}");
    }
}

#[test]
fn holm_matches_statsmodels() {
    let f = fixtures();
    let got = holm(&floats(&f["holm"]["p"]));
    for (g, w) in got.iter().zip(floats(&f["holm"]["adjusted"])) {
        assert!(close(*g, w, 1e-12), "{got:?}");
    }
}

#[test]
fn wilcoxon_has_no_p_for_identical_samples() {
    assert_eq!(wilcoxon_p(&[0.0; 10]), None);
}

#[test]
fn bootstrap_interval_is_seeded_and_about_the_normal_interval() {
    // 400 values of a known spread: the percentile interval of the mean is close to
    // mean ± 1.96·sd/√n.
    let x: Vec<f64> = (0..400).map(|i| ((i * 7919) % 400) as f64 / 400.0).collect();
    let key = swarmplc::model::rng::key_of(3);
    let (lo, hi) = bootstrap_ci(&x, 2000, key, Stream { kind: 0, id: 0 }).unwrap();
    assert_eq!(bootstrap_ci(&x, 2000, key, Stream { kind: 0, id: 0 }), Some((lo, hi)), "same seed, same interval");
    assert_ne!(
        bootstrap_ci(&x, 2000, key, Stream { kind: 0, id: 1 }),
        Some((lo, hi)),
        "another stream, another interval"
    );
    let (m, s) = (mean(&x).unwrap(), sd(&x).unwrap());
    let half = 1.96 * s / 20.0;
    assert!(lo < m && m < hi);
    assert!(((hi - lo) / (2.0 * half) - 1.0).abs() < 0.1, "{lo} {hi} vs ±{half}");
    assert!(((lo + hi) / 2.0 - m).abs() < 0.1 * half);
}

const EXP: &str = "name = \"st\"\ntrials = 60\nschemes = [\"zoh\", \"linear\", \"eef\"]\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.0, 0.4]\n";

#[test]
fn report_tables_agree_with_trials_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("st.toml"), EXP).unwrap();
    let o = swarmplc(d, &["run", "st.toml", "--quiet", "--backend", "cpu", "--bootstrap", "500"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = d.join("results/st");
    let trials = trials_of(&out);
    let l_mean = |alpha: f64, scheme: Scheme| -> Vec<f64> {
        trials.iter().filter(|r| r.cell.alpha == alpha && r.cell.scheme == scheme).map(|r| r.summary.l_mean).collect()
    };
    let summary = summary_of(&out);
    assert_eq!(summary.len(), 6);
    for r in &summary {
        let x = l_mean(r.cell.alpha, r.cell.scheme);
        assert_eq!(r.trials, 60);
        let m = r.l_mean.mean.unwrap();
        assert!(close(m, x.iter().sum::<f64>() / 60.0, 1e-12));
        let (lo, hi) = (r.l_mean.ci_low.unwrap(), r.l_mean.ci_high.unwrap());
        assert!(lo <= m && m <= hi, "{r:?}");
    }
    // Ranks are 1..=3 at α = 0.4 (at α = 0 all schemes tie at rank 1).
    let mut ranks: Vec<usize> = summary.iter().filter(|r| r.cell.alpha == 0.4).map(|r| r.rank).collect();
    ranks.sort();
    assert_eq!(ranks, [1, 2, 3]);
    assert!(summary.iter().filter(|r| r.cell.alpha == 0.0).all(|r| r.rank == 1));
    let pairs = pairs_of(&out);
    assert_eq!(pairs.len(), 2 * 3);
    for r in &pairs {
        let (a, b) = (l_mean(r.group.alpha, r.a), l_mean(r.group.alpha, r.b));
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let (wins, ties) =
            (d.iter().filter(|&&v| v < 0.0).count() as u64, d.iter().filter(|&&v| v == 0.0).count() as u64);
        assert_eq!((r.wins, r.ties), (wins, ties));
        assert_eq!(r.wins + r.ties + r.losses, 60);
        assert!(close(r.p_better.unwrap(), (wins as f64 + ties as f64 / 2.0) / 60.0, 1e-12));
        if r.group.alpha == 0.0 {
            // Without loss every scheme is the ideal twin: all ties, no test.
            assert_eq!((r.mean_diff, r.p_wilcoxon, r.p_holm, ties), (Some(0.0), None, None, 60));
        } else {
            assert!(close(r.mean_diff.unwrap(), d.iter().sum::<f64>() / 60.0, 1e-9));
            let p = r.p_wilcoxon.unwrap();
            assert!(close(p, wilcoxon_p(&d).unwrap(), 1e-12));
            assert!(r.p_holm.unwrap() >= p, "Holm never lowers a p-value");
        }
    }
    // `report` rebuilds the same bytes from trials.csv alone.
    let before = fs::read(out.join("pairs.csv")).unwrap();
    fs::remove_file(out.join("pairs.csv")).unwrap();
    let o = swarmplc(d, &["report", "results/st", "--bootstrap", "500"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(out.join("pairs.csv")).unwrap(), before);
    let o = swarmplc(d, &["report", "."]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a swarmplc result folder"));
}

#[test]
fn merged_shards_rebuild_the_same_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("st.toml"), EXP).unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["run", "st.toml", "--quiet", "--backend", "cpu", "--bootstrap", "300"];
        a.extend(extra);
        assert!(swarmplc(d, &a).status.success());
    };
    run(&[]);
    run(&["--shard", "0/2"]);
    run(&["--shard", "1/2"]);
    let o = swarmplc(
        d,
        &["merge", "results/st.shard-0-of-2", "results/st.shard-1-of-2", "--out", "merged", "--bootstrap", "300"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["summary.csv", "pairs.csv"] {
        assert_eq!(fs::read(d.join("merged").join(f)).unwrap(), fs::read(d.join("results/st").join(f)).unwrap(), "{f}");
    }
}

/// The claims rows of a report page: (claim, measured, statistic, verdict).
/// The rows of the page's claims tables (one table per question), in page order.
fn claim_rows(page: &str) -> Vec<[String; 4]> {
    let tables: Vec<&str> =
        page.split("claim of the paper").skip(1).map(|t| &t[..t.find("</table>").unwrap()]).collect();
    assert!(!tables.is_empty(), "no claims table");
    tables
        .iter()
        .flat_map(|t| t.split("<tr>").skip(1))
        .map(|row| {
            let cells: Vec<String> = row
                .split("<td")
                .skip(1)
                .map(|c| {
                    let c = &c[c.find('>').unwrap() + 1..];
                    c[..c.find("</td>").unwrap()].to_string()
                })
                .collect();
            [cells[0].clone(), cells[1].clone(), cells[2].clone(), cells[3].clone()]
        })
        .collect()
}

fn run_pc(d: &std::path::Path, name: &str, schemes: &str, alphas: &str) -> std::path::PathBuf {
    let exp = format!(
        "name = \"{name}\"\ntrials = 40\nschemes = [{schemes}]\n[swarm]\nsteps = 80\n[channel]\nalpha = [{alphas}]\n"
    );
    fs::write(d.join(format!("{name}.toml")), exp).unwrap();
    let o = swarmplc(d, &["run", &format!("{name}.toml"), "--quiet", "--backend", "cpu", "--bootstrap", "200"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    d.join("results").join(name)
}

#[test]
fn the_report_page_is_self_contained_and_states_the_paper_claims() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = run_pc(d, "pc", "\"ee\", \"eee\", \"eef\", \"eeef\", \"ekf\"", "0.2, 0.5");
    let page = fs::read_to_string(out.join("report.html")).unwrap();
    // Offline: no address at all; every figure is one of the folder's files, with its copies.
    assert!(!page.contains("http"));
    let figures: Vec<&str> = page.split("<img src=\"").skip(1).map(|s| &s[..s.find('"').unwrap()]).collect();
    assert_eq!(figures.len(), 6, "{figures:?}");
    for f in &figures {
        let stem = f.strip_suffix(".svg").unwrap();
        assert!(fs::read_to_string(out.join(f)).unwrap().starts_with("<svg"), "{f}");
        assert!(out.join(format!("{stem}.png")).is_file() && out.join(format!("{stem}.pdf")).is_file(), "{stem}");
    }
    // 80 steps is not the paper's configuration: no caption sets it beside the paper's figures.
    assert!(!page.contains("paper's Fig."), "a caption names the paper's figures");
    // Per α: six l_mean claims and six convergence claims, then α (every scheme, and eef less
    // affected than ee, eee, ekf) and cost.
    let rows = claim_rows(&page);
    assert_eq!(rows.len(), 2 * (6 + 6) + 1 + 3 + 1);
    let verdicts = ["supported", "contradicted", "negligible", "equivalent", "undecided", "descriptive"];
    assert!(rows.iter().all(|r| verdicts.contains(&r[3].as_str())), "{rows:?}");
    // The l_mean verdicts from pairs.csv: the six raw p of the family, Holm-adjusted here,
    // against 0.05, in the direction of the test's own rank-biserial r (never the mean).
    let pairs = pairs_of(&out);
    for alpha in [0.2, 0.5] {
        let mut family = Vec::new();
        for better in [Scheme::Eef, Scheme::Eeef] {
            for worse in [Scheme::Ee, Scheme::Eee, Scheme::Ekf] {
                let r = pairs
                    .iter()
                    .find(|r| r.group.alpha == alpha && [r.a, r.b].contains(&better) && [r.a, r.b].contains(&worse))
                    .unwrap();
                let diff = if r.a == better { r.rank_biserial.unwrap() } else { -r.rank_biserial.unwrap() };
                family.push((better, worse, diff, r.p_wilcoxon.unwrap()));
            }
        }
        let adjusted = holm(&family.iter().map(|f| f.3).collect::<Vec<_>>());
        for ((better, worse, diff, _), h) in family.into_iter().zip(adjusted) {
            let claim = format!("{better} keeps the swarm closer to its lossless twin than {worse} (α = {alpha})");
            let row = rows.iter().find(|r| r[0] == claim).unwrap_or_else(|| panic!("no row {claim}"));
            let want: &[&str] = match (h < 0.05, diff < 0.0) {
                (false, _) => &["equivalent", "undecided"],
                (true, true) => &["supported", "negligible"],
                (true, false) => &["contradicted", "negligible"],
            };
            assert!(want.contains(&row[3].as_str()), "{row:?}: Holm p {h}");
            assert!(row[2].contains("of 6)"), "{row:?}");
        }
    }
    assert!(rows.iter().any(|r| r[0].starts_with("larger α hurts every scheme")));
    assert!(rows.iter().any(|r| r[0].starts_with("eef is less affected by α than ee (α = 0.2 against 0.5)")));
    assert!(rows.iter().any(|r| r[0].starts_with("eeef forms the lattice faster than ekf (α = 0.5)")));
    assert_eq!(claims_follow_their_own_tests(&out), 2 * (6 + 12) + 8);
    // The paper's configuration (the default experiment, fewer trials) is set beside them.
    let o = swarmplc(d, &["run", "--quiet", "--backend", "cpu", "--bootstrap", "0", "--trials", "8", "--out", "paper"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let paper = fs::read_to_string(d.join("paper/report.html")).unwrap();
    assert!(
        paper.contains("Ours beside the paper's Fig. 2 at α = 0.2 and Fig. 3 at α = 0.5"),
        "no paper figures named"
    );
}

/// Every pairs.csv row: its Hodges–Lehmann interval at its confidence leaves 0 out exactly
/// when its Holm p is below 0.05, and its verdict follows from that and the margin.
fn pairs_follow_their_own_tests(out: &std::path::Path) -> usize {
    let pairs = pairs_of(out);
    for r in &pairs {
        let significant = r.p_holm.is_some_and(|h| h < 0.05);
        let ci = r.hl_ci_low.zip(r.hl_ci_high);
        if let Some((lo, hi)) = ci {
            assert_eq!(significant, lo > 0.0 || hi < 0.0, "{r:?}");
        }
        let equivalent = ci.is_some_and(|(lo, hi)| lo > -r.margin && hi < r.margin);
        let closer = r.rank_biserial.is_some_and(|b| b < 0.0);
        let want = match (significant, equivalent, closer) {
            (true, true, _) => "negligible",
            (true, false, true) => "closer",
            (true, false, false) => "farther",
            (false, true, _) => "equivalent",
            (false, false, _) => "undecided",
        };
        assert_eq!(r.verdict, want, "{r:?}");
    }
    pairs.len()
}

#[test]
fn every_shipped_verdict_reads_off_its_own_interval() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments");
    let mut results = Vec::new();
    for name in ["default", "alpha_sweep", "bursty", "regimes", "custom_schemes"] {
        let file = root.join(format!("{name}.toml"));
        let out = d.join(name);
        let o = swarmplc(
            d,
            &["run", file.to_str().unwrap(), "--quiet", "--backend", "cpu", "--out", out.to_str().unwrap()],
        );
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(claims_follow_their_own_tests(&out) > 0, "{name}");
        assert!(pairs_follow_their_own_tests(&out) > 0, "{name}");
        results.push(out);
    }
    // The same cell of the same trials has the same intervals in every experiment holding it.
    let (default, sweep) = (summary_of(&results[0]), summary_of(&results[1]));
    let mut shared = 0;
    for r in &default {
        if let Some(s) = sweep.iter().find(|s| s.cell == r.cell) {
            assert_eq!(r, s, "{}", r.cell);
            shared += 1;
        }
    }
    assert_eq!(shared, default.len(), "every cell of the default run is in the α sweep");
}

/// Every row of claims.csv against its procedure recomputed from trials.csv (the procedures
/// themselves are held to scipy, statsmodels and lifelines above): its p, its estimate, its
/// interval at its confidence, its verdict from significance and the margin, and the
/// consistency of the two (significant exactly when the interval leaves 0 out). Returns how
/// many rows it checked.
fn claims_follow_their_own_tests(out: &std::path::Path) -> usize {
    let trials = trials_of(out);
    let exp = swarmplc::run::rebuild::read_manifest(out).unwrap().experiment;
    let text = fs::read_to_string(out.join("claims.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let head = rows.headers().unwrap().clone();
    let mut checked = 0;
    for r in rows.records() {
        let r = r.unwrap();
        let f = |c: &str| r[head.iter().position(|h| h == c).unwrap()].to_string();
        let num = |c: &str| f(c).parse::<f64>().ok();
        if f("metric") == "cost" {
            assert_eq!(f("verdict"), "descriptive");
            continue;
        }
        // "ee" at the row's α, or "ee at alpha 0.2".
        let side = |s: String| -> (Scheme, f64) {
            match s.split_once(" at alpha ") {
                Some((name, a)) => (name.parse().unwrap(), a.parse().unwrap()),
                None => (s.parse().unwrap(), f("alpha").parse().unwrap()),
            }
        };
        let point = &exp.points[f("point").parse::<usize>().unwrap()];
        let (steps, dt) = (point.swarm.steps, point.swarm.dt);
        let horizon = (steps + 1) as f64 * dt;
        let here =
            |t: &&swarmplc::report::tables::TrialRow| t.cell.sweep.iter().map(|(_, v)| v).eq(point.values.iter());
        let value = |t: &swarmplc::report::tables::TrialRow| match f("metric").as_str() {
            "l_mean" => t.summary.l_mean,
            "converge_time" => t.summary.converge_step.map_or(horizon, |s| s as f64 * dt),
            "converged" => f64::from(u8::from(t.summary.converge_step.is_some())),
            m => panic!("metric {m}"),
        };
        let of = |(s, a): (Scheme, f64)| -> Vec<f64> {
            trials.iter().filter(here).filter(|t| t.cell.scheme == s && t.cell.alpha == a).map(value).collect()
        };
        let d: Vec<f64> = if f("metric") == "l_mean_did" {
            let l = |s: Scheme, a: f64| -> Vec<f64> {
                trials
                    .iter()
                    .filter(here)
                    .filter(|t| t.cell.scheme == s && t.cell.alpha == a)
                    .map(|t| t.summary.l_mean)
                    .collect()
            };
            let (a, b): (Scheme, Scheme) = (f("a").parse().unwrap(), f("b").parse().unwrap());
            let (a2, a5, b2, b5) = (l(a, 0.2), l(a, 0.5), l(b, 0.2), l(b, 0.5));
            (0..a2.len()).map(|i| (a5[i] - a2[i]) - (b5[i] - b2[i])).collect()
        } else {
            let (a, b) = (of(side(f("a"))), of(side(f("b"))));
            a.iter().zip(&b).map(|(x, y)| x - y).collect()
        };
        let level = num("confidence").map_or(0.05, |c| 1.0 - c);
        let (p, estimate, ci, a_better) = match f("metric").as_str() {
            "converge_time" => {
                let t = paired_t(&d, level).unwrap();
                (t.p, Some(t.mean), t.interval, t.mean < 0.0)
            }
            "converged" => {
                let (b, c) =
                    (d.iter().filter(|&&x| x > 0.0).count() as u64, d.iter().filter(|&&x| x < 0.0).count() as u64);
                (mcnemar(b, c), mean(&d), None, b > c)
            }
            _ => {
                let t = signed_rank(&d);
                let (hl, ci) = hl_interval(&d, level).unwrap();
                (t.map(|t| t.p), Some(hl), ci, t.is_some_and(|t| t.w_plus < t.w_minus))
            }
        };
        match (p, num("p")) {
            (Some(p), Some(got)) => assert!(close(got, p, 1e-9) || p < 1e-290, "{r:?}: p {p}"),
            (None, None) => {}
            (want, got) => panic!("{r:?}: p {got:?} against {want:?}"),
        }
        assert_eq!(num("estimate"), estimate, "{r:?}");
        assert_eq!(num("ci_low").zip(num("ci_high")), ci, "{r:?}");
        // Significant exactly when the interval leaves 0 out.
        let significant = num("holm_p").is_some_and(|h| h < 0.05);
        if let Some((lo, hi)) = ci {
            assert_eq!(significant, lo > 0.0 || hi < 0.0, "{r:?}: Holm p and interval disagree");
        }
        let equivalent = matches!((ci, num("margin")), (Some((lo, hi)), Some(m)) if lo > -m && hi < m);
        let want = match (significant, equivalent, a_better) {
            (true, true, _) => "negligible",
            (true, false, true) => "supported",
            (true, false, false) => "contradicted",
            (false, true, _) => "equivalent",
            (false, false, _) => "undecided",
        };
        let want = match (f("claim").contains("against every other scheme"), want) {
            (true, "supported") => "closer",
            (true, "contradicted") => "farther",
            (_, w) => w,
        };
        assert_eq!(f("verdict"), want, "{r:?}");
        let toward_a: Vec<f64> = if f("metric") == "converged" { d.iter().map(|x| -x).collect() } else { d.clone() };
        let better = toward_a.iter().filter(|&&x| x < 0.0).count() as f64
            + 0.5 * toward_a.iter().filter(|&&x| x == 0.0).count() as f64;
        assert!(close(num("p_better").unwrap(), better / d.len() as f64, 1e-12), "{r:?}");
        assert!(close(num("mean_diff").unwrap(), mean(&d).unwrap(), 1e-12) || mean(&d) == Some(0.0), "{r:?}");
        checked += 1;
    }
    checked
}

#[test]
fn a_verdict_takes_its_direction_from_the_ranks_not_the_mean() {
    // By hand: eef's l_mean is a little worse in most trials, but one ekf trial ran far away:
    // the mean says eef is better, the signed ranks say worse, and so must the verdict, with
    // the disagreement said. Convergence: eef one step later in 30 of 40 trials, earlier in 6,
    // and 2 ekf trials never converge, which count the horizon (S + 1)·dt.
    let exp = Experiment::parse(
        "name = \"v\"\ntrials = 40\nschemes = [\"eef\", \"ekf\"]\n[channel]\nalpha = [0.2]\n",
        "v",
        "v",
    )
    .unwrap();
    let (mut eef, mut ekf) = (Column::default(), Column::default());
    for t in 0..40 {
        let base = 20.0 + (t % 7) as f64;
        let (e, k) = match t {
            0..30 => (base + 1.0, Some(base)),
            30..36 => (base - 1.0, Some(base)),
            36..38 => (base, Some(base)),
            _ => (base, None),
        };
        eef.converge.push(Some(e));
        ekf.converge.push(k);
        let l = 0.1 + 0.001 * t as f64;
        eef.l_mean.push(l + 0.002);
        ekf.l_mean.push(if t == 5 { 50.0 } else { l });
        eef.diverged.push(false);
        ekf.diverged.push(false);
    }
    let layout = Layout::of(&exp);
    let groups = vec![swarmplc::report::summary::GroupInfo::of(&exp, &layout, 0)];
    let stats = Stats { summary: Vec::new(), pairs: Vec::new(), columns: vec![eef, ekf], groups, resamples: 200 };
    let claims = claims(&exp, &layout, &stats, None);
    let find = |what: &str| claims.iter().find(|c| c.claim.starts_with(what)).unwrap();
    let closer = find("eef keeps the swarm closer to its lossless twin than ekf");
    // +0.002 d_u is well within the 0.005 margin: significant, and negligible.
    assert_eq!(closer.verdict, Verdict::Negligible, "{}", closer.measured);
    let row = &closer.rows[0];
    assert!(row.estimate.unwrap() > 0.0 && row.mean_diff.unwrap() < 0.0, "{}", closer.measured);
    assert!(row.centres_disagree, "{}", closer.measured);
    assert!(closer.measured.contains("the mean and the robust centre point different ways"), "{}", closer.measured);
    let faster = find("eef forms the lattice faster than ekf");
    // The restricted mean: (30·(+1) + 6·(−1) + 2·0 + Σ over the 2 censored (base − 211)) steps.
    let censored: f64 = (38..40).map(|t| 20.0 + (t % 7) as f64 - 211.0).sum();
    let want = (30.0 - 6.0 + censored) * 0.1 / 40.0;
    assert!(close(faster.rows[0].estimate.unwrap(), want, 1e-12), "{:?}", faster.rows[0]);
    assert_eq!(faster.rows[1].metric, "converged");
    // eef converged alone in 2 trials: the exact McNemar p of 2 against 0 is 0.5.
    assert_eq!(faster.rows[1].p, Some(0.5));
}

#[test]
fn a_claim_says_the_same_whatever_else_the_experiment_holds() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let small = claim_rows(&fs::read_to_string(run_pc(d, "a", "\"ee\", \"eef\"", "0.2").join("report.html")).unwrap());
    let more = run_pc(d, "b", "\"zoh\", \"ee\", \"linear\", \"eef\", \"kf-cv\"", "0.1, 0.2, 0.7");
    let more = claim_rows(&fs::read_to_string(more.join("report.html")).unwrap());
    // eef against ee at α = 0.2, on l_mean and on convergence: the same measurement, p and verdict.
    let at = |rows: &[[String; 4]]| -> Vec<[String; 4]> {
        rows.iter().filter(|r| r[0].contains("(α = 0.2)")).cloned().collect()
    };
    assert_eq!(at(&small).len(), 2);
    assert_eq!(at(&small), at(&more));
}

mod any_input {
    use proptest::prelude::*;
    use swarmplc::report::stats::{bootstrap_ci, holm, iqm, mean, median, sd, wilcoxon_p, Stream};

    /// Values that break naive statistics: NaN, ±inf, signed zeros and many ties.
    fn hostile() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            (-3i32..3).prop_map(f64::from),
            -1e300f64..1e300,
        ]
    }

    proptest! {
        #[test]
        fn every_statistic_terminates_and_is_none_or_finite(x in prop::collection::vec(hostile(), 0..40)) {
            let has_nan = x.iter().any(|v| v.is_nan());
            let key = swarmplc::model::rng::key_of(1);
            for (name, v) in [("mean", mean(&x)), ("sd", sd(&x)), ("median", median(&x)), ("iqm", iqm(&x)), ("wilcoxon", wilcoxon_p(&x))] {
                prop_assert!(v.is_none_or(f64::is_finite), "{name} of {x:?} = {v:?}");
                prop_assert!(!has_nan || v.is_none(), "{name} of {x:?} with NaN = {v:?}");
            }
            if let Some(p) = wilcoxon_p(&x) {
                prop_assert!((0.0..=1.0).contains(&p));
            }
            if let Some((lo, hi)) = bootstrap_ci(&x, 50, key, Stream::default()) {
                prop_assert!(lo.is_finite() && hi.is_finite() && lo <= hi);
            }
            // Finite inputs: the order statistics lie within the data.
            if !x.is_empty() && x.iter().all(|v| v.is_finite()) {
                let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
                let m = median(&x).unwrap();
                prop_assert!(lo <= m && m <= hi, "median {m} of {x:?}");
            }
            let adjusted = holm(&x);
            prop_assert_eq!(adjusted.len(), x.len());
            for (a, p) in adjusted.iter().zip(&x) {
                prop_assert!((0.0..=1.0).contains(a), "holm {a} from {p}");
                if (0.0..=1.0).contains(p) {
                    prop_assert!(a >= p, "Holm never lowers a p-value: {a} < {p}");
                }
            }
        }
    }
}

/// The page's answer sentences, in order, unescaped enough to read.
fn answer_sentences(page: &str) -> Vec<String> {
    page.split("<p class=\"answer\">")
        .skip(1)
        .map(|s| s[..s.find("</p>").unwrap()].replace("&gt;", ">").replace("&lt;", "<").replace("&amp;", "&"))
        .collect()
}

#[test]
fn the_answer_pairs_the_best_with_the_runner_up_by_the_page_centre() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = run_pc(d, "answer", "\"zoh\", \"ee\", \"eef\", \"ekf\", \"kf-cv\"", "0.2, 0.5");
    let (summary, pairs) = (summary_of(&out), pairs_of(&out));
    for centre in ["iqm", "mean"] {
        let o = swarmplc(d, &["report", out.to_str().unwrap(), "--centre", centre, "--bootstrap", "200"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let sentences = answer_sentences(&fs::read_to_string(out.join("report.html")).unwrap());
        assert_eq!(sentences.len(), 2, "{sentences:?}");
        for (alpha, s) in [0.2, 0.5].into_iter().zip(&sentences) {
            // Recomputed here: the lowest and second-lowest centre, and the other centre's lowest.
            let value = |r: &swarmplc::report::tables::SummaryRow, c: &str| {
                if c == "iqm" { r.l_mean.iqm } else { r.l_mean.mean }.unwrap()
            };
            let mut rows: Vec<_> = summary.iter().filter(|r| r.cell.alpha == alpha).collect();
            rows.sort_by(|a, b| value(a, centre).total_cmp(&value(b, centre)));
            let (best, runner) = (rows[0].cell.scheme, rows[1].cell.scheme);
            let other = if centre == "iqm" { "mean" } else { "iqm" };
            let other_best =
                rows.iter().min_by(|a, b| value(a, other).total_cmp(&value(b, other))).unwrap().cell.scheme;
            assert!(s.starts_with(&format!("At α = {alpha}, {best} keeps the swarm closest")), "{s}");
            assert!(s.contains(&format!("Paired against the runner-up {runner} (")), "{s}");
            // The pair read from best's side: P(best closer) is 1 − P(A closer) where best is B.
            let p = pairs
                .iter()
                .find(|p| p.group.alpha == alpha && [p.a, p.b].contains(&best) && [p.a, p.b].contains(&runner))
                .unwrap();
            let p_best = if p.a == best { p.p_better.unwrap() } else { 1.0 - p.p_better.unwrap() };
            assert!(s.contains(&format!("{best} closer in {:.1} %", 100.0 * p_best)), "{s}: {p_best}");
            let verdict = match (p.a == best, p.verdict.as_str()) {
                (false, "closer") => "farther",
                (false, "farther") => "closer",
                (_, v) => v,
            };
            let words = match verdict {
                "closer" => "closer, beyond",
                "farther" => "farther by the paired test",
                "negligible" => "a negligible difference",
                "equivalent" => "equivalent in practice",
                _ => "undecided",
            };
            assert!(s.contains(words), "{s}: {verdict}");
            let holm = p.p_holm.unwrap();
            let want =
                if holm < 1e-10 { "Holm p < 1e−10: ".to_string() } else { format!("Holm p = {}: ", p_words(holm)) };
            assert!(s.contains(&want), "{s}: {want}");
            let hl = if p.a == best { p.hl.unwrap() } else { -p.hl.unwrap() };
            assert!(s.contains(&format!("{best} − {runner} = {}", if hl < 0.0 { "−" } else { "+" })), "{s}: {hl}");
            assert_eq!(s.contains("name different winners"), other_best != best, "{s}: {other} names {other_best}");
        }
    }
}

#[test]
fn trials_to_decide_follow_from_the_half_width_the_estimate_and_the_margin() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut seen = 0;
    for (name, precision) in [("few", None), ("target", Some(0.002))] {
        let mut exp = format!("name = \"{name}\"\ntrials = 24\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.2, 0.5]\n");
        if let Some(w) = precision {
            exp += &format!("[report]\nprecision = {{ l_mean = {w} }}\n");
        }
        fs::write(d.join(format!("{name}.toml")), exp).unwrap();
        let o = swarmplc(d, &["run", &format!("{name}.toml"), "--quiet", "--backend", "cpu", "--bootstrap", "100"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = fs::read_to_string(d.join("results").join(name).join("claims.csv")).unwrap();
        let mut rows = csv::Reader::from_reader(text.as_bytes());
        let head = rows.headers().unwrap().clone();
        let col = |r: &csv::StringRecord, c: &str| r[head.iter().position(|h| h == c).unwrap()].to_string();
        let num = |r: &csv::StringRecord, c: &str| col(r, c).parse::<f64>().ok();
        for r in rows.records().map(Result::unwrap) {
            let interval = num(&r, "ci_low").zip(num(&r, "ci_high"));
            assert_eq!(num(&r, "half_width"), interval.map(|(lo, hi)| (hi - lo) / 2.0), "{r:?}");
            let want = match (col(&r, "verdict").as_str(), interval, num(&r, "estimate")) {
                ("undecided", Some((lo, hi)), Some(e)) => {
                    let w = (hi - lo) / 2.0;
                    let goal = match (col(&r, "metric").starts_with("l_mean"), precision) {
                        (true, Some(p)) => p,
                        _ => e.abs().max(num(&r, "margin").unwrap() - e.abs()),
                    };
                    seen += 1;
                    Some((24.0 * (w / goal).powi(2)).ceil() as u64)
                }
                _ => None,
            };
            assert_eq!(col(&r, "trials_to_decide").parse::<u64>().ok(), want, "{r:?}");
        }
    }
    assert!(seen > 0, "no undecided row with an interval: the test tests nothing");
}

#[test]
fn the_claim_stability_table_reads_each_verdict_off_claims_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp = "name = \"st\"\ntrials = 40\n[swarm]\nsteps = 80\n[channel]\nalpha = [0.2, 0.5]\n\
               [sweep]\nswarm.frame = [\"relative\", \"global\"]\n";
    fs::write(d.join("st.toml"), exp).unwrap();
    let o = swarmplc(d, &["run", "st.toml", "--quiet", "--backend", "cpu", "--bootstrap", "100"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = d.join("results/st");
    let page = fs::read_to_string(out.join("report.html")).unwrap();
    let start = page.find("Does a verdict survive the sweep?").expect("no stability table");
    let table = &page[start..start + page[start..].find("</table>").unwrap()];
    let cells = |row: &str| -> Vec<String> {
        row.split("<td").skip(1).map(|c| c[c.find('>').unwrap() + 1..c.find("</td>").unwrap()].to_string()).collect()
    };
    let rows: Vec<Vec<String>> = table.split("<tr>").skip(2).map(cells).collect();
    let text = fs::read_to_string(out.join("claims.csv")).unwrap();
    let mut csv = csv::Reader::from_reader(text.as_bytes());
    let head = csv.headers().unwrap().clone();
    let records: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    let col = |r: &csv::StringRecord, c: &str| r[head.iter().position(|h| h == c).unwrap()].to_string();
    let mut checked = 0;
    for row in &rows {
        let claim = row[0].replace("&gt;", ">");
        // The l_mean claims between two schemes at one α: one comparison each.
        let Some(at) = claim.strip_suffix(")").and_then(|c| c.rsplit_once(" (α = ")) else { continue };
        if !claim.contains("keeps the swarm closer") {
            continue;
        }
        let mut supported = 0;
        for (p, frame) in ["relative", "global"].into_iter().enumerate() {
            let name = format!("{} (frame {frame}, α = {})", at.0, at.1);
            let r = records.iter().find(|r| col(r, "claim") == name).unwrap_or_else(|| panic!("no row {name}"));
            let (verdict, e): (String, f64) = (col(r, "verdict"), col(r, "estimate").parse().unwrap());
            let want = match verdict.as_str() {
                "negligible" | "equivalent" | "undecided" if e != 0.0 => {
                    format!("{verdict} ({})", if e < 0.0 { "its way" } else { "against" })
                }
                v => v.to_string(),
            };
            assert_eq!(row[1 + p], want, "{name}");
            supported += usize::from(verdict == "supported");
            checked += 1;
        }
        assert_eq!(row[3], format!("{supported} of 2"), "{claim}");
    }
    assert_eq!(checked, 2 * 2 * 6, "every closer-claim at both α and both frames");
}
