//! From a run's tables to what a researcher reads: the typed tables (the only CSV reader and
//! writer), the aggregates behind `curves.csv`, the statistics, the claims, the figures and
//! the page. Nothing here writes to disk: `build` returns the files, the run layer writes them.

pub mod animate;
pub mod answer;
pub mod bootstrap;
pub mod claims;
pub mod cost;
pub mod curves;
pub mod figures;
pub mod inference;
pub mod latex;
pub mod page;
pub mod pdf;
pub mod plot;
pub mod render;
pub mod stats;
pub mod summary;
pub mod tables;
pub mod walsh;

use crate::error::InputError;
use crate::spec::Experiment;
use anyhow::Result;
use plot::Look;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;
use summary::Stats;
use tables::{
    read_each, step_keys, write_table, ClaimRow, CurveRow, Describe, Layout, PairRow, Record, SummaryRow, TrialRow,
};

/// The centre of the per-trial values that the α and sweep figures draw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Centre {
    /// The interquartile mean: robust to the heavy tails of l_mean and est_err.
    #[default]
    Iqm,
    /// The mean, which a few runaway trials can dominate.
    Mean,
}

impl Centre {
    /// The other centre, whose winner the page names where it differs.
    pub fn other(self) -> Centre {
        match self {
            Centre::Iqm => Centre::Mean,
            Centre::Mean => Centre::Iqm,
        }
    }

    /// The centre of a column and its bootstrap interval.
    pub fn of(self, d: &Describe) -> (Option<f64>, Option<f64>, Option<f64>) {
        match self {
            Centre::Iqm => (d.iqm, d.iqm_ci_low, d.iqm_ci_high),
            Centre::Mean => (d.mean, d.ci_low, d.ci_high),
        }
    }

    /// "IQM" or "mean".
    pub fn short(self) -> &'static str {
        match self {
            Centre::Iqm => "IQM",
            Centre::Mean => "mean",
        }
    }

    /// What the centre is, for a caption.
    pub fn words(self) -> &'static str {
        match self {
            Centre::Iqm => {
                "the interquartile mean (the mean of the middle half of the trials, robust to the few that run away)"
            }
            Centre::Mean => {
                "the mean (which a few runaway trials can dominate; --centre iqm draws the interquartile mean)"
            }
        }
    }

    /// The figures' note on the bands.
    pub fn note(self, resamples: usize) -> String {
        match resamples {
            0 => "No bands: made with --bootstrap 0.".into(),
            _ => format!("Bands: paired 95 % bootstrap interval of the {}.", self.short()),
        }
    }
}

/// How the statistics and figures are made; the manifest records them, so that `report DIR`
/// rebuilds what the run made unless told otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ReportOptions {
    /// Bootstrap resamples of the intervals (0: none).
    pub bootstrap: usize,
    pub centre: Centre,
    /// Figures sized for a screen or for a paper.
    pub look: Look,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions { bootstrap: summary::DEFAULT_BOOTSTRAP, centre: Centre::default(), look: Look::default() }
    }
}

impl ReportOptions {
    /// Refuses intervals over more trials than the bootstrap counts, before anything is run
    /// or written (the counts would not fit).
    pub fn check_trials(&self, trials: u64) -> Result<(), InputError> {
        let most = summary::MAX_BOOTSTRAP_TRIALS;
        if self.bootstrap > 0 && trials > most {
            return Err(InputError::new(format!(
                "--bootstrap {} needs trials ≤ {most}, got trials = {trials}: use --bootstrap 0 (no intervals) or fewer trials",
                self.bootstrap
            )));
        }
        Ok(())
    }

    /// The defaults, with the figures the experiment file's `[report]` asks for.
    pub fn of(exp: &Experiment) -> ReportOptions {
        ReportOptions { look: exp.report.figures.unwrap_or_default(), ..ReportOptions::default() }
    }
}

/// What a command line asks of the report, each choice overriding the folder's or file's own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReportChoices {
    pub bootstrap: Option<usize>,
    pub centre: Option<Centre>,
    pub look: Option<Look>,
}

impl ReportChoices {
    pub fn over(self, base: ReportOptions) -> ReportOptions {
        ReportOptions {
            bootstrap: self.bootstrap.unwrap_or(base.bootstrap),
            centre: self.centre.unwrap_or(base.centre),
            look: self.look.unwrap_or(base.look),
        }
    }
}

/// A file of a result folder, by name, with its bytes.
pub struct OutFile {
    pub name: String,
    pub bytes: Vec<u8>,
}

impl OutFile {
    fn table<'a, T: Record + 'a>(sweep: &[String], rows: impl IntoIterator<Item = &'a T>) -> Result<OutFile> {
        let mut bytes = Vec::new();
        write_table(&mut bytes, sweep, rows)?;
        Ok(OutFile { name: T::FILE.into(), bytes })
    }
}

/// The statistics (`summary.csv`, `pairs.csv`, `claims.csv`), the figures and `report.html` of the result
/// folder `dir`, from its `trials.csv` (which holds the trials `trials`) and `curves.csv`.
/// `say` hears each stage as it begins, for the progress a user sees.
pub fn build(
    dir: &Path,
    exp: &Experiment,
    layout: &Layout,
    trials: Range<u64>,
    opts: ReportOptions,
    say: &dyn Fn(&str),
) -> Result<Vec<OutFile>> {
    opts.check_trials(trials.end - trials.start)?;
    say(&format!("statistics of {} cells, {} bootstrap resamples", layout.cells.len(), opts.bootstrap));
    // The curves are read while the statistics are computed: neither needs the other.
    let (stats, curves) = rayon::join(
        || summary::stats(&dir.join(TrialRow::FILE), exp, layout, trials, opts.bootstrap),
        || drawn_curves(dir, exp, layout),
    );
    let (stats, curves): (Stats, Vec<CurveRow>) = (stats?, curves?);
    let claims = claims::claims(exp, layout, &stats, cost::read(dir)?.as_deref());
    let claim_rows: Vec<&ClaimRow> = claims.iter().flat_map(|c| &c.rows).collect();
    let mut files = vec![
        OutFile::table::<SummaryRow>(&layout.sweep, &stats.summary)?,
        OutFile::table::<PairRow>(&layout.sweep, &stats.pairs)?,
        OutFile::table::<ClaimRow>(&layout.sweep, claim_rows)?,
    ];
    let figures = figures::figures(exp, layout, &curves, &stats, opts.centre);
    let stems: Vec<&str> = figures.iter().map(|f| f.stem.as_str()).collect();
    say(&format!("{} figures: {}", figures.len(), stems.join(", ")));
    files.extend(figure_files(&figures, opts.look)?);
    files.push(OutFile {
        name: "report.html".into(),
        bytes: page::page(exp, &stats, &claims, &figures, opts.centre).into_bytes(),
    });
    files.push(OutFile { name: latex::CLAIMS_TEX.into(), bytes: latex::claims_tex(exp, &claims).into_bytes() });
    files.push(OutFile {
        name: latex::SUMMARY_TEX.into(),
        bytes: latex::summary_tex(exp, &stats, opts.centre).into_bytes(),
    });
    Ok(files)
}

/// The rows of `curves.csv` that the figures draw; every row is read and checked.
fn drawn_curves(dir: &Path, exp: &Experiment, layout: &Layout) -> Result<Vec<CurveRow>> {
    let drawn = figures::drawn_groups(exp, layout);
    let mut curves = Vec::new();
    read_each(&dir.join(CurveRow::FILE), &layout.sweep, step_keys(&layout.cells, &layout.steps), |r: CurveRow| {
        if drawn.iter().any(|g| g.alpha == r.cell.alpha && g.sweep == r.cell.sweep) {
            curves.push(r);
        }
        Ok(())
    })?;
    Ok(curves)
}

/// Each figure as SVG, PNG and PDF.
pub fn figure_files(figures: &[figures::Named], look: Look) -> Result<Vec<OutFile>> {
    // Figures in parallel (and each one's PNG beside its PDF), collected in order.
    let each = figures.par_iter().map(|f| {
        let svg = f.figure.svg(look);
        let (png, pdf) = render::copies(&svg, look)?;
        Ok([
            OutFile { name: format!("{}.png", f.stem), bytes: png },
            OutFile { name: format!("{}.pdf", f.stem), bytes: pdf },
            OutFile { name: format!("{}.svg", f.stem), bytes: svg.into_bytes() },
        ])
    });
    Ok(each.collect::<Result<Vec<_>>>()?.into_iter().flatten().collect())
}
