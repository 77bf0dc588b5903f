//! `report.html` and the figures: one self-contained page (inline SVG and CSS, no network)
//! with the experiment, the plots, the summary and pairs tables, and the paper's claims set
//! against the measurements, each verdict no stronger than its statistic.

use crate::output::write_atomic;
use crate::plot::{LinePlot, Series};
use crate::spec::Experiment;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub type Table = (Vec<String>, Vec<Vec<String>>);

pub fn read_table(path: &Path) -> Result<Table> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let head = r.headers()?.iter().map(String::from).collect();
    let rows = r.records().map(|x| x.map(|x| x.iter().map(String::from).collect())).collect::<Result<_, _>>()?;
    Ok((head, rows))
}

pub fn col(t: &Table, name: &str) -> usize {
    t.0.iter().position(|h| h == name).unwrap_or_else(|| panic!("column {name}"))
}

pub fn num(s: &str) -> f64 {
    s.parse().unwrap_or(f64::NAN)
}

/// l_α against step for each α (the paper's Fig. 2 and 3), with 95 % bands (±1.96 SEM).
fn curve_plots(curves: &Table, exp: &Experiment) -> Vec<(String, LinePlot)> {
    let (a, sc, st, m, sem) = (col(curves, "alpha"), col(curves, "scheme"), col(curves, "step"), col(curves, "l_mean"), col(curves, "l_sem"));
    exp.alphas
        .iter()
        .map(|&alpha| {
            let series = exp
                .schemes
                .iter()
                .map(|s| {
                    let rows: Vec<&Vec<String>> = curves.1.iter().filter(|r| num(&r[a]) == alpha && r[sc] == s.name()).collect();
                    let pt = |r: &&Vec<String>| (num(&r[st]), num(&r[m]), num(&r[sem]));
                    Series {
                        name: s.name().into(),
                        points: rows.iter().map(|r| (pt(r).0, pt(r).1)).collect(),
                        band: rows.iter().map(pt).map(|(x, y, e)| (x, y - 1.96 * e, y + 1.96 * e)).collect(),
                    }
                })
                .collect();
            let plot = LinePlot {
                title: format!("l_α against step, α = {alpha} ({}; 95 % bands)", exp.name),
                x_label: "step".into(),
                y_label: "l_α (mean over trials, units of d_u)".into(),
                series,
            };
            (format!("fig_l_alpha_{alpha}.svg"), plot)
        })
        .collect()
}

/// l_mean and est_err against α per scheme, for sweeps.
fn sweep_plots(summary: &Table, exp: &Experiment) -> Vec<(String, LinePlot)> {
    if exp.alphas.len() < 2 {
        return Vec::new();
    }
    let (a, sc) = (col(summary, "alpha"), col(summary, "scheme"));
    let (m, lo, hi, e) = (col(summary, "l_mean_mean"), col(summary, "l_mean_ci_low"), col(summary, "l_mean_ci_high"), col(summary, "est_err_mean"));
    let per = |value: usize, band: bool| -> Vec<Series> {
        exp.schemes
            .iter()
            .map(|s| {
                let rows: Vec<&Vec<String>> = summary.1.iter().filter(|r| r[sc] == s.name()).collect();
                Series {
                    name: s.name().into(),
                    points: rows.iter().map(|r| (num(&r[a]), num(&r[value]))).collect(),
                    band: if band { rows.iter().map(|r| (num(&r[a]), num(&r[lo]), num(&r[hi]))).collect() } else { Vec::new() },
                }
            })
            .collect()
    };
    vec![
        (
            "fig_l_mean_vs_alpha.svg".into(),
            LinePlot { title: format!("l_mean against α ({}; 95 % bootstrap CI)", exp.name), x_label: "α".into(), y_label: "l_mean".into(), series: per(m, true) },
        ),
        (
            "fig_est_err_vs_alpha.svg".into(),
            LinePlot { title: format!("estimation error against α ({})", exp.name), x_label: "α".into(), y_label: "est_err_mean (units of d_u)".into(), series: per(e, false) },
        ),
    ]
}

/// The verdict a Holm-adjusted paired comparison allows on "A is lower than B".
fn verdict(mean_diff: f64, p_holm: f64) -> &'static str {
    if p_holm.is_nan() || p_holm >= 0.05 {
        "not shown (p_holm ≥ 0.05, or no test)"
    } else if mean_diff < 0.0 {
        "supported"
    } else {
        "contradicted"
    }
}

/// Rows of the paper-vs-measured table that the experiment's cells allow.
fn claims(exp: &Experiment, pairs: &Table, summary: &Table) -> Vec<[String; 4]> {
    let (a, sa, sb, md, lo, hi, ph) = (
        col(pairs, "alpha"),
        col(pairs, "scheme_a"),
        col(pairs, "scheme_b"),
        col(pairs, "mean_diff"),
        col(pairs, "ci_low"),
        col(pairs, "ci_high"),
        col(pairs, "p_holm"),
    );
    let find = |alpha: f64, x: &str, y: &str| -> Option<(f64, f64, f64, f64)> {
        pairs.1.iter().find_map(|r| {
            let sign = if r[sa] == x && r[sb] == y { 1.0 } else if r[sa] == y && r[sb] == x { -1.0 } else { return None };
            (num(&r[a]) == alpha).then(|| {
                let (l, h) = (num(&r[lo]) * sign, num(&r[hi]) * sign);
                (num(&r[md]) * sign, l.min(h), l.max(h), num(&r[ph]))
            })
        })
    };
    let mut out = Vec::new();
    for &alpha in exp.alphas.iter().filter(|&&x| x == 0.2 || x == 0.5) {
        for better in ["eef", "eeef"] {
            for worse in ["ee", "eee", "ekf"] {
                if let Some((d, l, h, p)) = find(alpha, better, worse) {
                    out.push([
                        format!("{better} keeps the swarm closer to the lossless one than {worse} (α = {alpha})"),
                        format!("l_mean {better} − {worse} = {d:.4} [{l:.4}, {h:.4}]"),
                        format!("paired Wilcoxon, Holm p = {p:.3e}"),
                        verdict(d, p).into(),
                    ]);
                }
            }
        }
    }
    let (s_a, s_sc, s_m, s_conv) = (col(summary, "alpha"), col(summary, "scheme"), col(summary, "l_mean_mean"), col(summary, "converged_fraction"));
    let mean_at = |alpha: f64, s: &str, c: usize| summary.1.iter().find(|r| num(&r[s_a]) == alpha && r[s_sc] == s).map(|r| num(&r[c]));
    if exp.alphas.contains(&0.2) && exp.alphas.contains(&0.5) {
        let worse: Vec<String> = exp.schemes.iter().filter_map(|s| Some((s, mean_at(0.5, s.name(), s_m)? > mean_at(0.2, s.name(), s_m)?))).filter(|x| x.1).map(|x| x.0.to_string()).collect();
        out.push([
            "larger α hurts every scheme".into(),
            format!("mean l_mean higher at α = 0.5 than at 0.2 for {} of {} schemes ({})", worse.len(), exp.schemes.len(), worse.join(", ")),
            "descriptive (compare the bootstrap CIs in summary.csv)".into(),
            if worse.len() == exp.schemes.len() { "supported (descriptively)".into() } else { "contradicted for some schemes".into() },
        ]);
    }
    for &alpha in &exp.alphas {
        let conv: BTreeMap<&str, f64> = exp.schemes.iter().filter_map(|s| Some((s.name(), mean_at(alpha, s.name(), s_conv)?))).collect();
        if let (Some(f), Some(ff)) = (conv.get("eef"), conv.get("eeef")) {
            let others: Vec<String> = ["ee", "eee", "ekf"].iter().filter_map(|o| conv.get(o).map(|v| format!("{o} {v:.3}"))).collect();
            let best_other = ["ee", "eee", "ekf"].iter().filter_map(|o| conv.get(o)).cloned().fold(f64::NAN, f64::max);
            out.push([
                format!("EEF and EEEF let the swarm form its lattice faster (α = {alpha})"),
                format!("converged fraction eef {f:.3}, eeef {ff:.3}; {}", others.join(", ")),
                "descriptive (fraction reaching form_err < 0.05 d_u; medians in summary.csv)".into(),
                if f.min(*ff) >= best_other { "supported (descriptively)".into() } else { "not supported".into() },
            ]);
        }
    }
    out.push([
        "EEF costs about what zero-order hold costs".into(),
        "see BENCHMARKS.md, scheme cost (swarmplc bench --schemes)".into(),
        "benchmark, not part of this run".into(),
        "assessed in BENCHMARKS.md".into(),
    ]);
    out
}

fn html_table(t: &Table) -> String {
    let mut s = String::from("<table><tr>");
    for h in &t.0 {
        let _ = write!(s, "<th>{h}</th>");
    }
    s.push_str("</tr>");
    for r in &t.1 {
        s.push_str("<tr>");
        for v in r {
            let shown = v.parse::<f64>().ok().filter(|_| v.contains('.') || v.contains('e')).map(|x| format!("{x:.4}")).unwrap_or_else(|| v.clone());
            let _ = write!(s, "<td>{shown}</td>");
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// Writes the figures and `report.html` of the result folder `dir` (its tables must exist).
pub fn write_page(dir: &Path, exp: &Experiment) -> Result<()> {
    let curves = read_table(&dir.join("curves.csv"))?;
    let summary = read_table(&dir.join("summary.csv"))?;
    let pairs = read_table(&dir.join("pairs.csv"))?;
    let plots: Vec<(String, LinePlot)> = curve_plots(&curves, exp).into_iter().chain(sweep_plots(&summary, exp)).collect();
    let mut figures = String::new();
    for (file, plot) in &plots {
        let svg = plot.svg();
        write_atomic(&dir.join(file), |w| Ok(w.write_all(svg.as_bytes())?))?;
        let _ = write!(figures, "<figure>{svg}<figcaption>{file}</figcaption></figure>");
    }
    let mut claim_rows = String::from("<table><tr><th>claim of the paper</th><th>measured</th><th>statistic</th><th>verdict</th></tr>");
    for c in claims(exp, &pairs, &summary) {
        let _ = write!(claim_rows, "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>", c[0], c[1], c[2], c[3]);
    }
    claim_rows.push_str("</table>");
    let s = &exp.swarm;
    let page = format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>swarmplc: {name}</title><style>\
         body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;font-size:12px;margin:1em 0}}\
         td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}th{{background:#f4f4f4}}figure{{margin:1em 0}}\
         </style></head><body><h1>{name}</h1><p>{desc}</p>\
         <p>{trials} paired trials, seed {seed}, {n} robots, {steps} steps of T = {dt} s, gains a = {a}, k = {k}, frame {frame:?};\
         packets lost with probability α ∈ {{{alphas}}}; schemes {schemes}. l_α is the mean distance between the lossy swarm and its\
         lossless twin, in units of the spacing d_u. Every scheme and α of a trial sees the same start and nested losses, so the\
         comparisons below are paired.</p>\
         <h2>Paper against measurement</h2><p>A verdict of \"supported\" or \"contradicted\" needs a Holm-adjusted paired p below 0.05;\
         the rest is descriptive.</p>{claim_rows}<h2>Figures</h2>{figures}<h2>Summary</h2>{summary_t}<h2>Paired comparisons (l_mean)</h2>{pairs_t}\
         <p>Column meanings: README.md. Generated by swarmplc {version}.</p></body></html>\n",
        name = exp.name,
        desc = exp.description,
        trials = exp.trials,
        seed = exp.seed,
        n = s.robots,
        steps = s.steps,
        dt = s.dt,
        a = s.gain_distance,
        k = s.gain_angle,
        frame = s.frame,
        alphas = exp.alphas.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(", "),
        schemes = exp.schemes.iter().map(|s| s.name()).collect::<Vec<_>>().join(", "),
        summary_t = html_table(&summary),
        pairs_t = html_table(&pairs),
        version = env!("CARGO_PKG_VERSION"),
    );
    write_atomic(&dir.join("report.html"), |w| Ok(w.write_all(page.as_bytes())?))
}

/// Cost against accuracy: each scheme at its nanoseconds per concealment, its mean l_mean at
/// every α of the result folder `dir` (one point per α, joined).
pub fn write_cost_plot(dir: &Path, costs: &[crate::bench::SchemeCost]) -> Result<std::path::PathBuf> {
    let summary = read_table(&dir.join("summary.csv"))?;
    let (a, sc, m) = (col(&summary, "alpha"), col(&summary, "scheme"), col(&summary, "l_mean_mean"));
    let series = costs
        .iter()
        .filter_map(|c| {
            let points: Vec<(f64, f64)> =
                summary.1.iter().filter(|r| r[sc] == c.scheme.name()).map(|r| (c.ns_conceal, num(&r[m]))).collect();
            let alphas: Vec<&str> = summary.1.iter().filter(|r| r[sc] == c.scheme.name()).map(|r| r[a].as_str()).collect();
            (!points.is_empty()).then(|| Series { name: format!("{} (α {})", c.scheme.name(), alphas.join(", ")), points, band: Vec::new() })
        })
        .collect();
    let plot = LinePlot {
        title: "cost against accuracy: ns per concealment and mean l_mean at each α".into(),
        x_label: "ns per concealment (f32, one core)".into(),
        y_label: "mean l_mean (units of d_u)".into(),
        series,
    };
    let path = dir.join("fig_cost_vs_accuracy.svg");
    let svg = plot.svg();
    write_atomic(&path, |w| Ok(w.write_all(svg.as_bytes())?))?;
    Ok(path)
}
