//! `claims.tex` and `summary.tex`: the claims and the per-cell summary as booktabs tables to
//! `\input` into a paper (pdflatex; `\usepackage{booktabs}`). Every string from the
//! experiment is escaped, and the page's Unicode (α, −, ±, ℓ, …) written as LaTeX, so that a
//! plain pdflatex compiles them.

use crate::model::real::fmt_num;
use crate::report::claims::{p_words, Claim, Question};
use crate::report::page::num;
use crate::report::summary::Stats;
use crate::report::tables::{ClaimRow, Proportion};
use crate::report::Centre;
use crate::spec::Experiment;
use std::fmt::Write;

/// The files this module makes.
pub const CLAIMS_TEX: &str = "claims.tex";
pub const SUMMARY_TEX: &str = "summary.tex";

/// `s` as LaTeX text: its special characters escaped, the Unicode this project writes as
/// LaTeX, and any other character outside ASCII as '?' (pdflatex has no glyph for it).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\textbackslash{}"),
            '&' | '%' | '$' | '#' | '_' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            '<' => out.push_str("$<$"),
            '>' => out.push_str("$>$"),
            '|' => out.push_str("$|$"),
            'α' => out.push_str("$\\alpha$"),
            'σ' => out.push_str("$\\sigma$"),
            'Δ' => out.push_str("$\\Delta$"),
            'ℓ' => out.push_str("$\\ell$"),
            '−' => out.push_str("$-$"),
            '±' => out.push_str("$\\pm$"),
            '≤' => out.push_str("$\\le$"),
            '≥' => out.push_str("$\\ge$"),
            '×' => out.push_str("$\\times$"),
            '·' => out.push_str("$\\cdot$"),
            '∈' => out.push_str("$\\in$"),
            '→' => out.push_str("$\\to$"),
            '≈' => out.push_str("$\\approx$"),
            '–' => out.push_str("--"),
            '—' => out.push_str("---"),
            '’' => out.push('\''),
            c if c.is_ascii() => out.push(c),
            _ => out.push('?'),
        }
    }
    out
}

/// A number as the page writes it, in math: "1.2e−5" as 1.2 × 10⁻⁵.
fn number(text: &str) -> String {
    let text = text.replace('−', "-");
    let (sign, body) = text.strip_prefix("< ").map_or(("", text.as_str()), |b| ("<", b));
    match body.split_once('e') {
        Some((m, e)) => {
            let m = if m == "1" { String::new() } else { format!("{m}\\times ") };
            format!("${sign}{m}10^{{{}}}$", e.trim_start_matches('+'))
        }
        None => format!("${sign}{body}$"),
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("--".into(), |v| number(&num(v)))
}

/// "0.0123 [0.0101, 0.0150]".
fn with_interval(v: Option<f64>, lo: Option<f64>, hi: Option<f64>) -> String {
    match (v, lo, hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{} [{}, {}]", number(&num(v)), number(&num(lo)), number(&num(hi))),
        (v, _, _) => opt(v),
    }
}

fn percent(p: &Proportion) -> String {
    match (p.fraction, p.ci_low, p.ci_high) {
        (Some(f), Some(lo), Some(hi)) => format!("{:.1} [{:.1}, {:.1}]", 100.0 * f, 100.0 * lo, 100.0 * hi),
        (Some(f), _, _) => format!("{:.1}", 100.0 * f),
        _ => "--".into(),
    }
}

/// The unit of a claims metric, for its column.
fn unit(metric: &str) -> &'static str {
    match metric {
        "l_mean" | "l_mean_did" => " ($d_u$)",
        "converge_time" => " (s)",
        _ => "",
    }
}

/// The header every file starts with: where it came from and how to use it.
fn header(out: &mut String, file: &str, exp: &Experiment) {
    let _ = writeln!(
        out,
        "% {file} of the swarmplc result \"{}\" (swarmplc {}): booktabs tables in table* floats\n\
         % of at most {FLOAT_ROWS} rows. In a paper: \\usepackage{{booktabs}}, then \\input{{{file}}}.",
        exp.name,
        env!("CARGO_PKG_VERSION")
    );
}

/// The most rows of one float: more would not fit a page of 10 pt text.
const FLOAT_ROWS: usize = 24;

/// A table: its caption and label, column alignment and head, and its rows in blocks (a
/// block's rows stay together; blocks are set apart by a little space).
struct Table {
    caption: String,
    label: String,
    align: String,
    head: String,
    blocks: Vec<Vec<String>>,
}

impl Table {
    /// As table* floats of at most `FLOAT_ROWS` rows (blocks split only where longer), the
    /// later ones captioned "(continued)".
    fn write(&self, out: &mut String) {
        let mut floats: Vec<Vec<&Vec<String>>> = vec![Vec::new()];
        let mut rows = 0;
        for b in &self.blocks {
            if rows > 0 && rows + b.len() > FLOAT_ROWS {
                floats.push(Vec::new());
                rows = 0;
            }
            floats.last_mut().expect("one float at least").push(b);
            rows += b.len();
        }
        for (k, blocks) in floats.iter().enumerate() {
            let continued = if k > 0 { " (continued)" } else { "" };
            let _ = writeln!(
                out,
                "\\begin{{table*}}[tbp]\n\\centering\n\\footnotesize\n\\setlength{{\\tabcolsep}}{{4pt}}\n\\caption{{{}{continued}}}\n\\label{{{}{}}}\n\
                 \\begin{{tabular}}{{@{{}}{}@{{}}}}\n\\toprule\n{} \\\\\n\\midrule",
                self.caption,
                self.label,
                if k > 0 { format!("-{}", k + 1) } else { String::new() },
                self.align,
                self.head
            );
            for (j, b) in blocks.iter().enumerate() {
                if j > 0 {
                    out.push_str("\\addlinespace\n");
                }
                for r in b.iter() {
                    let _ = writeln!(out, "{r} \\\\");
                }
            }
            out.push_str("\\bottomrule\n\\end{tabular}\n\\end{table*}\n\n");
        }
    }
}

/// The sweep's columns: their alignment and their heads.
fn sweep_heads(exp: &Experiment) -> (String, String) {
    let heads: Vec<String> = exp.sweep.iter().map(|a| format!("{} & ", escape(a.column()))).collect();
    ("r".repeat(exp.sweep.len()), heads.concat())
}

fn sweep_cells(sweep: &[(String, crate::spec::sweep::SweepValue)]) -> String {
    sweep.iter().map(|(_, v)| format!("{} & ", escape(&v.to_string()))).collect()
}

/// `claims.tex`: per question of the claims, a table with a row per claims.csv row (the
/// claim's words on its first).
pub fn claims_tex(exp: &Experiment, claims: &[Claim]) -> String {
    let mut out = String::new();
    header(&mut out, CLAIMS_TEX, exp);
    for q in Question::ALL {
        let blocks: Vec<Vec<String>> = claims
            .iter()
            .filter(|c| c.question == q)
            .map(|c| c.rows.iter().enumerate().map(|(k, r)| claim_row(if k == 0 { &c.claim } else { "" }, r)).collect())
            .collect();
        if blocks.is_empty() {
            continue;
        }
        Table {
            caption: format!("{} ({}: swarmplc, {} paired trials)", escape(q.words()), escape(&exp.name), exp.trials),
            label: format!("tab:{}-{}", exp.name, q.label()),
            align: "p{0.19\\linewidth}p{0.12\\linewidth}lrrrl".into(),
            head: "Claim & $A - B$ & Estimate [interval] & Level & $P(A\\ \\mathrm{better})$ & Holm $p$ & Verdict"
                .into(),
            blocks,
        }
        .write(&mut out);
    }
    out
}

fn claim_row(claim: &str, r: &ClaimRow) -> String {
    let estimate = match r.estimate {
        None => "--".to_string(),
        Some(_) => with_interval(r.estimate, r.ci_low, r.ci_high),
    };
    // The unit beside A − B, whose column wraps, not beside the numbers.
    format!(
        "{} & {} $-$ {}{} & {estimate} & {} & {} & {} & {}",
        escape(claim),
        escape(&r.a),
        escape(&r.b),
        unit(&r.metric),
        r.confidence.map_or("--".into(), |c| format!("{:.1}\\,\\%", 100.0 * c)),
        opt(r.p_better),
        r.holm_p.map_or("--".into(), |p| number(&p_words(p))),
        escape(&r.verdict)
    )
}

/// `summary.tex`: per cell the centre of ℓ_mean with its interval, the fraction converged, the
/// restricted mean time to convergence and the fraction diverged; a block per point and α.
pub fn summary_tex(exp: &Experiment, stats: &Stats, centre: Centre) -> String {
    let mut out = String::new();
    header(&mut out, SUMMARY_TEX, exp);
    let (align, heads) = sweep_heads(exp);
    let mut blocks: Vec<Vec<String>> = Vec::new();
    let mut last = None;
    for r in &stats.summary {
        let group = (r.cell.sweep.clone(), r.cell.alpha.to_bits());
        if last.as_ref() != Some(&group) {
            blocks.push(Vec::new());
            last = Some(group);
        }
        let (c, lo, hi) = centre.of(&r.l_mean);
        blocks.last_mut().expect("a block").push(format!(
            "{}{} & {} & {} & {} & {} of {} & {} & {}",
            sweep_cells(&r.cell.sweep),
            number(&fmt_num(r.cell.alpha)),
            escape(&r.cell.scheme.to_string()),
            with_interval(c, lo, hi),
            percent(&r.converged),
            with_interval(r.rmst, r.rmst_ci_low, r.rmst_ci_high),
            number(&num(r.horizon)),
            percent(&r.diverged),
            r.rank
        ));
    }
    Table {
        caption: format!(
            "$\\ell_{{\\mathrm{{mean}}}}$ per scheme and $\\alpha$ ({}: swarmplc, {} paired trials; {} with its 95\\,\\% \
             bootstrap interval; converged and diverged in \\% with Wilson 95\\,\\% intervals; time to converge: restricted \
             mean in s)",
            escape(&exp.name),
            exp.trials,
            centre.short()
        ),
        label: format!("tab:{}-summary", exp.name),
        align: format!("{align}rlllllr"),
        head: format!(
            "{heads}$\\alpha$ & Scheme & $\\ell_{{\\mathrm{{mean}}}}$ ($d_u$) & Converged & Time to converge & Diverged & Rank"
        ),
        blocks,
    }
    .write(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_numbers_become_latex() {
        assert_eq!(escape("a_b & 50 % {x} α = 0.2 − ±"), "a\\_b \\& 50 \\% \\{x\\} $\\alpha$ = 0.2 $-$ $\\pm$");
        assert_eq!(escape("ok 漢"), "ok ?");
        assert_eq!(number("−0.0123"), "$-0.0123$");
        assert_eq!(number("1.2e−5"), "$1.2\\times 10^{-5}$");
        assert_eq!(number("< 1e−10"), "$<10^{-10}$");
    }
}
