//! Statistics against scipy and statsmodels (fixtures made by tests/fixtures/make_stats_fixtures.py),
//! and the report tables against values recomputed from trials.csv.

mod common;
use common::{pairs_of, summary_of, swarmplc, trials_of};

use std::fs;
use swarmplc::model::scheme::Scheme;
use swarmplc::report::claims::{claims, Verdict};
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
        // W+ + W- is the rank sum n'(n' + 1)/2 of the nonzero differences.
        let nz = x.iter().filter(|v| **v != 0.0).count() as f64;
        assert_eq!(t.w_plus + t.w_minus, nz * (nz + 1.0) / 2.0);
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
    assert_eq!(figures.len(), 5, "{figures:?}");
    for f in &figures {
        let stem = f.strip_suffix(".svg").unwrap();
        assert!(fs::read_to_string(out.join(f)).unwrap().starts_with("<svg"), "{f}");
        assert!(out.join(format!("{stem}.png")).is_file() && out.join(format!("{stem}.pdf")).is_file(), "{stem}");
    }
    assert!(page.contains("the paper's Fig. 2") || page.contains("paper's Fig. 2 at α = 0.2"));
    // Per α: six l_mean claims and six convergence claims, then α and cost.
    let rows = claim_rows(&page);
    assert_eq!(rows.len(), 2 * (6 + 6) + 2);
    let verdicts = ["supported", "contradicted", "no significant difference", "descriptive"];
    assert!(rows.iter().all(|r| verdicts.contains(&r[3].as_str())), "{rows:?}");
    // The l_mean verdicts from pairs.csv: the six raw Wilcoxon p of the family, Holm-adjusted
    // here, against 0.05, in the direction of the test's own rank-biserial r (never the mean).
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
            let want = match (h < 0.05, diff < 0.0) {
                (false, _) => "no significant difference",
                (true, true) => "supported",
                (true, false) => "contradicted",
            };
            let claim = format!("{better} keeps the swarm closer to its lossless twin than {worse} (α = {alpha})");
            let row = rows.iter().find(|r| r[0] == claim).unwrap_or_else(|| panic!("no row {claim}"));
            assert_eq!(row[3], want, "{row:?}: Holm p {h}");
            assert!(row[2].contains("(family of 6)"), "{row:?}");
        }
    }
    assert!(rows.iter().any(|r| r[0].starts_with("larger α hurts every scheme")));
    assert!(rows.iter().any(|r| r[0].starts_with("eeef forms the lattice faster than ekf (α = 0.5)")));
    claims_follow_their_own_tests(&out, 80);
}

/// Every row of claims.csv against the signed-rank test recomputed from trials.csv (the test
/// itself is held to scipy above): its p, its direction and its verdict; a convergence step
/// that never came counts as 2S + 1.
fn claims_follow_their_own_tests(out: &std::path::Path, steps: usize) {
    let trials = trials_of(out);
    let text = fs::read_to_string(out.join("claims.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let head = rows.headers().unwrap().clone();
    let columns = "claim,point,alpha,metric,a,b,estimate,ci_low,ci_high,p_better,p,holm_p,verdict";
    assert_eq!(head.iter().collect::<Vec<_>>().join(","), columns);
    let mut checked = 0;
    for r in rows.records() {
        let r = r.unwrap();
        let f = |c: &str| r[head.iter().position(|h| h == c).unwrap()].to_string();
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
        let value = |t: &swarmplc::report::tables::TrialRow| match f("metric").as_str() {
            "l_mean" => t.summary.l_mean,
            _ => t.summary.converge_step.map_or((2 * steps + 1) as f64, |s| s as f64),
        };
        let of = |(s, a): (Scheme, f64)| -> Vec<f64> {
            trials.iter().filter(|t| t.cell.scheme == s && t.cell.alpha == a).map(value).collect()
        };
        let (a, b) = (of(side(f("a"))), of(side(f("b"))));
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let t = signed_rank(&d).unwrap();
        assert!(close(f("p").parse().unwrap(), t.p, 1e-9), "{r:?}");
        let holm_p: f64 = f("holm_p").parse().unwrap();
        let want = match (holm_p < 0.05, t.w_plus < t.w_minus, t.w_plus > t.w_minus) {
            (true, true, _) => "supported",
            (true, _, true) => "contradicted",
            _ => "no significant difference",
        };
        assert_eq!(f("verdict"), want, "{r:?}: W+ {} W- {}", t.w_plus, t.w_minus);
        let (hl, ci) = hodges_lehmann(&d).unwrap();
        assert_eq!(f("estimate").parse::<f64>().unwrap(), hl, "{r:?}");
        if let Some((lo, hi)) = ci {
            assert_eq!((f("ci_low").parse::<f64>().unwrap(), f("ci_high").parse::<f64>().unwrap()), (lo, hi));
        }
        let better =
            d.iter().filter(|&&x| x < 0.0).count() as f64 + 0.5 * d.iter().filter(|&&x| x == 0.0).count() as f64;
        assert!(close(f("p_better").parse().unwrap(), better / d.len() as f64, 1e-12), "{r:?}");
        checked += 1;
    }
    assert_eq!(checked, 2 * (6 + 6) + 5, "every comparison of the claims checked");
}

#[test]
fn a_verdict_takes_its_direction_from_the_ranks_not_the_mean() {
    // The case, by hand: eef converges one step later than ekf in 30 of 40 trials and
    // earlier in 6, but 2 ekf trials never converge; eef's l_mean is a little worse in most
    // trials, but one ekf trial ran far away. Means say eef is better; the signed ranks say
    // worse, and so must the verdicts.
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
    }
    let stats = Stats { summary: Vec::new(), pairs: Vec::new(), columns: vec![eef, ekf], resamples: 0 };
    let claims = claims(&exp, &Layout::of(&exp), &stats, None);
    let find = |what: &str| claims.iter().find(|c| c.claim.starts_with(what)).unwrap();
    let closer = find("eef keeps the swarm closer to its lossless twin than ekf");
    assert_eq!(closer.verdict, Verdict::Contradicted, "{}", closer.measured);
    assert!(closer.rows[0].estimate.unwrap() > 0.0 && closer.measured.contains("mean −"), "{}", closer.measured);
    let faster = find("eef forms the lattice faster than ekf");
    assert_eq!(faster.verdict, Verdict::Contradicted, "{}", faster.measured);
    assert!(faster.measured.contains("never converged: eef 0, ekf 2 of 40"), "{}", faster.measured);
    // The 38 trials where both converged: +1 in 30, −1 in 6, 0 in 2.
    assert!(
        faster.measured.contains("mean over the 38 trials where both converged +0.632 steps"),
        "{}",
        faster.measured
    );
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
