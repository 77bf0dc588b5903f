//! Figures for a paper and sweeps that reproduce: `--figures paper` sizes (from the PDF's
//! MediaBox and the SVG's text), the PNG's 300 dpi, regime maps of every pair, `show`
//! reproducing a robots sweep to the byte, and `swarm.duration` holding a dt sweep's horizon.

mod common;
use common::{first_error_line, stderr, stdout, swarmplc};
use std::fs;
use std::path::Path;

/// Text sizes (pt) of every `<text>` of an SVG.
fn font_sizes(svg: &str) -> Vec<f64> {
    svg.split("font-size=\"").skip(1).map(|s| s[..s.find('"').unwrap()].parse().unwrap()).collect()
}

/// The numbers of a PDF's /MediaBox [x0 y0 x1 y1].
fn media_box(pdf: &[u8]) -> [f64; 4] {
    let text = String::from_utf8_lossy(pdf);
    let at = text.find("/MediaBox").expect("a MediaBox");
    let inner = &text[at..][text[at..].find('[').unwrap() + 1..text[at..].find(']').unwrap()];
    let v: Vec<f64> = inner.split_whitespace().map(|x| x.parse().unwrap()).collect();
    [v[0], v[1], v[2], v[3]]
}

/// The pixels per metre of a PNG's pHYs chunk.
fn png_ppm(png: &[u8]) -> Option<u32> {
    let at = png.windows(4).position(|w| w == b"pHYs")?;
    Some(u32::from_be_bytes(png[at + 4..at + 8].try_into().unwrap()))
}

fn run_ok(dir: &Path, args: &[&str]) {
    let o = swarmplc(dir, args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
}

#[test]
fn paper_figures_fit_an_ieee_column_with_text_of_seven_points() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["run", "--trials", "24", "--bootstrap", "100", "--out", "r", "--quiet", "--figures", "paper"];
    run_ok(dir.path(), &args);
    let r = dir.path().join("r");
    let mut figures = 0;
    for entry in fs::read_dir(&r).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        let Some(stem) = name.strip_suffix(".svg") else { continue };
        figures += 1;
        let svg = fs::read_to_string(r.join(&name)).unwrap();
        let sizes = font_sizes(&svg);
        assert!(!sizes.is_empty(), "{name}: no text");
        assert!(sizes.iter().all(|&s| s >= 7.0), "{name}: text below 7 pt: {sizes:?}");
        assert!(!svg.contains(">default<") && !svg.contains(": default"), "{name} has a title naming the experiment");
        // The PDF is the SVG at one point per unit: 252 pt for one panel, at most 516 pt.
        let [x0, y0, x1, y1] = media_box(&fs::read(r.join(format!("{stem}.pdf"))).unwrap());
        let (w, h) = (x1 - x0, y1 - y0);
        assert!(w <= 516.0 + 1e-9 && h > 100.0, "{stem}.pdf is {w} × {h} pt");
        let panels = if stem == "fig_l_mean_vs_alpha" || stem == "fig_est_err_vs_alpha" { 1 } else { 2 };
        let expected = if panels == 1 { 252.0 } else { 504.0 };
        assert_eq!(w, expected, "{stem}.pdf: {panels} panels are {expected} pt wide");
        let png = fs::read(r.join(format!("{stem}.png"))).unwrap();
        assert_eq!(png_ppm(&png), Some(11811), "{stem}.png is not marked 300 dpi");
        let width_px = u32::from_be_bytes(png[16..20].try_into().unwrap()) as f64;
        assert!((width_px - w * 300.0 / 72.0).abs() <= 1.0, "{stem}.png is {width_px} px for {w} pt");
    }
    assert_eq!(figures, 6);
    // The look is recorded, so `report` rebuilds the same figures unless told otherwise.
    let manifest = fs::read_to_string(r.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"look\": \"paper\""), "{manifest}");
    run_ok(dir.path(), &["report", "r", "--bootstrap", "100"]);
    let [_, _, w, _] = media_box(&fs::read(r.join("fig_l_alpha.pdf")).unwrap());
    assert_eq!(w, 504.0);
    run_ok(dir.path(), &["report", "r", "--bootstrap", "100", "--figures", "screen"]);
    let [_, _, w, _] = media_box(&fs::read(r.join("fig_l_alpha.pdf")).unwrap());
    assert!(w > 516.0, "screen figures are larger: {w}");
}

#[test]
fn the_report_table_asks_for_paper_figures_too() {
    let dir = tempfile::tempdir().unwrap();
    let toml = "trials = 8\nschemes = [\"zoh\", \"ee\"]\n[swarm]\nsteps = 20\n[channel]\nalpha = [0.2]\n[report]\nfigures = \"paper\"\n";
    fs::write(dir.path().join("e.toml"), toml).unwrap();
    run_ok(dir.path(), &["run", "e.toml", "--out", "r", "--quiet", "--bootstrap", "50"]);
    let [_, _, w, _] = media_box(&fs::read(dir.path().join("r/fig_l_alpha.pdf")).unwrap());
    assert_eq!(w, 252.0);
    fs::write(dir.path().join("bad.toml"), toml.replace("\"paper\"", "\"poster\"")).unwrap();
    let o = swarmplc(dir.path(), &["run", "bad.toml", "--out", "b", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("figures"), "{}", stderr(&o));
}

/// Every text of an SVG.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim().to_string())
        .collect()
}

#[test]
fn regime_maps_show_every_pair_or_the_ones_named() {
    let dir = tempfile::tempdir().unwrap();
    let base = "trials = 6\nschemes = [\"zoh\", \"ee\", \"eef\", \"ekf\"]\n[swarm]\nsteps = 20\n[channel]\nalpha = [0.2, 0.5]\n\
                [sweep]\nswarm.robots = [5, 10]\n";
    fs::write(dir.path().join("e.toml"), base).unwrap();
    run_ok(dir.path(), &["run", "e.toml", "--out", "all", "--quiet", "--bootstrap", "0"]);
    let t = texts(&fs::read_to_string(dir.path().join("all/fig_regimes_robots.svg")).unwrap());
    let maps: Vec<&String> = t.iter().filter(|s| s.starts_with("P(") && s.contains(" better than ")).collect();
    assert_eq!(maps.len(), 6, "every pair of four schemes: {maps:?}");
    assert!(t.iter().any(|s| s == "P(ee better than eef)"));
    // The direction reads without colour: a sign in every cell off the diagonal.
    assert!(t.iter().filter(|s| s.ends_with('▲') || s.ends_with('▼')).count() > 0);
    let named = format!("{base}[report]\npairs = [[\"eef\", \"ee\"], [\"ekf\", \"zoh\"]]\n");
    fs::write(dir.path().join("n.toml"), named).unwrap();
    run_ok(dir.path(), &["run", "n.toml", "--out", "named", "--quiet", "--bootstrap", "0"]);
    let t = texts(&fs::read_to_string(dir.path().join("named/fig_regimes_robots.svg")).unwrap());
    let maps: Vec<&String> = t.iter().filter(|s| s.starts_with("P(") && s.contains(" better than ")).collect();
    assert_eq!(maps, ["P(eef better than ee)", "P(ekf better than zoh)"]);
    let bad = format!("{base}[report]\npairs = [[\"eef\", \"linear\"]]\n");
    fs::write(dir.path().join("b.toml"), bad).unwrap();
    let o = swarmplc(dir.path(), &["run", "b.toml", "--out", "b", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(first_error_line(&o).contains("report.pairs[0]"), "{}", stderr(&o));
}

#[test]
fn show_of_a_robots_sweep_reruns_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let sets = ["--set", "sweep.swarm.robots=[5,12]", "--set", "trials=4", "--set", "swarm.steps=15"];
    let o = swarmplc(dir.path(), &[&["show"], &sets[..]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = stdout(&o);
    // The points are numbered as trace --point takes them, with what each resolves to.
    assert!(shown.contains("#   0: swarm.robots = 5 (steps = 15, init_side = 4.47213595499958"), "{shown}");
    assert!(shown.contains("#   1: swarm.robots = 12 (steps = 15, init_side = 6.928203230275509"), "{shown}");
    fs::write(dir.path().join("shown.toml"), &shown).unwrap();
    let common = ["--quiet", "--bootstrap", "0", "--backend", "cpu"];
    run_ok(dir.path(), &[&["run", "--out", "a"], &sets[..], &common[..]].concat());
    run_ok(dir.path(), &[&["run", "shown.toml", "--out", "b"], &common[..]].concat());
    for table in ["trials.csv", "curves.csv"] {
        let (a, b) =
            (fs::read(dir.path().join("a").join(table)).unwrap(), fs::read(dir.path().join("b").join(table)).unwrap());
        assert!(a == b, "{table} of the shown file differs from the original's");
    }
    // And show of the shown file is the shown file.
    let again = swarmplc(dir.path(), &["show", "shown.toml"]);
    assert_eq!(stdout(&again), shown);
}

#[test]
fn a_duration_holds_the_simulated_time_of_a_dt_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let toml = "trials = 3\nschemes = [\"ee\"]\n[swarm]\nduration = 3.0\n[channel]\nalpha = [0.2]\n[sweep]\nswarm.dt = [0.05, 0.1, 0.3]\n";
    fs::write(dir.path().join("e.toml"), toml).unwrap();
    let e = swarmplc::spec::Experiment::load(&dir.path().join("e.toml"), &[]).unwrap();
    let steps: Vec<usize> = e.points.iter().map(|p| p.swarm.steps).collect();
    assert_eq!(steps, [60, 30, 10]);
    let shown = stdout(&swarmplc(dir.path(), &["show", "e.toml"]));
    assert!(shown.contains("duration = 3.0") && !shown.contains("\nsteps ="), "{shown}");
    let refused = |toml: &str, words: &[&str]| {
        fs::write(dir.path().join("bad.toml"), toml).unwrap();
        let o = swarmplc(dir.path(), &["run", "bad.toml", "--out", "bad", "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let line = first_error_line(&o);
        assert!(words.iter().all(|w| line.contains(w)), "{line}");
        assert!(!dir.path().join("bad").exists());
    };
    refused(&toml.replace("0.3]", "0.4]"), &["swarm.duration", "dt = 0.4", "multiple"]);
    refused(&toml.replace("duration = 3.0", "duration = 3.0\nsteps = 30"), &["swarm.steps", "swarm.duration"]);
    refused(&toml.replace("duration = 3.0", "duration = -1.0"), &["swarm.duration"]);
}
