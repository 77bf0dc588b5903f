//! `report.html` and the figures: one self-contained page (inline SVG and CSS, no network)
//! with the experiment, the plots, the summary and pairs tables, and the paper's claims set
//! against the measurements.

use crate::report::claims::claims;
use crate::report::plot::{LinePlot, Series};
use crate::report::summary::Stats;
use crate::report::tables::{CurveRow, Record};
use crate::report::OutFile;
use crate::spec::Experiment;
use maud::{html, Markup, PreEscaped, DOCTYPE};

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

/// A table's rows, numbers with a fraction shown to four decimals.
fn html_table<T: Record>(rows: &[T]) -> Markup {
    let shown = |v: String| {
        v.parse::<f64>().ok().filter(|_| v.contains('.') || v.contains('e')).map(|x| format!("{x:.4}")).unwrap_or(v)
    };
    html! {
        table {
            tr { @for h in T::COLUMNS { th { (h) } } }
            @for r in rows { tr { @for v in r.fields() { td { (shown(v)) } } } }
        }
    }
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
table{border-collapse:collapse;font-size:12px;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}\
th{background:#f4f4f4}figure{margin:1em 0}";

/// The figures and `report.html` of an experiment from its curves and statistics. Every
/// string from the experiment is escaped by the template; only the figures' own SVG is not.
pub fn page(exp: &Experiment, curves: &[CurveRow], stats: &Stats) -> Vec<OutFile> {
    let plots: Vec<(String, LinePlot)> = curve_plots(curves, exp).into_iter().chain(sweep_plots(stats, exp)).collect();
    let figures: Vec<(String, String)> = plots.iter().map(|(file, plot)| (file.clone(), plot.svg())).collect();
    let s = &exp.swarm;
    let list = |v: Vec<String>| v.join(", ");
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                title { "swarmplc: " (exp.name) }
                style { (PreEscaped(STYLE)) }
            }
            body {
                h1 { (exp.name) }
                p { (exp.description) }
                p {
                    (exp.trials) " paired trials, seed " (exp.seed) ", " (s.robots) " robots, " (s.steps) " steps of T = " (s.dt)
                    " s, gains a = " (s.gain_distance) ", k = " (s.gain_angle) ", frame " (s.frame.name())
                    "; packets lost with probability α ∈ {" (list(exp.alphas.iter().map(|a| a.to_string()).collect())) "}; schemes "
                    (list(exp.schemes.iter().map(|s| s.to_string()).collect()))
                    ". l_α is the mean distance between the lossy swarm and its lossless twin, in units of the spacing d_u. \
                     Every scheme and α of a trial sees the same start and nested losses, so the comparisons below are paired."
                }
                h2 { "Paper against measurement" }
                p { "A verdict of \"supported\" or \"contradicted\" needs a Holm-adjusted paired p below 0.05; the rest is descriptive." }
                table {
                    tr { th { "claim of the paper" } th { "measured" } th { "statistic" } th { "verdict" } }
                    @for c in claims(exp, &stats.pairs, &stats.summary) {
                        tr { td { (c.claim) } td { (c.measured) } td { (c.statistic) } td { (c.verdict) } }
                    }
                }
                h2 { "Figures" }
                @for (file, svg) in &figures { figure { (PreEscaped(svg)) figcaption { (file) } } }
                h2 { "Summary" }
                (html_table(&stats.summary))
                h2 { "Paired comparisons (l_mean)" }
                (html_table(&stats.pairs))
                p { "Column meanings: README.md. Generated by swarmplc " (env!("CARGO_PKG_VERSION")) "." }
            }
        }
    };
    let mut files: Vec<OutFile> =
        figures.into_iter().map(|(name, svg)| OutFile { name, bytes: svg.into_bytes() }).collect();
    files.push(OutFile { name: "report.html".into(), bytes: (page.into_string() + "\n").into_bytes() });
    files
}
