//! From a run's tables to what a researcher reads: the typed tables (the only CSV reader and
//! writer), the aggregates behind `curves.csv`, the statistics, the claims, the figures and
//! the page. Nothing here writes to disk: `build` returns the files, the run layer writes them.

pub mod claims;
pub mod curves;
pub mod figures;
pub mod page;
pub mod plot;
pub mod render;
pub mod stats;
pub mod summary;
pub mod tables;

use crate::spec::Experiment;
use anyhow::Result;
use std::ops::Range;
use std::path::Path;
use summary::Stats;
use tables::{read_all, step_keys, write_table, ClaimRow, CurveRow, Layout, PairRow, Record, SummaryRow, TrialRow};

/// The centre of the per-trial values that the α and sweep figures draw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Centre {
    /// The interquartile mean: robust to the heavy tails of l_mean and est_err.
    #[default]
    Iqm,
    /// The mean, which a few runaway trials can dominate.
    Mean,
}

/// How the statistics and figures are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReportOptions {
    /// Bootstrap resamples of the intervals (0: none).
    pub bootstrap: usize,
    pub centre: Centre,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions { bootstrap: summary::DEFAULT_BOOTSTRAP, centre: Centre::default() }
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
pub fn build(dir: &Path, exp: &Experiment, trials: Range<u64>, opts: ReportOptions) -> Result<Vec<OutFile>> {
    let layout = Layout::of(exp);
    let stats: Stats = summary::stats(&dir.join(TrialRow::FILE), exp, trials, opts.bootstrap)?;
    let curves: Vec<CurveRow> =
        read_all(&dir.join(CurveRow::FILE), &layout.sweep, step_keys(&layout.cells, &layout.steps))?;
    let claims = claims::claims(exp, &stats);
    let claim_rows: Vec<&ClaimRow> = claims.iter().flat_map(|c| &c.rows).collect();
    let mut files = vec![
        OutFile::table::<SummaryRow>(&layout.sweep, &stats.summary)?,
        OutFile::table::<PairRow>(&layout.sweep, &stats.pairs)?,
        OutFile::table::<ClaimRow>(&layout.sweep, claim_rows)?,
    ];
    let figures = figures::figures(exp, &curves, &stats, opts.centre);
    files.extend(figure_files(&figures)?);
    files.push(OutFile { name: "report.html".into(), bytes: page::page(exp, &stats, &claims, &figures).into_bytes() });
    Ok(files)
}

/// Each figure as SVG, PNG and PDF.
pub fn figure_files(figures: &[figures::Named]) -> Result<Vec<OutFile>> {
    let mut files = Vec::new();
    for f in figures {
        let svg = f.figure.svg();
        files.push(OutFile { name: format!("{}.png", f.stem), bytes: render::png(&svg)? });
        files.push(OutFile { name: format!("{}.pdf", f.stem), bytes: render::pdf(&svg)? });
        files.push(OutFile { name: format!("{}.svg", f.stem), bytes: svg.into_bytes() });
    }
    Ok(files)
}
