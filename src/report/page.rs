//! `report.html`: one page over the result folder, readable offline and in a minute: the
//! experiment in words, a summary (the best scheme per α and point, and how the paper's claims
//! fared), the figures (the folder's own SVG files, with their PNG and PDF copies), the claims
//! grouped by the question they answer, and the summary and paired comparisons in compact
//! tables. Every string from the experiment is escaped by the template (maud).

use crate::model::channel::ChannelModel;
use crate::model::real::fmt_num;
use crate::report::answer::answers;
use crate::report::claims::{p_words, Claim, Question, Verdict};
use crate::report::figures::Named;
use crate::report::summary::{interval_words, Stats};
use crate::report::tables::{ClaimRow, Describe, GroupKey, Proportion, SummaryRow};
use crate::report::Centre;
use crate::spec::report::Family;
use crate::spec::Experiment;
use maud::{html, Markup, PreEscaped, DOCTYPE};

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{margin-bottom:.2em}h2{margin-top:1.8em;border-bottom:1px solid #ddd;padding-bottom:.2em}\
.scroll{max-width:100%;overflow-x:auto;margin:1em 0}\
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #d4d4d4;padding:3px 7px;vertical-align:top}\
th{background:#f3f3f3;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
td.t{text-align:left}figure{margin:1.5em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{font-size:14px;color:#333;margin-top:.4em}details{margin:1.5em 0}summary{cursor:pointer;font-weight:600}.supported{color:#0a6b2b}.contradicted{color:#a4260b}\
.muted{color:#666;font-size:13px}#answer{border-left:4px solid #2b6cb0;padding:.1em 0 .1em .9em;margin:1em 0}p.answer{margin:.4em 0;font-size:16px}";

/// A number for the page: three significant digits, in scientific notation when small or large.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}").replace('-', "−")
    } else {
        let digits = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{x:.digits$}").replace('-', "−")
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_else(|| "–".into())
}

/// "0.0123 [0.0101, 0.0150]".
fn with_interval(v: Option<f64>, lo: Option<f64>, hi: Option<f64>) -> String {
    match (v, lo, hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{} [{}, {}]", num(v), num(lo), num(hi)),
        (v, _, _) => opt(v),
    }
}

fn percent(x: Option<f64>) -> String {
    x.map(|v| format!("{:.1} %", 100.0 * v)).unwrap_or_else(|| "–".into())
}

/// "46.8 % [43.7, 49.9]".
fn proportion(p: &Proportion) -> String {
    match (p.fraction, p.ci_low, p.ci_high) {
        (Some(f), Some(lo), Some(hi)) => format!("{:.1} % [{:.1}, {:.1}]", 100.0 * f, 100.0 * lo, 100.0 * hi),
        (f, _, _) => percent(f),
    }
}

/// The experiment in words.
fn described(exp: &Experiment) -> String {
    let s = &exp.swarm;
    let list = |v: Vec<String>| v.join(", ");
    let sweep = if exp.sweep.is_empty() {
        String::new()
    } else {
        let axes: Vec<String> = exp
            .sweep
            .iter()
            .map(|a| format!("{} ∈ {{{}}}", a.column(), list(a.values.iter().map(|v| v.to_string()).collect())))
            .collect();
        format!(" Swept: {}, {} points in all.", axes.join("; "), exp.points.len())
    };
    // A swept key's base value describes no cell: say "swept" instead.
    let or_swept = |key: &str, text: String| {
        if exp.sweep.iter().any(|a| a.key == format!("swarm.{key}")) {
            format!("{key} swept")
        } else {
            text
        }
    };
    let c = &exp.channel;
    let swept = |key: &str| exp.sweep.iter().any(|a| a.key == format!("channel.{key}"));
    let alphas = list(exp.alphas.iter().map(|&a| fmt_num(a)).collect());
    let channel = match c.model {
        ChannelModel::GilbertElliott { burst: b } => format!(
            "packets are lost in bursts by a Gilbert–Elliott channel (per link a two-state Markov chain whose Bad \
             state loses every packet), with mean loss α ∈ {{{alphas}}} and {}",
            if swept("burst") {
                "the mean burst length swept".into()
            } else {
                format!("mean burst length {} steps", fmt_num(b))
            }
        ),
        _ if swept("model") => {
            format!("the loss model is swept (Bernoulli and Gilbert–Elliott), with mean loss α ∈ {{{alphas}}}")
        }
        _ => format!("packets are lost independently (a Bernoulli channel) with probability α ∈ {{{alphas}}}"),
    };
    let noise = if swept("noise") {
        " and the sensor noise is swept".to_string()
    } else if c.noise > 0.0 {
        format!(", and what arrives carries Gaussian sensor noise of σ = {} d_u", fmt_num(c.noise))
    } else {
        String::new()
    };
    format!(
        "{} paired trials (seed {}) of a swarm of {} over {} of {}, with {} and {}, in the {}; {channel}{noise}; \
         schemes: {}.{sweep} Every scheme and α of a trial starts from the same positions, and every \
         scheme at one α sees the same losses (nested across α under the Bernoulli channel, not under bursts of loss), \
         so every comparison below is paired by trial.",
        exp.trials,
        exp.seed,
        or_swept("robots", format!("{} robots", s.robots)),
        match s.duration {
            Some(d) => or_swept("duration", format!("{} s of simulated time (steps = duration / T)", fmt_num(d))),
            None => or_swept("steps", format!("{} steps", s.steps)),
        },
        or_swept("dt", format!("T = {} s", fmt_num(s.dt))),
        or_swept("gain_distance", format!("gain a = {} per second", fmt_num(s.gain_distance))),
        or_swept("gain_angle", format!("gain k = {} per second", fmt_num(s.gain_angle))),
        or_swept("frame", format!("{} frame", s.frame.name())),
        list(exp.schemes.iter().map(|s| s.to_string()).collect()),
    )
}

/// The cell's sweep coordinates, one table cell each.
fn sweep_cells(sweep: &[(String, crate::spec::sweep::SweepValue)]) -> Markup {
    html! { @for (_, v) in sweep { td.n { (v.to_string()) } } }
}

fn summary_table(exp: &Experiment, stats: &Stats) -> Markup {
    let interval = |d: &Describe| with_interval(d.mean, d.ci_low, d.ci_high);
    let iqm = |d: &Describe| with_interval(d.iqm, d.iqm_ci_low, d.iqm_ci_high);
    html! {
        div.scroll { table {
            tr {
                @for a in &exp.sweep { th { (a.column()) } }
                th { "α" } th { "scheme" } th { "l_mean, mean [95 % CI]" } th { "l_mean, IQM [95 % CI]" } th { "l_mean, median" }
                th { "est_err, median" } th { "converged by S [Wilson 95 %]" } th { "time to converge, restricted mean, s" }
                th { "time to converge, KM median, s" } th { "diverged at L_div [Wilson 95 %]" } th { "rank (IQM)" }
            }
            @for r in &stats.summary {
                tr {
                    (sweep_cells(&r.cell.sweep))
                    td.n { (fmt_num(r.cell.alpha)) } td.t { (r.cell.scheme.to_string()) }
                    td.n { (interval(&r.l_mean)) } td.n { (iqm(&r.l_mean)) } td.n { (opt(r.l_mean.median)) }
                    td.n { (opt(r.est_err.median)) } td.n { (proportion(&r.converged)) }
                    td.n { (with_interval(r.rmst, r.rmst_ci_low, r.rmst_ci_high)) " of " (num(r.horizon)) }
                    td.n { (r.km_median.map_or("not reached".into(), num)) }
                    td.n { (proportion(&r.diverged)) " at " (num(r.diverge_limit)) " d_u" }
                    td.n { (r.rank) }
                }
            }
        } }
    }
}

fn pairs_table(exp: &Experiment, stats: &Stats) -> Markup {
    html! {
        div.scroll { table {
            tr {
                @for a in &exp.sweep { th { (a.column()) } }
                th { "α" } th { "A" } th { "B" } th { "l_mean A − B, Hodges–Lehmann [95 % CI]" } th { "mean A − B" } th { "Holm p" }
                th { "rank-biserial r" } th { "paired P(A better)" } th { "wins / ties / losses of A" }
            }
            @for r in &stats.pairs {
                tr {
                    (sweep_cells(&r.group.sweep))
                    td.n { (fmt_num(r.group.alpha)) } td.t { (r.a.to_string()) } td.t { (r.b.to_string()) }
                    td.n { (with_interval(r.hl, r.hl_ci_low, r.hl_ci_high)) }
                    td.n { (opt(r.mean_diff)) }
                    td.n { (r.p_holm.map(p_words).unwrap_or_else(|| "no test".into())) }
                    td.n { (opt(r.rank_biserial)) }
                    td.n { (opt(r.p_better)) }
                    td.n { (r.wins) " / " (r.ties) " / " (r.losses) }
                }
            }
        } }
    }
}

/// How many of `claims` of the paper came out each way (the descriptive ones not counted).
fn tally<'a>(claims: impl Iterator<Item = &'a Claim>) -> String {
    let verdicts: Vec<Verdict> = claims.filter(|c| c.question.of_the_paper()).map(|c| c.verdict).collect();
    let words: Vec<String> = Verdict::JUDGED
        .iter()
        .map(|&v| (v, verdicts.iter().filter(|&&x| x == v).count()))
        .filter(|&(v, n)| n > 0 || matches!(v, Verdict::Supported | Verdict::Contradicted))
        .map(|(v, n)| format!("{n} {}", v.words()))
        .collect();
    words.join(", ")
}

/// How a user scheme's comparisons came out: "closer: 2, farther: 1, …".
fn outcomes(c: &Claim) -> String {
    Verdict::JUDGED
        .iter()
        .map(|v| (v.compared_words(), c.rows.iter().filter(|r| r.verdict == v.compared_words()).count()))
        .filter(|(_, n)| *n > 0)
        .map(|(w, n)| format!("{w}: {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// How the paper's claims fared: the tally, and per point and α where there are several.
fn glance(exp: &Experiment, stats: &Stats, claims: &[Claim]) -> Markup {
    let groups: Vec<&SummaryRow> = stats.summary.iter().filter(|r| r.rank == 1).collect();
    let at = |claim: &Claim, r: &SummaryRow| {
        claim.rows.iter().any(|row| row.sweep == r.cell.sweep && row.alpha == Some(r.cell.alpha))
    };
    html! {
        p { b { "The paper's claims, tested here: " } (tally(claims.iter())) "." }
        @if groups.len() > 1 {
            (folded(groups.len(), html! {
                div.scroll { table {
                    tr { @for a in &exp.sweep { th { (a.column()) } } th { "α" } th { "the paper's claims here" } }
                    @for r in &groups {
                        tr {
                            (sweep_cells(&r.cell.sweep))
                            td.n { (fmt_num(r.cell.alpha)) }
                            td.t { (tally(claims.iter().filter(|c| at(c, r)))) }
                        }
                    }
                } }
            }))
        }
    }
}

/// Answers (one sentence each) shown in full above the fold; beyond, a fold holds them.
const MAIN_ANSWERS: usize = 4;

/// The answer, first on the page: per point and α the best scheme against the runner-up, paired.
fn answer_block(exp: &Experiment, stats: &Stats, centre: Centre) -> Markup {
    let all = answers(stats, centre);
    if exp.schemes.len() < 2 || all.is_empty() {
        return html! {};
    }
    let (first, rest) = all.split_at(all.len().min(MAIN_ANSWERS));
    html! {
        div #answer {
            @for a in first { p.answer { (a.sentence()) } }
            @if !rest.is_empty() {
                details { summary { "The answer at the other " (rest.len()) " points and α" }
                    @for a in rest { p.answer { (a.sentence()) } }
                }
            }
            p.muted {
                "Best by the " (centre.short()) " of l_mean over the trials (" (if centre == Centre::Iqm { "the mean of their middle half; --centre mean ranks by the mean" } else { "--centre iqm ranks by the interquartile mean" })
                "); the pair's difference is per trial, so it is a test where overlapping intervals are not. \
                 Every pair: pairs.csv."
            }
        }
    }
}

/// What the run resolved: per metric the claims' interval half-widths, and for each undecided
/// claim the trials that would decide it.
fn precision_block(exp: &Experiment, claims: &[Claim]) -> Markup {
    let rows: Vec<&ClaimRow> = claims.iter().filter(|c| c.question.of_the_paper()).flat_map(|c| &c.rows).collect();
    let spans: Vec<String> = [("l_mean", "d_u on l_mean"), ("converge_time", "s on the time to converge")]
        .iter()
        .filter_map(|&(metric, words)| {
            let w: Vec<f64> =
                rows.iter().filter(|r| r.metric.starts_with(metric)).filter_map(|r| r.half_width).collect();
            let lo = w.iter().copied().reduce(f64::min)?;
            let hi = w.iter().copied().reduce(f64::max)?;
            Some(format!("±{} to ±{} {words}", num(lo), num(hi)))
        })
        .collect();
    let undecided: Vec<&&ClaimRow> = rows.iter().filter(|r| r.trials_to_decide.is_some()).collect();
    // Undecided without an interval to narrow: the fraction converged, by McNemar's test.
    let untold =
        rows.iter().filter(|r| r.verdict == Verdict::Undecided.words() && r.trials_to_decide.is_none()).count();
    let target = |metric: &str| {
        let set =
            if metric.starts_with("l_mean") { exp.report.precision.l_mean } else { exp.report.precision.convergence };
        set.map_or("the half-width that would decide it".to_string(), |w| {
            format!("±{} ([report] precision)", fmt_num(w))
        })
    };
    html! {
        @if !spans.is_empty() {
            p {
                b { "Precision. " }
                "At " (exp.trials) " trials the claims' intervals (each at its Holm level) reach " (spans.join("; ")) "."
                @if untold > 0 {
                    " " (untold) " undecided comparisons have no interval to narrow (the fraction converged, by McNemar's test)."
                }
                @if undecided.is_empty() { " No comparison with an interval is undecided." } @else {
                    " " (undecided.len()) " comparisons are undecided; an interval narrows as 1/√n, so at the observed spread n·(w/w_target)² trials would decide each (an estimate: the spread and the estimate move with more trials):"
                }
            }
            @if !undecided.is_empty() {
                (folded(undecided.len(), html! {
                    div.scroll { table {
                        tr { th { "claim" } th { "A − B" } th { "half-width now" } th { "w_target" } th { "trials that would decide it" } }
                        @for r in &undecided {
                            tr {
                                td.t { (r.claim) } td.t { (r.a) " − " (r.b) }
                                td.n { (opt(r.half_width)) } td.t { (target(&r.metric)) }
                                td.n { "about " (r.trials_to_decide.unwrap_or(0)) }
                            }
                        }
                    } }
                }))
            }
        }
    }
}

/// A claim's verdict at one point, and whether its estimate points the claim's way (None:
/// no estimate, zero, or a claim of several comparisons).
type Seen = (Verdict, Option<bool>);
type AtPoint = Option<Seen>;

/// A claim of the paper with its point's words taken out ("… (α = 0.2)"), and its verdict at
/// each point: what the claim-stability table lists.
fn by_point(exp: &Experiment, claims: &[Claim]) -> Vec<(String, Vec<AtPoint>)> {
    let mut out: Vec<(String, Vec<AtPoint>)> = Vec::new();
    for c in claims.iter().filter(|c| c.question.of_the_paper()) {
        let Some(row) = c.rows.first() else { continue };
        let Some(point) = row.point.filter(|&p| p < exp.points.len()) else { continue };
        let words = GroupKey { sweep: row.sweep.clone(), alpha: 0.0 }.point();
        let claim = c.claim.replacen(&words, "", 1);
        // A claim of one comparison (a faster-claim's first row is its time): the sign of its
        // estimate, so that a flip within the margin (negligible one way, then the other) shows.
        let one = c.rows.len() == 1 || c.question == Question::Faster;
        let higher_better = row.metric == "converged";
        let way = row.estimate.filter(|&e| one && e != 0.0).map(|e| (e < 0.0) != higher_better);
        let k = match out.iter().position(|(t, _)| *t == claim) {
            Some(k) => k,
            None => {
                out.push((claim, vec![None; exp.points.len()]));
                out.len() - 1
            }
        };
        out[k].1[point] = Some((c.verdict, way));
    }
    out
}

/// A sweep value as a column head: a number to the page's digits.
fn short_value(v: &crate::spec::sweep::SweepValue) -> String {
    let text = v.to_string();
    text.parse::<f64>().map_or(text, num)
}

/// The claim-stability table of a sweep: each claim of the paper's verdict at each point, and
/// under how many of the points it holds (supported) and points its way.
fn stability(exp: &Experiment, claims: &[Claim]) -> Markup {
    if exp.points.len() < 2 {
        return html! {};
    }
    let rows = by_point(exp, claims);
    let head = |p: usize| exp.points[p].values.iter().map(short_value).collect::<Vec<_>>().join(" / ");
    let axes = exp.sweep.iter().map(|a| a.column()).collect::<Vec<_>>().join(" / ");
    let count = |v: &[AtPoint], f: &dyn Fn(&Seen) -> bool| v.iter().flatten().filter(|x| f(x)).count();
    let cell = |x: &Seen| match x {
        (v @ (Verdict::Negligible | Verdict::Equivalent | Verdict::Undecided), Some(w)) => {
            format!("{} ({})", v.words(), if *w { "its way" } else { "against" })
        }
        (v, _) => v.words().to_string(),
    };
    let steady = rows.iter().filter(|(_, v)| v.iter().flatten().all(|x| Some(x) == v.iter().flatten().next())).count();
    html! {
        h3 { "Does a verdict survive the sweep?" }
        p.muted {
            "Each claim of the paper's verdict at each of the " (exp.points.len()) " points of the sweep (columns: " (axes)
            "; each choice a sweep varies is a reading the paper may leave open, docs/robustness.md), \
             whether its estimate points the claim's way where the verdict alone does not say, and under how \
             many points it holds (supported) and points its way. "
            (steady) " of " (rows.len())
            " claims get the same verdict at every point; a claim that one choice flips is not a finding of \
             either reading alone."
        }
        (folded(rows.len(), html! {
            div.scroll { table {
                tr { th { "claim of the paper" } @for p in 0..exp.points.len() { th { (head(p)) } } th { "holds under" } th { "its way under" } }
                @for (claim, verdicts) in &rows {
                    @let measured = verdicts.iter().flatten().count();
                    tr {
                        td.t { (claim) }
                        @for v in verdicts {
                            @let class = match v { Some((Verdict::Supported, _)) => "supported", Some((Verdict::Contradicted, _)) => "contradicted", _ => "" };
                            td class={ "t " (class) } { (v.as_ref().map_or("–".to_string(), cell)) }
                        }
                        td.n { (count(verdicts, &|x| x.0 == Verdict::Supported)) " of " (measured) }
                        td.n { (count(verdicts, &|x| x.0 == Verdict::Supported || x.1 == Some(true) && x.0 != Verdict::Contradicted)) " of " (measured) }
                    }
                }
            } }
        }))
    }
}

/// The claims, a table per question.
fn claims_tables(claims: &[Claim]) -> Markup {
    html! {
        @for q in Question::ALL {
            @let these: Vec<&Claim> = claims.iter().filter(|c| c.question == q).collect();
            @if !these.is_empty() {
                h3 { (q.words()) }
                @if q.of_the_paper() { p.muted { (tally(these.iter().copied())) "." } }
                (folded(these.len(), html! {
                    div.scroll { table {
                        @if q.of_the_paper() {
                            tr { th { "claim of the paper" } th { "measured" } th { "statistic" } th { "verdict" } }
                        } @else {
                            tr { th { "comparison (claims nothing)" } th { "measured" } th { "statistic" } th { "outcomes" } }
                        }
                        @for c in &these {
                            @let class = match c.verdict { Verdict::Supported => "supported", Verdict::Contradicted => "contradicted", _ => "" };
                            @let verdict = if q.of_the_paper() { c.verdict.words().to_string() } else { outcomes(c) };
                            tr { td.t { (c.claim) } td.t { (c.measured) } td.t { (c.statistic) } td class={ "t " (class) } { (verdict) } }
                        }
                    } }
                }))
            }
        }
    }
}

/// Numbered figure `k` with its caption and its files.
fn figure(k: usize, f: &Named) -> Markup {
    html! {
        figure {
            a href={ (f.stem) ".png" } { img src={ (f.stem) ".svg" } alt=(f.figure.title) loading="lazy"; }
            figcaption {
                b { "Figure " (k) ". " } (f.caption) " "
                span.muted { "(" a href={ (f.stem) ".svg" } { "SVG" } ", " a href={ (f.stem) ".png" } { "PNG" } ", " a href={ (f.stem) ".pdf" } { "PDF" } ")" }
            }
        }
    }
}

/// Figures of more panels than this go under a fold, where they do not lengthen the page.
const MAIN_PANELS: usize = 6;
/// Tables of more rows than this, likewise.
const MAIN_ROWS: usize = 40;

/// A table of `rows` rows, under a fold when it is long.
fn folded(rows: usize, table: Markup) -> Markup {
    html! {
        @if rows <= MAIN_ROWS { (table) } @else { details { summary { "Show all " (rows) " rows" } (table) } }
    }
}

/// A self-contained HTML page: its title, its style sheet and its body.
pub fn document(title: &str, style: &str, body: Markup) -> String {
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta name="viewport" content="width=device-width, initial-scale=1";
                title { (title) }
                style { (PreEscaped(style)) }
            }
            body { (body) }
        }
    };
    page.into_string() + "\n"
}

/// The page over the result folder, whose figures are `figures`.
pub fn page(exp: &Experiment, stats: &Stats, claims: &[Claim], figures: &[Named], centre: Centre) -> String {
    let (main, detail): (Vec<&Named>, Vec<&Named>) = figures.iter().partition(|f| f.figure.panels() <= MAIN_PANELS);
    let body = html! {
                h1 { (exp.name) }
                (answer_block(exp, stats, centre))
                @if !exp.description.is_empty() { p { (exp.description) } }
                p { (described(exp)) }
                p {
                    "l_α is the mean distance between the lossy swarm and its lossless twin, in units of the spacing d_u; \
                     l_mean is its mean over the steps of a trial. A trial whose l_α passes "
                    (exp.diverge_limit_words()) " diverged and is frozen (docs/model.md §6); the statistics include it."
                }
                h2 { "Summary" }
                (glance(exp, stats, claims))
                h2 { "Figures" }
                @for (k, f) in main.iter().enumerate() { (figure(k + 1, f)) }
                @if !detail.is_empty() {
                    details {
                        summary {
                            "Small multiples: every " (if exp.sweep.is_empty() { "α" } else { "point and α" })
                            " in its own panel (" (detail.len()) " figures; open a figure for full size)"
                        }
                        @for (k, f) in detail.iter().enumerate() { (figure(main.len() + k + 1, f)) }
                    }
                }
                h2 { "The paper's claims against this experiment" }
                p.muted {
                    "Each claim is a family of paired comparisons of A − B, Holm-adjusted within "
                    (if exp.report.family() == Family::Alpha { "the family (one per claim, point and α)" } else { "one family over the whole experiment" })
                    ". Each comparison has one procedure: on l_mean Pratt's signed-rank test with the Hodges–Lehmann interval \
                     that inverts it; on the time to convergence the restricted mean (a trial that never converged counts the \
                     horizon) by the paired t test and its interval, and the fraction converged by McNemar's test. Every \
                     interval is taken at the level Holm's procedure judged its comparison at, so a verdict is significant \
                     exactly when its interval leaves 0 out. Margins of practical equivalence: ±"
                    (fmt_num(exp.report.margin.l_mean())) " d_u on l_mean, ±" (fmt_num(exp.report.margin.convergence()))
                    " s on the time to convergence. Supported or contradicted: significant and not within the margin; \
                     negligible: significant but within it; equivalent: not significant and within it; undecided: neither. \
                     The mean difference is a second estimand with its 95 % bootstrap interval; where it and the robust \
                     centre point different ways, the row says so. p-values below 1e−10 are shown only as that. Every row: \
                     claims.csv."
                }
                (precision_block(exp, claims))
                (stability(exp, claims))
                (claims_tables(claims))
                h2 { "Every cell" }
                p.muted { "Per cell over " (exp.trials) " trials; " (interval_words(stats.resamples)) ". Every column: summary.csv." }
                (folded(stats.summary.len(), summary_table(exp, stats)))
                h2 { "Paired comparisons" }
                p.muted {
                    "Per trial, l_mean of A minus l_mean of B (negative: A kept the swarm closer); the effect is the \
                     Hodges–Lehmann estimate, the paired P(A better) the fraction of trials in which A was closer (ties \
                     half); Holm within "
                    (if exp.report.family() == Family::Experiment { "the whole experiment".to_string() } else if exp.sweep.is_empty() { "each α".to_string() } else { "each point and α".to_string() })
                    ", the Hodges–Lehmann interval at the level Holm judged the pair at, verdicts (closer, farther, \
                     negligible, equivalent, undecided) against ±" (fmt_num(exp.report.margin.l_mean())) " d_u. Every column: pairs.csv."
                }
                (folded(stats.pairs.len(), pairs_table(exp, stats)))
                p.muted { "The columns of every table are explained in README.md. Generated by swarmplc " (env!("CARGO_PKG_VERSION")) "." }
    };
    document(&format!("swarmplc: {}", exp.name), STYLE, body)
}
