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
use tables::{read_all, step_keys, write_table, CurveRow, Layout, PairRow, Record, SummaryRow, TrialRow};

/// A file of a result folder, by name, with its bytes.
pub struct OutFile {
    pub name: String,
    pub bytes: Vec<u8>,
}

impl OutFile {
    fn table<T: Record>(sweep: &[String], rows: &[T]) -> Result<OutFile> {
        let mut bytes = Vec::new();
        write_table(&mut bytes, sweep, rows)?;
        Ok(OutFile { name: T::FILE.into(), bytes })
    }
}

/// The statistics (`summary.csv`, `pairs.csv`), the figures and `report.html` of the result
/// folder `dir`, from its `trials.csv` (which holds the trials `trials`) and `curves.csv`.
pub fn build(dir: &Path, exp: &Experiment, trials: Range<u64>, bootstrap: usize) -> Result<Vec<OutFile>> {
    let layout = Layout::of(exp);
    let stats: Stats = summary::stats(&dir.join(TrialRow::FILE), exp, trials, bootstrap)?;
    let curves: Vec<CurveRow> =
        read_all(&dir.join(CurveRow::FILE), &layout.sweep, step_keys(&layout.cells, &layout.steps))?;
    let mut files = vec![
        OutFile::table::<SummaryRow>(&layout.sweep, &stats.summary)?,
        OutFile::table::<PairRow>(&layout.sweep, &stats.pairs)?,
    ];
    let figures = figures::figures(exp, &curves, &stats);
    files.extend(figure_files(&figures)?);
    files
        .push(OutFile { name: "report.html".into(), bytes: page::page(exp, &stats, &figures, bootstrap).into_bytes() });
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
