//! Which figures an experiment gets, built from its tables:
//! - l_α against step, one panel per (point, α): the paper's Fig. 2 and 3;
//! - for α and every numeric swept key with two values or more, l_mean against it with its
//!   bootstrap intervals and the diverged fraction in a strip beneath, and est_err against it;
//! - a performance profile (the fraction of trials with l_mean ≤ τ), the fraction converged by
//!   time t, and the matrix of probabilities of improvement between schemes, one panel per
//!   (point, α);
//! - with one swept key, a regime map per pair of schemes: the probability of improvement at
//!   every (value, α).
//!
//! Panels per (point, α) are small multiples in one figure, a row per point, up to
//! `MAX_PANELS`; beyond that each point gets its own figure. Past `MANY` α values (or points)
//! they are drawn at `SHOWN` of them, evenly spread, which the caption names: every value is
//! still an axis of the figures against α (or the swept key). A grid of fewer than four values
//! is drawn as markers with interval bars, never as a line across what was not measured.

use crate::model::real::fmt_num;
use crate::model::scheme::Scheme;
use crate::report::plot::{style_of, Figure, Panel, Series, YScale};
use crate::report::summary::Stats;
use crate::report::tables::{CurveRow, GroupKey, Layout, PairRow, SummaryRow};
use crate::report::Centre;
use crate::spec::sweep::SweepValue;
use crate::spec::Experiment;

/// A figure with its file stem and the caption the page gives it.
pub struct Named {
    pub stem: String,
    pub figure: Figure,
    pub caption: String,
}

impl Named {
    /// A figure of the panels of `set`: its stem and title gain the set's point, if it has one,
    /// and its caption the α or points it leaves out.
    fn of_set(
        exp: &Experiment,
        set: &Set,
        stem: &str,
        title: &str,
        panels: Vec<Panel>,
        note: impl Into<String>,
        caption: String,
    ) -> Named {
        let title = with_point(&format!("{title}: {}", exp.name), &set.words);
        Named {
            stem: format!("{stem}{}", set.suffix),
            figure: Figure::grid(title, panels, columns(exp), note),
            caption: caption + &thinned_words(exp),
        }
    }
}

const COLUMNS: usize = 3;

/// More α values (or points) than this are not one panel each.
const MANY: usize = 12;
/// How many of them get a panel then.
const SHOWN: usize = 6;

/// Fewer x values than this make markers with bars rather than a line.
const LINE_FROM: usize = 4;

/// Indices of `n` values to draw one panel each: all up to `MANY`, else `SHOWN` evenly spread
/// (first and last among them), with the indices `keep` asks for in place of their nearest.
fn thin(n: usize, keep: &[usize]) -> Vec<usize> {
    if n <= MANY {
        return (0..n).collect();
    }
    let mut at: Vec<usize> = (0..SHOWN).map(|k| (k * (n - 1) + (SHOWN - 1) / 2) / (SHOWN - 1)).collect();
    for &i in keep {
        if !at.contains(&i) {
            let nearest = (0..at.len()).min_by_key(|&k| at[k].abs_diff(i)).expect("SHOWN > 0");
            at[nearest] = i;
        }
    }
    at.sort_unstable();
    at.dedup();
    at
}

/// The α (indices) that get panels of their own: the paper's 0.2 and 0.5 among them.
fn shown_alphas(exp: &Experiment) -> Vec<usize> {
    let paper: Vec<usize> = (0..exp.alphas.len()).filter(|&i| paper_figure(exp.alphas[i]).is_some()).collect();
    thin(exp.alphas.len(), &paper)
}

/// What a figure of panels at some α or points says it leaves out ("" when it shows all).
fn thinned_words(exp: &Experiment) -> String {
    let (alphas, points) = (shown_alphas(exp), thin(exp.points.len(), &[]));
    let mut parts = Vec::new();
    if alphas.len() < exp.alphas.len() {
        let list: Vec<String> = alphas.iter().map(|&i| fmt_num(exp.alphas[i])).collect();
        parts.push(format!(
            "at {} of the {} α ({}; the figures against α show every one)",
            alphas.len(),
            exp.alphas.len(),
            list.join(", ")
        ));
    }
    if points.len() < exp.points.len() {
        let list: Vec<String> = points.iter().map(|&p| point_words(exp, p)).collect();
        parts.push(format!("at {} of the {} points ({})", points.len(), exp.points.len(), list.join("; ")));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" Panels {}.", parts.join(" and "))
    }
}

/// Panels of one figure at most, before it splits into one figure per point.
const MAX_PANELS: usize = 30;

/// "_dt-0.05_robots-10" for a point of a sweep, "" without one.
fn suffix(exp: &Experiment, p: usize) -> String {
    exp.sweep.iter().zip(&exp.points[p].values).map(|(a, v)| format!("_{}-{v}", a.column())).collect()
}

/// The groups of one figure, with its file suffix and the point it is of, in words.
struct Set {
    suffix: String,
    words: String,
    /// (index into `Layout::groups`, point index, the group).
    groups: Vec<(usize, usize, GroupKey)>,
}

/// One set of the groups shown, or, past `MAX_PANELS`, one set per point shown.
fn sets(exp: &Experiment, layout: &Layout) -> Vec<Set> {
    let (alphas, points) = (shown_alphas(exp), thin(exp.points.len(), &[]));
    let of = |p: usize| alphas.iter().map(move |&a| (layout.group(p, a), p, layout.groups[layout.group(p, a)].clone()));
    if alphas.len() * points.len() <= MAX_PANELS {
        let groups = points.iter().flat_map(|&p| of(p)).collect();
        return vec![Set { suffix: String::new(), words: String::new(), groups }];
    }
    points
        .into_iter()
        .map(|p| Set { suffix: suffix(exp, p), words: point_words(exp, p), groups: of(p).collect() })
        .collect()
}

/// Panels to a row: one row per point where α has few values shown.
fn columns(exp: &Experiment) -> usize {
    let shown = shown_alphas(exp).len();
    if shown <= 5 {
        shown
    } else {
        COLUMNS
    }
}

/// A panel's title: its point (when the figure holds several) and α.
fn panel_title(exp: &Experiment, set: &Set, p: usize, alpha: f64) -> String {
    let point = if set.words.is_empty() && !exp.sweep.is_empty() { point_words(exp, p) + ", " } else { String::new() };
    format!("{point}α = {}", fmt_num(alpha))
}

/// An l_α panel's title, with the paper's figure it matches (the paper's swarm and channel at
/// α = 0.2 or 0.5).
/// Whether point `p` is the paper's configuration `paper`, which the paper's figures show.
fn is_paper(exp: &Experiment, p: usize, paper: &Experiment) -> bool {
    exp.points[p].swarm == paper.swarm && exp.points[p].channel == paper.channel
}

fn l_alpha_title(exp: &Experiment, set: &Set, p: usize, alpha: f64, paper: &Experiment) -> String {
    match paper_figure(alpha).filter(|_| is_paper(exp, p, paper)) {
        Some(f) => format!("{} (the paper's {f})", panel_title(exp, set, p, alpha)),
        None => panel_title(exp, set, p, alpha),
    }
}

/// "dt = 0.05, robots = 10" (empty without a sweep).
fn point_words(exp: &Experiment, p: usize) -> String {
    exp.sweep
        .iter()
        .zip(&exp.points[p].values)
        .map(|(a, v)| format!("{} = {v}", a.column()))
        .collect::<Vec<_>>()
        .join(", ")
}

fn with_point(title: &str, words: &str) -> String {
    if words.is_empty() {
        title.to_string()
    } else {
        format!("{title}, {words}")
    }
}

/// The paper's figure at α, if it has one.
fn paper_figure(alpha: f64) -> Option<&'static str> {
    if alpha == 0.2 {
        Some("Fig. 2")
    } else if alpha == 0.5 {
        Some("Fig. 3")
    } else {
        None
    }
}

fn l_alpha(exp: &Experiment, curves: &[CurveRow], set: &Set) -> Named {
    let nan = f64::NAN;
    let paper = Experiment::default_experiment();
    let panels = set
        .groups
        .iter()
        .map(|(_, p, g)| {
            // Against the time t = s·T: the steps of a dt sweep mean different times.
            let dt = exp.points[*p].swarm.dt;
            let series = exp
                .schemes
                .iter()
                .map(|&s| {
                    let rows: Vec<&CurveRow> =
                        curves.iter().filter(|r| GroupKey::of(&r.cell) == *g && r.cell.scheme == s).collect();
                    let at = |r: &&CurveRow| (r.step as f64 * dt, r.l_mean.unwrap_or(nan), r.l_sem.unwrap_or(nan));
                    Series {
                        label: s.to_string(),
                        style: style_of(s),
                        points: rows.iter().map(|r| (at(r).0, at(r).1)).collect(),
                        band: rows.iter().map(at).map(|(x, y, e)| (x, (y - 1.96 * e).max(0.0), y + 1.96 * e)).collect(),
                    }
                })
                .collect();
            // The axis is judged on the last nine tenths of the run, not the rise from 0.
            let from = exp.points[*p].swarm.steps as f64 * dt / 10.0;
            Panel {
                y: YScale::AutoFrom(from),
                ..Panel::lines(
                    l_alpha_title(exp, set, *p, g.alpha, &paper),
                    "t (s)",
                    "l_α, mean over trials (d_u)",
                    series,
                )
            }
        })
        .collect();
    let words = &set.words;
    // The paper's figures show its configuration only: a 20-robot run is not beside them.
    let papers: Vec<String> = if set.groups.iter().any(|(_, p, _)| is_paper(exp, *p, &paper)) {
        exp.alphas.iter().filter_map(|&a| paper_figure(a).map(|f| format!("{f} at α = {}", fmt_num(a)))).collect()
    } else {
        Vec::new()
    };
    let beside =
        if papers.is_empty() { String::new() } else { format!(" Ours beside the paper's {}.", papers.join(" and ")) };
    Named::of_set(
        exp,
        set,
        "fig_l_alpha",
        "l_α against time",
        panels,
        format!("Bands: 95 % interval of the mean over the {} trials (±1.96 SEM).", exp.trials),
        format!(
            "l_α, the mean distance between the lossy swarm and its lossless twin (units of d_u), against the time t = sT in \
             seconds (step s, sampling time T), averaged over {} paired trials{}; one panel per {}, bands the 95 % \
             interval of the mean (±1.96 standard errors).{beside}",
            exp.trials,
            if words.is_empty() { String::new() } else { format!(" at {words}") },
            if exp.sweep.is_empty() || !words.is_empty() { "α" } else { "point and α, a row per point" },
        ),
    )
}

/// An axis that can be drawn against: α, or a numeric swept key.
struct Versus {
    name: String,
    /// Which sweep axis (None: α).
    axis: Option<usize>,
}

fn versus(exp: &Experiment) -> Vec<Versus> {
    let mut v = Vec::new();
    if exp.alphas.len() >= 2 {
        v.push(Versus { name: "alpha".into(), axis: None });
    }
    for (i, a) in exp.sweep.iter().enumerate() {
        if a.values.len() >= 2 && a.values.iter().all(|x| matches!(x, SweepValue::Num(_))) {
            v.push(Versus { name: a.column().to_string(), axis: Some(i) });
        }
    }
    v
}

/// The value of `vs` in a summary row, and the row's other coordinates in words.
fn split(r: &SummaryRow, vs: &Versus) -> (f64, String) {
    let mut others: Vec<String> = Vec::new();
    let mut x = r.cell.alpha;
    for (i, (k, v)) in r.cell.sweep.iter().enumerate() {
        match (vs.axis == Some(i), v) {
            (true, SweepValue::Num(n)) => x = *n,
            _ => others.push(format!("{k} = {v}")),
        }
    }
    if vs.axis.is_some() {
        others.push(format!("α = {}", fmt_num(r.cell.alpha)));
    }
    (x, others.join(", "))
}

/// A value and its interval (low, high), any of them missing.
type WithInterval = (Option<f64>, Option<f64>, Option<f64>);

/// The axis words of a swept key: its symbol and unit where it has them.
fn key_words(key: &str) -> String {
    match key {
        "dt" => "T, sampling time (s)".into(),
        "robots" => "n, robots".into(),
        "noise" => "σ, sensor noise (d_u)".into(),
        "burst" => "mean burst length (steps)".into(),
        "range" | "spacing" | "init_side" | "min_separation" | "diverge_limit" => format!("{key} (d_u)"),
        "duration" => "duration (s)".into(),
        _ => key.into(),
    }
}

/// Panels of a figure against a key, and what the caption says of them.
struct Against {
    panels: Vec<(Panel, Panel)>,
    /// How many panels there would be before thinning.
    of: usize,
    /// The x axis is logarithmic, its values spanning this factor.
    x_log: Option<f64>,
    discrete: bool,
}

impl Against {
    /// The caption's words on the x axis and the panels left out.
    fn words(&self, x: &str) -> String {
        let mut w = String::new();
        if self.discrete {
            w += &format!(" With fewer than {LINE_FROM} values of {x}, each is a marker with its interval as a bar.");
        }
        if let Some(f) = self.x_log {
            w += &format!(" {x} is on a log axis: its values span a factor of {}.", fmt_num((f * 10.0).round() / 10.0));
        }
        if self.panels.len() < self.of {
            w += &format!(
                " {} of the {} panels are shown, evenly spread; summary.csv has every one.",
                self.panels.len(),
                self.of
            );
        }
        w
    }
}

/// The panels against `vs`: one per combination of the other coordinates (at most `MANY`),
/// each series a scheme through `value` with its interval as a band (missing values break
/// the line), each with its strip of the diverged fraction.
fn against(
    exp: &Experiment,
    stats: &Stats,
    vs: &Versus,
    y_label: &str,
    value: &dyn Fn(&SummaryRow) -> WithInterval,
) -> Against {
    let mut panels: Vec<(String, Vec<Series>, Vec<Series>)> = Vec::new();
    let empty = || -> Vec<Series> {
        exp.schemes
            .iter()
            .map(|&s| Series { label: s.to_string(), style: style_of(s), points: Vec::new(), band: Vec::new() })
            .collect()
    };
    for r in &stats.summary {
        let (x, others) = split(r, vs);
        let at = panels.iter().position(|p| p.0 == others).unwrap_or_else(|| {
            panels.push((others.clone(), empty(), empty()));
            panels.len() - 1
        });
        let k = exp.schemes.iter().position(|&s| s == r.cell.scheme).expect("a scheme of the experiment");
        let (v, lo, hi) = value(r);
        panels[at].1[k].points.push((x, v.unwrap_or(f64::NAN)));
        if let (Some(lo), Some(hi)) = (lo, hi) {
            panels[at].1[k].band.push((x, lo, hi));
        }
        panels[at].2[k].points.push((x, r.diverged.fraction.unwrap_or(0.0)));
    }
    let x_label = if vs.axis.is_none() { "α, loss probability".to_string() } else { key_words(&vs.name) };
    // A swept key over a factor of eight or more (dt = 0.025 … 0.3) reads on a log axis.
    let xs = stats.summary.iter().map(|r| split(r, vs).0);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let x_log = vs.axis.is_some() && lo > 0.0 && hi / lo >= 8.0;
    let mut distinct: Vec<f64> = stats.summary.iter().map(|r| split(r, vs).0).collect();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let discrete = distinct.len() < LINE_FROM;
    let of = panels.len();
    let keep = thin(of, &[]);
    let panels = panels
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep.contains(i))
        .map(|(_, (title, mut main, mut strip))| {
            for s in main.iter_mut().chain(strip.iter_mut()) {
                s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
                s.band.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            let strip = Panel {
                y: YScale::Fixed(0.0, 1.0),
                strip: true,
                x_log,
                discrete,
                ..Panel::lines("", &x_label, "diverged", strip)
            };
            (Panel { x_log, discrete, ..Panel::lines(title, &x_label, y_label, main) }, strip)
        })
        .collect();
    Against { panels, of, x_log: x_log.then_some(hi / lo), discrete }
}

/// Rows of panels, `COLUMNS` wide, each row of panels followed by the row of their strips when
/// `strips`.
fn rows_of(panels: Vec<(Panel, Panel)>, strips: bool) -> Vec<Vec<Panel>> {
    let mut rows = Vec::new();
    for chunk in panels.chunks(COLUMNS) {
        rows.push(chunk.iter().map(|p| p.0.clone()).collect());
        if strips {
            rows.push(chunk.iter().map(|p| p.1.clone()).collect());
        }
    }
    rows
}

fn summaries(exp: &Experiment, stats: &Stats, centre: Centre) -> Vec<Named> {
    let mut out = Vec::new();
    let (short, bands) = (centre.short(), centre.note(stats.resamples));
    let band_words = match stats.resamples {
        0 => "no bands (made with --bootstrap 0, which makes no intervals)".to_string(),
        b => format!(
            "bands the 95 % percentile-bootstrap interval of the {short} ({b} resamples), resampling the trials of \
             each α (and point) together for every scheme (paired, stratified)"
        ),
    };
    for vs in versus(exp) {
        let l = against(exp, stats, &vs, &format!("mean l_α (d_u), {short}"), &|r| centre.of(&r.l_mean));
        let x = if vs.axis.is_none() { "α".to_string() } else { vs.name.clone() };
        let l_words = l.words(&x);
        // The strips only where some trial diverged: a row of flat zeros says less than a word.
        let diverged = stats.summary.iter().any(|r| r.diverged.fraction.is_some_and(|f| f > 0.0));
        let limit = exp.diverge_limit_words();
        let (note, strips) = if diverged {
            (
                format!("{bands} Strips: the fraction of trials that diverged."),
                format!(
                    "beneath each panel the fraction of trials whose lossy swarm diverged (l_α beyond {limit}, \
                     docs/model.md §6), which the means include at their frozen values"
                ),
            )
        } else {
            (format!("{bands} No trial diverged."), format!("no trial diverged (l_α beyond {limit})"))
        };
        out.push(Named {
            stem: format!("fig_l_mean_vs_{}", vs.name),
            figure: Figure {
                title: format!("l_mean against {x}: {}", exp.name),
                rows: rows_of(l.panels, diverged),
                note,
            },
            caption: format!(
                "l_mean, the mean over steps 1 … S of l_α, against {x}: {} of {} paired trials; {band_words}; \
                 {strips}.{l_words}",
                centre.words(),
                exp.trials,
            ),
        });
        let e = against(exp, stats, &vs, &format!("estimation error (d_u), {short}"), &|r| centre.of(&r.est_err));
        let e_words = e.words(&x);
        out.push(Named {
            stem: format!("fig_est_err_vs_{}", vs.name),
            figure: Figure {
                title: format!("estimation error against {x}: {}", exp.name),
                rows: rows_of(e.panels, false),
                note: bands.clone(),
            },
            caption: format!(
                "est_err, the error |ĉ − p| of the concealed positions pooled over every lost packet of a trial, against \
                 {x}: {} of the trials that lost one; {band_words}.{e_words}",
                centre.words()
            ),
        });
    }
    out
}

/// The Wilson 95 % interval of a proportion k/n (0 to 1 where n = 0).
fn wilson(k: usize, n: usize) -> (f64, f64) {
    crate::report::inference::wilson(k as u64, n as u64).unwrap_or((0.0, 1.0))
}

/// A scheme's fraction of its `n` trials with `count(x)` at each x, with Wilson bands.
fn fraction_series(s: Scheme, xs: &[f64], n: usize, count: impl Fn(f64) -> usize) -> Series {
    let counts: Vec<(f64, usize)> = xs.iter().map(|&x| (x, count(x))).collect();
    Series {
        label: s.to_string(),
        style: style_of(s),
        points: counts.iter().map(|&(x, k)| (x, k as f64 / n.max(1) as f64)).collect(),
        band: counts
            .iter()
            .map(|&(x, k)| {
                let (l, h) = wilson(k, n);
                (x, l, h)
            })
            .collect(),
    }
}

/// The cumulative fraction of trials converged by time t, against t up to the horizon, with
/// Wilson bands: the time to convergence as the event it is, censored at the horizon.
fn convergence(exp: &Experiment, layout: &Layout, stats: &Stats, set: &Set) -> Named {
    let panels = set
        .groups
        .iter()
        .map(|&(gi, p, ref g)| {
            let (cols, info) = (&stats.columns[layout.cells_of(gi)], &stats.groups[gi]);
            let steps = layout.steps[layout.cell(gi, 0)];
            // At most ~100 times, every step where there are fewer, the last step always.
            let stride = steps.div_ceil(100).max(1);
            let mut at: Vec<usize> = (0..=steps).step_by(stride).collect();
            if at.last() != Some(&steps) {
                at.push(steps);
            }
            let times: Vec<f64> = at.iter().map(|&k| k as f64 * info.dt).collect();
            let series = exp
                .schemes
                .iter()
                .zip(cols)
                .map(|(&s, c)| {
                    let converged: Vec<f64> = c.times(info.dt).into_iter().flatten().collect();
                    fraction_series(s, &times, c.converge.len(), |t| converged.iter().filter(|&&x| x <= t).count())
                })
                .collect();
            Panel {
                y: YScale::Fixed(0.0, 1.0),
                ..Panel::lines(panel_title(exp, set, p, g.alpha), "t (s)", "fraction converged by t", series)
            }
        })
        .collect();
    Named::of_set(
        exp,
        set,
        "fig_convergence",
        "time to convergence",
        panels,
        "Bands: Wilson 95 % interval of the fraction.",
        format!(
            "Time to convergence: the fraction of the {} trials whose swarm had formed by t (form_err below 0.05 d_u \
             from then through the last step S), against t, up to S·dt; bands the Wilson 95 % interval of the fraction \
             (higher and further left is better). A trial counts from the last time it entered the 0.05 d_u band, and one \
             that forms after S is not seen: the curve, its end value (the fraction converged) and the restricted mean \
             time of summary.csv are statements at this horizon.",
            exp.trials
        ),
    )
}

fn profile(exp: &Experiment, layout: &Layout, stats: &Stats, set: &Set) -> Named {
    let panels = set
        .groups
        .iter()
        .map(|&(gi, p, ref g)| {
            let cols = &stats.columns[layout.cells_of(gi)];
            let all = cols.iter().flat_map(|c| c.l_mean.iter().copied()).filter(|v| *v > 0.0);
            let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
            let taus: Vec<f64> = if hi > 0.0 {
                let (a, b) = (lo.log10(), hi.log10().max(lo.log10() + 1e-9));
                (0..=48).map(|k| 10f64.powf(a + (b - a) * k as f64 / 48.0)).collect()
            } else {
                Vec::new()
            };
            let series = exp
                .schemes
                .iter()
                .zip(cols)
                .map(|(&s, c)| {
                    fraction_series(s, &taus, c.l_mean.len(), |t| c.l_mean.iter().filter(|&&v| v <= t).count())
                })
                .collect();
            Panel {
                x_log: true,
                y: YScale::Fixed(0.0, 1.0),
                ..Panel::lines(
                    panel_title(exp, set, p, g.alpha),
                    "τ: l_mean threshold (d_u)",
                    "fraction of trials with l_mean ≤ τ",
                    series,
                )
            }
        })
        .collect();
    Named::of_set(
        exp,
        set,
        "fig_profile",
        "performance profile",
        panels,
        "Bands: Wilson 95 % interval of the fraction.",
        format!(
            "Performance profile: the fraction of the {} trials whose l_mean is at most τ, against τ on a log axis (higher \
             and further left is better); bands the Wilson 95 % interval of the fraction. A curve that stays low at large τ \
             has trials that ran away.",
            exp.trials
        ),
    )
}

/// P(A better than B) in group g, from the pair (A, B) or (B, A) of `pairs.csv`.
fn p_better(stats: &Stats, g: &GroupKey, a: Scheme, b: Scheme) -> Option<f64> {
    let rows: Vec<&PairRow> = stats.pairs.iter().filter(|r| r.group == *g).collect();
    p_better_in(&rows, a, b)
}

/// P(A better than B) among the pairs of one group.
fn p_better_in(rows: &[&PairRow], a: Scheme, b: Scheme) -> Option<f64> {
    rows.iter().find_map(|r| {
        if (r.a, r.b) == (a, b) {
            r.p_better
        } else if (r.a, r.b) == (b, a) {
            r.p_better.map(|v| 1.0 - v)
        } else {
            None
        }
    })
}

fn improvement(exp: &Experiment, stats: &Stats, set: &Set) -> Named {
    let panels = set
        .groups
        .iter()
        .map(|(_, p, g)| {
            let mut cells = Vec::new();
            for &a in &exp.schemes {
                for &b in &exp.schemes {
                    let v = if a == b { 0.5 } else { p_better(stats, g, a, b).unwrap_or(0.5) };
                    cells.push((a.to_string(), b.to_string(), v));
                }
            }
            Panel {
                cells,
                ..Panel::lines(panel_title(exp, set, *p, g.alpha), "scheme B", "A (rows) better than B", Vec::new())
            }
        })
        .collect();
    Named::of_set(
        exp,
        set,
        "fig_improvement",
        "paired probability of improvement",
        panels,
        "P(l_mean of A < l_mean of B) + ½ P(equal), paired by trial. Blue ▲: the row's scheme is better; vermillion ▼: worse.",
        format!(
            "Paired probability of improvement: for each pair of schemes, the fraction of the {} paired trials in which \
             the row's scheme kept the swarm closer to its lossless twin than the column's did in the same trial (ties \
             count half); paired, unlike rliable's probability of improvement over independent draws. Blue and ▲ where \
             the row's scheme is better, vermillion and ▼ where it is worse; 0.5 is no better than chance.",
            exp.trials
        ),
    )
}

/// The pairs a regime map shows: those `[report] pairs` names, else every pair.
fn map_pairs(exp: &Experiment) -> Vec<(Scheme, Scheme)> {
    if !exp.report.pairs.is_empty() {
        return exp.report.pairs.clone();
    }
    let s = &exp.schemes;
    s.iter().enumerate().flat_map(|(i, &a)| s[i + 1..].iter().map(move |&b| (a, b))).collect()
}

/// With exactly one swept key: per pair of schemes, P(A better than B) at every (value, α).
fn regime_map(exp: &Experiment, layout: &Layout, stats: &Stats) -> Option<Named> {
    let [axis] = exp.sweep.as_slice() else { return None };
    if exp.schemes.len() < 2 {
        return None;
    }
    let key = axis.column();
    let pairs = map_pairs(exp);
    let mut cells: Vec<Vec<(String, String, f64)>> = vec![Vec::new(); pairs.len()];
    for g in &layout.groups {
        let rows: Vec<&PairRow> = stats.pairs.iter().filter(|r| r.group == *g).collect();
        let row = g.sweep.first().map_or(String::new(), |(_, v)| format!("{key} {v}"));
        for (k, &(a, b)) in pairs.iter().enumerate() {
            cells[k].push((row.clone(), format!("α {}", fmt_num(g.alpha)), p_better_in(&rows, a, b).unwrap_or(0.5)));
        }
    }
    let panels = pairs
        .iter()
        .zip(cells)
        .map(|(&(a, b), cells)| Panel {
            cells,
            ..Panel::lines(format!("P({a} better than {b})"), "α", key, Vec::new())
        })
        .collect();
    let which = if exp.report.pairs.is_empty() {
        format!("every pair of schemes A, B ({} pairs)", pairs.len())
    } else {
        format!("each pair A, B that the experiment's [report] pairs names ({})", pairs.len())
    };
    Some(Named {
        stem: format!("fig_regimes_{key}"),
        figure: Figure::grid(
            format!("where each scheme wins, {key} × α: {}", exp.name),
            panels,
            COLUMNS,
            "P(l_mean of A < l_mean of B) + ½ P(equal), paired by trial. Blue ▲: A is better; vermillion ▼: B is.",
        ),
        caption: format!(
            "Regime map: for {which}, the paired probability of improvement, the fraction of trials in \
             which A kept the swarm closer to its lossless twin than B in the same trial (ties count half), at every {key} (rows) and α (columns), over {} paired \
             trials each; blue and ▲ where A is better, vermillion and ▼ where B is (the signs read in greyscale). \
             0.5 is no better than chance; pairs.csv has the tests.",
            exp.trials
        ),
    })
}

/// The groups whose curves the figures draw (the l_α panels'): all but past `MANY` α or points.
pub fn drawn_groups(exp: &Experiment, layout: &Layout) -> Vec<GroupKey> {
    sets(exp, layout).into_iter().flat_map(|s| s.groups.into_iter().map(|g| g.2)).collect()
}

/// Every figure of the experiment; `curves` needs the rows of `drawn_groups` only.
pub fn figures(exp: &Experiment, layout: &Layout, curves: &[CurveRow], stats: &Stats, centre: Centre) -> Vec<Named> {
    let sets = sets(exp, layout);
    let mut out: Vec<Named> = sets.iter().map(|set| l_alpha(exp, curves, set)).collect();
    out.extend(summaries(exp, stats, centre));
    out.extend(regime_map(exp, layout, stats));
    for set in &sets {
        out.push(profile(exp, layout, stats, set));
        out.push(convergence(exp, layout, stats, set));
        if exp.schemes.len() >= 2 {
            out.push(improvement(exp, stats, set));
        }
    }
    for f in &mut out {
        // The figure decides its one kind of y axis; the caption gives the reason for a log one.
        if f.figure.y_log() {
            f.caption += " The y axis is logarithmic because the values span more than two decades; it cannot show a \
                          zero.";
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn many_values_get_a_few_panels_spread_evenly_with_the_papers_alphas() {
        assert_eq!(thin(5, &[]), [0, 1, 2, 3, 4]);
        assert_eq!(thin(12, &[]).len(), 12);
        assert_eq!(thin(500, &[]), [0, 100, 200, 299, 399, 499]);
        // α = 0.2 and 0.5 of 0, 0.002, …, 0.998 are indices 100 and 250.
        assert_eq!(thin(500, &[100, 250]), [0, 100, 200, 250, 399, 499]);
        let alphas: Vec<String> = (0..500).map(|i| format!("{}", i as f64 * 0.002)).collect();
        let exp = Experiment::parse(&format!("[channel]\nalpha = [{}]\n", alphas.join(", ")), "t", "t").unwrap();
        let shown = shown_alphas(&exp);
        assert_eq!(shown.len(), SHOWN);
        assert!(shown.iter().any(|&i| exp.alphas[i] == 0.2) && shown.iter().any(|&i| exp.alphas[i] == 0.5));
        assert!(thinned_words(&exp).contains("at 6 of the 500 α"));
    }
}
