//! `report.html` and the figures: one self-contained page (inline SVG and CSS, no network)
//! with the experiment, the plots, the summary and pairs tables, and the paper's claims set
//! against the measurements.

use crate::report::claims::claims;
use crate::report::plot::{LinePlot, Series};
use crate::report::summary::Stats;
use crate::report::tables::{CurveRow, Record};
use crate::report::OutFile;
use crate::spec::Experiment;
use std::fmt::Write as _;

/// l_α against step for each α (the paper's Fig. 2 and 3), with 95 % bands (±1.96 SEM).
fn curve_plots(curves: &[CurveRow], exp: &Experiment) -> Vec<(String, LinePlot)> {
    let nan = f64::NAN;
    exp.alphas
        .iter()
        .map(|&alpha| {
            let series = exp
                .schemes
                .iter()
                .map(|&s| {
                    let rows: Vec<&CurveRow> =
                        curves.iter().filter(|r| r.cell.alpha == alpha && r.cell.scheme == s).collect();
                    let pt = |r: &&CurveRow| (r.step as f64, r.l_mean.unwrap_or(nan), r.l_sem.unwrap_or(nan));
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
fn sweep_plots(stats: &Stats, exp: &Experiment) -> Vec<(String, LinePlot)> {
    if exp.alphas.len() < 2 {
        return Vec::new();
    }
    let nan = f64::NAN;
    let per = |band: bool| -> Vec<Series> {
        exp.schemes
            .iter()
            .map(|&s| {
                let rows: Vec<_> = stats.summary.iter().filter(|r| r.cell.scheme == s).collect();
                let value = |r: &&crate::report::tables::SummaryRow| if band { r.l_mean.mean } else { r.est_err_mean };
                Series {
                    name: s.name().into(),
                    points: rows.iter().map(|r| (r.cell.alpha, value(r).unwrap_or(nan))).collect(),
                    band: if band {
                        rows.iter()
                            .map(|r| (r.cell.alpha, r.l_mean.ci_low.unwrap_or(nan), r.l_mean.ci_high.unwrap_or(nan)))
                            .collect()
                    } else {
                        Vec::new()
                    },
                }
            })
            .collect()
    };
    vec![
        (
            "fig_l_mean_vs_alpha.svg".into(),
            LinePlot {
                title: format!("l_mean against α ({}; 95 % bootstrap CI)", exp.name),
                x_label: "α".into(),
                y_label: "l_mean".into(),
                series: per(true),
            },
        ),
        (
            "fig_est_err_vs_alpha.svg".into(),
            LinePlot {
                title: format!("estimation error against α ({})", exp.name),
                x_label: "α".into(),
                y_label: "est_err_mean (units of d_u)".into(),
                series: per(false),
            },
        ),
    ]
}

/// A table's rows as HTML, numbers with a fraction shown to four decimals.
fn html_table<T: Record>(rows: &[T]) -> String {
    let mut s = String::from("<table><tr>");
    for h in T::COLUMNS {
        let _ = write!(s, "<th>{h}</th>");
    }
    s.push_str("</tr>");
    for r in rows {
        s.push_str("<tr>");
        for v in r.fields() {
            let shown = v
                .parse::<f64>()
                .ok()
                .filter(|_| v.contains('.') || v.contains('e'))
                .map(|x| format!("{x:.4}"))
                .unwrap_or(v);
            let _ = write!(s, "<td>{shown}</td>");
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// The figures and `report.html` of an experiment from its curves and statistics.
pub fn page(exp: &Experiment, curves: &[CurveRow], stats: &Stats) -> Vec<OutFile> {
    let plots: Vec<(String, LinePlot)> = curve_plots(curves, exp).into_iter().chain(sweep_plots(stats, exp)).collect();
    let mut files = Vec::new();
    let mut figures = String::new();
    for (file, plot) in &plots {
        let svg = plot.svg();
        let _ = write!(figures, "<figure>{svg}<figcaption>{file}</figcaption></figure>");
        files.push(OutFile { name: file.clone(), bytes: svg.into_bytes() });
    }
    let mut claim_rows =
        String::from("<table><tr><th>claim of the paper</th><th>measured</th><th>statistic</th><th>verdict</th></tr>");
    for c in claims(exp, &stats.pairs, &stats.summary) {
        let _ = write!(
            claim_rows,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            c.claim, c.measured, c.statistic, c.verdict
        );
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
        summary_t = html_table(&stats.summary),
        pairs_t = html_table(&stats.pairs),
        version = env!("CARGO_PKG_VERSION"),
    );
    files.push(OutFile { name: "report.html".into(), bytes: page.into_bytes() });
    files
}
