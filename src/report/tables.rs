//! The result tables as typed records: the only code that reads or writes `trials.csv`,
//! `curves.csv`, `summary.csv`, `pairs.csv` and `trace` files. Columns are found by header
//! name; every row's key is checked against the sequence the experiment implies, so a row that
//! is missing, repeated or out of place is an error naming the file and line, and a malformed
//! field one naming the file, line and column.

use crate::error::InputError;
use crate::model::outcome::{CellRun, TrialSummary};
use crate::model::plan::Cell;
use crate::model::plan::Plan;
use crate::model::real::{fmt_num, Real};
use crate::model::scheme::Scheme;
use crate::spec::sweep::SweepValue;
use crate::spec::Experiment;
use anyhow::Result;
use std::fmt;
use std::io::Write;
use std::path::Path;

/// An optional number: an empty field for None.
pub fn fmt_opt(x: Option<f64>) -> String {
    x.map(fmt_num).unwrap_or_default()
}

fn fmt_opt_int<T: ToString>(x: Option<T>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// One row of a table, its fields found by column name.
pub struct Row<'a> {
    file: &'a str,
    line: u64,
    fields: &'a csv::StringRecord,
    /// Every column of the record (the sweep columns included) and its place in the file.
    columns: &'a [(String, usize)],
    /// The swept keys' columns, in order.
    sweep: &'a [String],
}

impl Row<'_> {
    fn field(&self, column: &str) -> &str {
        let k = self.columns.iter().position(|(c, _)| c == column).expect("a column of the record");
        self.fields.get(self.columns[k].1).unwrap_or("")
    }

    /// The swept values of the row's cell, by column name: numbers, or names.
    pub fn sweep(&self) -> Vec<(String, SweepValue)> {
        let value = |v: &str| v.parse::<f64>().map_or_else(|_| SweepValue::Text(v.to_string()), SweepValue::Num);
        self.sweep.iter().map(|c| (c.clone(), value(self.field(c)))).collect()
    }

    fn bad(&self, column: &str, value: &str, what: &str) -> anyhow::Error {
        InputError::new(format!("{}, line {}, column {column}: \"{value}\" is not {what}", self.file, self.line)).into()
    }

    /// A finite number.
    pub fn num(&self, column: &'static str) -> Result<f64> {
        let v = self.field(column);
        v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| self.bad(column, v, "a finite number"))
    }

    /// A finite number in the precision `R`.
    pub fn real<R: Real>(&self, column: &'static str) -> Result<R> {
        let v = self.field(column);
        v.parse::<R>().ok().filter(|x| x.is_finite()).ok_or_else(|| self.bad(column, v, "a finite number"))
    }

    /// A finite number, or an empty field.
    pub fn opt_num(&self, column: &'static str) -> Result<Option<f64>> {
        if self.field(column).is_empty() {
            Ok(None)
        } else {
            self.num(column).map(Some)
        }
    }

    /// A whole number ≥ 0.
    pub fn int<T: std::str::FromStr>(&self, column: &'static str) -> Result<T> {
        let v = self.field(column);
        v.parse().map_err(|_| self.bad(column, v, "a whole number ≥ 0"))
    }

    pub fn opt_int<T: std::str::FromStr>(&self, column: &'static str) -> Result<Option<T>> {
        if self.field(column).is_empty() {
            Ok(None)
        } else {
            self.int(column).map(Some)
        }
    }

    /// `true` or `false`.
    pub fn flag(&self, column: &'static str) -> Result<bool> {
        match self.field(column) {
            "true" => Ok(true),
            "false" => Ok(false),
            v => Err(self.bad(column, v, "true or false")),
        }
    }

    pub fn scheme(&self, column: &'static str) -> Result<Scheme> {
        let v = self.field(column);
        v.parse().map_err(|_| self.bad(column, v, &format!("a scheme ({})", Scheme::names())))
    }
}

/// A record of one of the tables.
pub trait Record: Sized {
    /// The file name (for messages and the result folder).
    const FILE: &'static str;
    /// The columns of an experiment without a sweep; a sweep's columns go before `alpha`.
    const COLUMNS: &'static [&'static str];
    /// What identifies a row; the tables hold their rows in a known order of keys.
    type Key: PartialEq + fmt::Display;
    fn key(&self) -> Self::Key;
    fn from_row(row: &Row) -> Result<Self>;
    /// The fields in column order, sweep values included.
    fn fields(&self) -> Vec<String>;
}

/// The columns of `T`'s table for an experiment sweeping the keys `sweep` (their columns).
pub fn columns<T: Record>(sweep: &[String]) -> Vec<String> {
    let mut v = Vec::with_capacity(T::COLUMNS.len() + sweep.len());
    for c in T::COLUMNS {
        if *c == "alpha" {
            v.extend(sweep.iter().cloned());
        }
        v.push(c.to_string());
    }
    v
}

/// Writes the header line of `T`'s table.
pub fn write_header<T: Record, W: Write + ?Sized>(out: &mut W, sweep: &[String]) -> Result<()> {
    let mut csv = csv::Writer::from_writer(out);
    csv.write_record(columns::<T>(sweep))?;
    csv.flush()?;
    Ok(())
}

/// Writes rows (no header), formatted whole and handed to `out` in one piece; refuses a row
/// with a number that is not finite.
pub fn write_rows<'a, T: Record + 'a, W: Write + ?Sized>(
    out: &mut W,
    rows: impl IntoIterator<Item = &'a T>,
) -> Result<()> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    for r in rows {
        let fields = r.fields();
        if let Some(k) = fields.iter().position(|f| matches!(f.as_str(), "inf" | "-inf" | "NaN")) {
            anyhow::bail!("refusing to write {} to {}: {}, field {}", fields[k], T::FILE, r.key(), k + 1);
        }
        csv.write_record(fields)?;
    }
    let bytes = csv.into_inner().map_err(|e| anyhow::anyhow!("cannot format {} rows: {}", T::FILE, e.error()))?;
    out.write_all(&bytes)?;
    Ok(())
}

/// A whole table: header and rows.
pub fn write_table<'a, T: Record + 'a, W: Write + ?Sized>(
    out: &mut W,
    sweep: &[String],
    rows: impl IntoIterator<Item = &'a T>,
) -> Result<()> {
    write_header::<T, W>(out, sweep)?;
    write_rows(out, rows)
}

/// Reads the table at `path`, checking that its rows carry exactly the keys of `expected`, in
/// order, and calling `each` on every record.
pub fn read_each<T: Record>(
    path: &Path,
    sweep: &[String],
    expected: impl IntoIterator<Item = T::Key>,
    mut each: impl FnMut(T) -> Result<()>,
) -> Result<()> {
    let file = path.display().to_string();
    let mut r = csv::ReaderBuilder::new().flexible(true).from_reader(std::io::BufReader::new(crate::read::open(path)?));
    let head = r.headers().map_err(|e| InputError::new(format!("{file}: {e}")))?.clone();
    let columns: Vec<(String, usize)> = columns::<T>(sweep)
        .into_iter()
        .map(|c| {
            let at = head.iter().position(|h| h == c).ok_or_else(|| {
                InputError::new(format!(
                    "{file}: no column {c} (the header is {})",
                    head.iter().collect::<Vec<_>>().join(",")
                ))
            })?;
            Ok((c, at))
        })
        .collect::<Result<_, InputError>>()?;
    let mut expected = expected.into_iter();
    let mut fields = csv::StringRecord::new();
    let (mut line, mut previous): (u64, Option<T::Key>) = (1, None);
    loop {
        let more =
            r.read_record(&mut fields).map_err(|e| InputError::new(format!("{file}, line {}: {e}", line + 1)))?;
        if !more {
            break;
        }
        line = fields.position().map_or(line + 1, |p| p.line());
        let row = Row { file: &file, line, fields: &fields, columns: &columns, sweep };
        let record = T::from_row(&row)?;
        let key = record.key();
        match expected.next() {
            Some(want) if want == key => {}
            Some(want) => {
                let what = if previous.as_ref() == Some(&key) {
                    "a repeated row".to_string()
                } else {
                    format!("expected {want}")
                };
                return Err(InputError::new(format!("{file}, line {line}: {key} is {what}: the table does not match its experiment (rows missing, repeated or out of order)")).into());
            }
            None => {
                return Err(InputError::new(format!(
                    "{file}, line {line}: {key} is past the end of the experiment's rows"
                ))
                .into())
            }
        }
        each(record)?;
        previous = Some(key);
    }
    if let Some(want) = expected.next() {
        return Err(InputError::new(format!(
            "{file} ends at line {line} before {want}: rows are missing (a cut file?)"
        ))
        .into());
    }
    Ok(())
}

/// All records of the table at `path` (see `read_each`).
pub fn read_all<T: Record>(
    path: &Path,
    sweep: &[String],
    expected: impl IntoIterator<Item = T::Key>,
) -> Result<Vec<T>> {
    let mut v = Vec::new();
    read_each(path, sweep, expected, |r| {
        v.push(r);
        Ok(())
    })?;
    Ok(v)
}

/// A cell's label in the tables: its swept values (by column), α (the shortest f64 text, whose
/// bits round-trip) and the scheme.
#[derive(Clone, Debug, PartialEq)]
pub struct CellKey {
    pub sweep: Vec<(String, SweepValue)>,
    pub alpha: f64,
    pub scheme: Scheme,
}

impl CellKey {
    /// The key of a cell that sweeps nothing.
    pub fn of(cell: &Cell) -> CellKey {
        CellKey { sweep: Vec::new(), alpha: cell.alpha, scheme: cell.scheme }
    }

    /// Read from the row (`scheme` names the scheme's column).
    fn from_row(r: &Row, scheme: &'static str) -> Result<CellKey> {
        Ok(CellKey { sweep: r.sweep(), alpha: r.num("alpha")?, scheme: r.scheme(scheme)? })
    }

    /// Its sweep values, α and the scheme, as fields.
    fn fields(&self) -> Vec<String> {
        let mut f: Vec<String> = self.sweep.iter().map(|(_, v)| v.to_string()).collect();
        f.push(fmt_num(self.alpha));
        f.push(self.scheme.to_string());
        f
    }
}

impl fmt::Display for CellKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, scheme {}", GroupKey::of(self), self.scheme)
    }
}

/// `trials.csv`: one row per trial and cell (README.md, "What the outputs mean").
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    pub trial: u64,
    pub cell: CellKey,
    pub summary: TrialSummary,
}

impl TrialRow {
    /// The row of one trial's run of the cell `cell`; a converged swarm stays below
    /// `converged_below`.
    pub fn new(trial: u64, cell: &CellKey, run: &CellRun, converged_below: f64) -> TrialRow {
        TrialRow { trial, cell: cell.clone(), summary: run.summary(converged_below) }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrialKey {
    pub trial: u64,
    pub cell: CellKey,
}

impl fmt::Display for TrialKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "trial {}, {}", self.trial, self.cell)
    }
}

/// The keys of a trials table: trial-major, cells in plan order.
pub fn trial_keys(trials: std::ops::Range<u64>, cells: &[CellKey]) -> impl Iterator<Item = TrialKey> + '_ {
    trials.flat_map(move |trial| cells.iter().map(move |cell| TrialKey { trial, cell: cell.clone() }))
}

impl Record for TrialRow {
    const FILE: &'static str = "trials.csv";
    const COLUMNS: &'static [&'static str] = &[
        "trial",
        "alpha",
        "scheme",
        "l_mean",
        "l_final",
        "est_err_mean",
        "form_err_final",
        "converge_step",
        "lost_fraction",
        "diverge_step",
    ];
    type Key = TrialKey;
    fn key(&self) -> TrialKey {
        TrialKey { trial: self.trial, cell: self.cell.clone() }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(TrialRow {
            trial: r.int("trial")?,
            cell: CellKey::from_row(r, "scheme")?,
            summary: TrialSummary {
                l_mean: r.num("l_mean")?,
                l_final: r.num("l_final")?,
                est_err_mean: r.opt_num("est_err_mean")?,
                form_err_final: r.num("form_err_final")?,
                converge_step: r.opt_int("converge_step")?,
                lost_fraction: r.opt_num("lost_fraction")?,
                diverge_step: r.opt_int("diverge_step")?,
            },
        })
    }
    fn fields(&self) -> Vec<String> {
        let s = &self.summary;
        let mut f = vec![self.trial.to_string()];
        f.extend(self.cell.fields());
        f.extend([
            fmt_num(s.l_mean),
            fmt_num(s.l_final),
            fmt_opt(s.est_err_mean),
            fmt_num(s.form_err_final),
            fmt_opt_int(s.converge_step),
            fmt_opt(s.lost_fraction),
            fmt_opt_int(s.diverge_step),
        ]);
        f
    }
}

/// `curves.csv`: one row per cell and step.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveRow {
    pub cell: CellKey,
    pub step: usize,
    pub trials: u64,
    pub l_mean: Option<f64>,
    pub l_sd: Option<f64>,
    pub l_sem: Option<f64>,
    pub est_err_mean: Option<f64>,
    pub form_err_mean: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StepKey {
    pub cell: CellKey,
    pub step: usize,
}

impl fmt::Display for StepKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, step {}", self.cell, self.step)
    }
}

/// The keys of a curves table: cells in plan order, each with its steps 0..=S.
pub fn step_keys<'a>(cells: &'a [CellKey], steps: &'a [usize]) -> impl Iterator<Item = StepKey> + 'a {
    cells.iter().zip(steps).flat_map(move |(cell, &s)| (0..=s).map(move |step| StepKey { cell: cell.clone(), step }))
}

impl Record for CurveRow {
    const FILE: &'static str = "curves.csv";
    const COLUMNS: &'static [&'static str] =
        &["alpha", "scheme", "step", "trials", "l_mean", "l_sd", "l_sem", "est_err_mean", "form_err_mean"];
    type Key = StepKey;
    fn key(&self) -> StepKey {
        StepKey { cell: self.cell.clone(), step: self.step }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(CurveRow {
            cell: CellKey::from_row(r, "scheme")?,
            step: r.int("step")?,
            trials: r.int("trials")?,
            l_mean: r.opt_num("l_mean")?,
            l_sd: r.opt_num("l_sd")?,
            l_sem: r.opt_num("l_sem")?,
            est_err_mean: r.opt_num("est_err_mean")?,
            form_err_mean: r.opt_num("form_err_mean")?,
        })
    }
    fn fields(&self) -> Vec<String> {
        let mut f = self.cell.fields();
        f.extend([
            self.step.to_string(),
            self.trials.to_string(),
            fmt_opt(self.l_mean),
            fmt_opt(self.l_sd),
            fmt_opt(self.l_sem),
            fmt_opt(self.est_err_mean),
            fmt_opt(self.form_err_mean),
        ]);
        f
    }
}

/// Mean, sd, median, IQM and the bootstrap intervals of the mean and the IQM of one per-trial
/// column.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Describe {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub median: Option<f64>,
    pub iqm: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
    pub iqm_ci_low: Option<f64>,
    pub iqm_ci_high: Option<f64>,
}

/// The columns of a `Describe` of the column `c`.
macro_rules! describe_columns {
    ($c:literal) => {
        [
            concat!($c, "_mean"),
            concat!($c, "_sd"),
            concat!($c, "_median"),
            concat!($c, "_iqm"),
            concat!($c, "_ci_low"),
            concat!($c, "_ci_high"),
            concat!($c, "_iqm_ci_low"),
            concat!($c, "_iqm_ci_high"),
        ]
    };
}

impl Describe {
    fn fields(&self) -> [String; 8] {
        [self.mean, self.sd, self.median, self.iqm, self.ci_low, self.ci_high, self.iqm_ci_low, self.iqm_ci_high]
            .map(fmt_opt)
    }

    fn from_row(r: &Row, c: [&'static str; 8]) -> Result<Describe> {
        Ok(Describe {
            mean: r.opt_num(c[0])?,
            sd: r.opt_num(c[1])?,
            median: r.opt_num(c[2])?,
            iqm: r.opt_num(c[3])?,
            ci_low: r.opt_num(c[4])?,
            ci_high: r.opt_num(c[5])?,
            iqm_ci_low: r.opt_num(c[6])?,
            iqm_ci_high: r.opt_num(c[7])?,
        })
    }
}

/// `summary.csv`: one row per cell.
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryRow {
    pub cell: CellKey,
    pub trials: u64,
    pub l_mean: Describe,
    pub l_final: Describe,
    /// The per-trial estimation error over the trials that lost a packet.
    pub est_err: Describe,
    /// Convergence as a time to event, watched until the horizon (S + 1)·dt (MODEL.md §5):
    /// the fraction converged by S with its Wilson interval, the restricted mean time
    /// E[min(T, horizon)] with its bootstrap interval, and the Kaplan–Meier median (None: not
    /// reached, fewer than half converged).
    pub converged: Proportion,
    pub horizon: f64,
    pub rmst: Option<f64>,
    pub rmst_ci_low: Option<f64>,
    pub rmst_ci_high: Option<f64>,
    pub km_median: Option<f64>,
    /// Trials whose cell diverged at L_div = `diverge_limit` d_u (MODEL.md §6), with their
    /// fraction's Wilson interval; the statistics above hold them, frozen.
    pub diverge_limit: f64,
    pub diverged_trials: u64,
    pub diverged: Proportion,
    pub rank: usize,
}

/// A fraction of the trials and its 95 % Wilson interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Proportion {
    pub fraction: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
}

impl Proportion {
    /// `k` of `n` trials.
    pub fn of(k: u64, n: u64) -> Proportion {
        let ci = crate::report::inference::wilson(k, n);
        Proportion { fraction: (n > 0).then(|| k as f64 / n as f64), ci_low: ci.map(|c| c.0), ci_high: ci.map(|c| c.1) }
    }

    fn fields(&self) -> [String; 3] {
        [self.fraction, self.ci_low, self.ci_high].map(fmt_opt)
    }

    fn from_row(r: &Row, c: [&'static str; 3]) -> Result<Proportion> {
        Ok(Proportion { fraction: r.opt_num(c[0])?, ci_low: r.opt_num(c[1])?, ci_high: r.opt_num(c[2])? })
    }
}

const L_MEAN: [&str; 8] = describe_columns!("l_mean");
const L_FINAL: [&str; 8] = describe_columns!("l_final");
const EST_ERR: [&str; 8] = describe_columns!("est_err");
const CONVERGED: [&str; 3] = ["converged_fraction", "converged_ci_low", "converged_ci_high"];
const DIVERGED: [&str; 3] = ["diverged_fraction", "diverged_ci_low", "diverged_ci_high"];
/// summary.csv's columns: the cell, then each described quantity's eight, then the rest.
const SUMMARY_COLUMNS: [&str; 41] = join(&[
    &["alpha", "scheme", "trials"],
    &L_MEAN,
    &L_FINAL,
    &EST_ERR,
    &CONVERGED,
    &["converge_horizon", "converge_rmst", "converge_rmst_ci_low", "converge_rmst_ci_high", "converge_km_median"],
    &["diverge_limit", "diverged_trials"],
    &DIVERGED,
    &["rank"],
]);

/// The lists one after the other (N their total length: a wrong N fails the build).
const fn join<const N: usize>(parts: &[&[&'static str]]) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut p, mut k) = (0, 0);
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[k] = parts[p][i];
            (i, k) = (i + 1, k + 1);
        }
        p += 1;
    }
    assert!(k == N, "the lists are not N names long");
    out
}

impl Record for SummaryRow {
    const FILE: &'static str = "summary.csv";
    const COLUMNS: &'static [&'static str] = &SUMMARY_COLUMNS;
    type Key = CellKey;
    fn key(&self) -> CellKey {
        self.cell.clone()
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(SummaryRow {
            cell: CellKey::from_row(r, "scheme")?,
            trials: r.int("trials")?,
            l_mean: Describe::from_row(r, L_MEAN)?,
            l_final: Describe::from_row(r, L_FINAL)?,
            est_err: Describe::from_row(r, EST_ERR)?,
            converged: Proportion::from_row(r, CONVERGED)?,
            horizon: r.num("converge_horizon")?,
            rmst: r.opt_num("converge_rmst")?,
            rmst_ci_low: r.opt_num("converge_rmst_ci_low")?,
            rmst_ci_high: r.opt_num("converge_rmst_ci_high")?,
            km_median: r.opt_num("converge_km_median")?,
            diverge_limit: r.num("diverge_limit")?,
            diverged_trials: r.int("diverged_trials")?,
            diverged: Proportion::from_row(r, DIVERGED)?,
            rank: r.int("rank")?,
        })
    }
    fn fields(&self) -> Vec<String> {
        let mut f = self.cell.fields();
        f.push(self.trials.to_string());
        f.extend(self.l_mean.fields());
        f.extend(self.l_final.fields());
        f.extend(self.est_err.fields());
        f.extend(self.converged.fields());
        f.extend([fmt_num(self.horizon), fmt_opt(self.rmst), fmt_opt(self.rmst_ci_low), fmt_opt(self.rmst_ci_high)]);
        f.extend([fmt_opt(self.km_median), fmt_num(self.diverge_limit), self.diverged_trials.to_string()]);
        f.extend(self.diverged.fields());
        f.push(self.rank.to_string());
        f
    }
}

/// A group of cells compared with each other: one point and one α.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupKey {
    pub sweep: Vec<(String, SweepValue)>,
    pub alpha: f64,
}

impl GroupKey {
    pub fn of(cell: &CellKey) -> GroupKey {
        GroupKey { sweep: cell.sweep.clone(), alpha: cell.alpha }
    }

    /// The sweep values in words: "dt 0.05, " (nothing without a sweep).
    pub fn point(&self) -> String {
        self.sweep.iter().map(|(k, v)| format!("{k} {v}, ")).collect()
    }

    /// For a reader: "dt 0.05, α = 0.2".
    pub fn words(&self) -> String {
        format!("{}α = {}", self.point(), fmt_num(self.alpha))
    }
}

impl fmt::Display for GroupKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}alpha {}", self.point(), fmt_num(self.alpha))
    }
}

/// `pairs.csv`: one row per group (point, α) and pair of schemes (A, B), on the per-trial
/// l_mean, d = A − B (negative: A better).
#[derive(Clone, Debug, PartialEq)]
pub struct PairRow {
    pub group: GroupKey,
    pub a: Scheme,
    pub b: Scheme,
    pub trials: u64,
    /// The mean of d (the second estimand) and its 95 % bootstrap interval.
    pub mean_diff: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
    /// The Hodges–Lehmann estimate of d and the interval that inverts the signed-rank test at
    /// the Holm level of this comparison (`hl_confidence`): the effect the verdict reads.
    pub hl: Option<f64>,
    pub hl_ci_low: Option<f64>,
    pub hl_ci_high: Option<f64>,
    pub hl_confidence: Option<f64>,
    pub p_wilcoxon: Option<f64>,
    pub p_holm: Option<f64>,
    /// (W⁺ − W⁻)/(W⁺ + W⁻) of the signed-rank test: its direction.
    pub rank_biserial: Option<f64>,
    /// The paired probability of improvement (stats: `PairStats::p_better`) and its 95 %
    /// bootstrap interval.
    pub p_better: Option<f64>,
    pub p_better_ci_low: Option<f64>,
    pub p_better_ci_high: Option<f64>,
    pub wins: u64,
    pub ties: u64,
    pub losses: u64,
    /// The margin of practical equivalence on l_mean (d_u) and the verdict on "A closer".
    pub margin: f64,
    pub verdict: String,
    /// The mean and the robust centre point different ways (`claims::centres_disagree`).
    pub centres_disagree: bool,
    /// Trials in which A, and B, diverged (at the cells' L_div), and McNemar's p on them.
    pub diverged_a: u64,
    pub diverged_b: u64,
    pub p_mcnemar_diverged: Option<f64>,
}

/// A flag as the tables write it.
fn fmt_bool(b: bool) -> String {
    if b { "true" } else { "false" }.into()
}

#[derive(Clone, Debug, PartialEq)]
pub struct PairKey {
    pub group: GroupKey,
    pub a: Scheme,
    pub b: Scheme,
}

impl fmt::Display for PairKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, schemes {} and {}", self.group, self.a, self.b)
    }
}

/// The keys of a pairs table: per group, every pair (A, B) with A before B in the scheme list.
pub fn pair_keys<'a>(groups: &'a [GroupKey], schemes: &'a [Scheme]) -> impl Iterator<Item = PairKey> + 'a {
    groups.iter().flat_map(move |g| {
        (0..schemes.len()).flat_map(move |i| {
            (i + 1..schemes.len()).map(move |j| PairKey { group: g.clone(), a: schemes[i], b: schemes[j] })
        })
    })
}

impl Record for PairRow {
    const FILE: &'static str = "pairs.csv";
    const COLUMNS: &'static [&'static str] = &[
        "alpha",
        "scheme_a",
        "scheme_b",
        "trials",
        "mean_diff",
        "ci_low",
        "ci_high",
        "hl",
        "hl_ci_low",
        "hl_ci_high",
        "hl_confidence",
        "p_wilcoxon",
        "p_holm",
        "rank_biserial",
        "p_better",
        "p_better_ci_low",
        "p_better_ci_high",
        "wins",
        "ties",
        "losses",
        "margin",
        "verdict",
        "centres_disagree",
        "diverged_a",
        "diverged_b",
        "p_mcnemar_diverged",
    ];
    type Key = PairKey;
    fn key(&self) -> PairKey {
        PairKey { group: self.group.clone(), a: self.a, b: self.b }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(PairRow {
            group: GroupKey { sweep: r.sweep(), alpha: r.num("alpha")? },
            a: r.scheme("scheme_a")?,
            b: r.scheme("scheme_b")?,
            trials: r.int("trials")?,
            mean_diff: r.opt_num("mean_diff")?,
            ci_low: r.opt_num("ci_low")?,
            ci_high: r.opt_num("ci_high")?,
            hl: r.opt_num("hl")?,
            hl_ci_low: r.opt_num("hl_ci_low")?,
            hl_ci_high: r.opt_num("hl_ci_high")?,
            hl_confidence: r.opt_num("hl_confidence")?,
            p_wilcoxon: r.opt_num("p_wilcoxon")?,
            p_holm: r.opt_num("p_holm")?,
            rank_biserial: r.opt_num("rank_biserial")?,
            p_better: r.opt_num("p_better")?,
            p_better_ci_low: r.opt_num("p_better_ci_low")?,
            p_better_ci_high: r.opt_num("p_better_ci_high")?,
            wins: r.int("wins")?,
            ties: r.int("ties")?,
            losses: r.int("losses")?,
            margin: r.num("margin")?,
            verdict: r.field("verdict").to_string(),
            centres_disagree: r.flag("centres_disagree")?,
            diverged_a: r.int("diverged_a")?,
            diverged_b: r.int("diverged_b")?,
            p_mcnemar_diverged: r.opt_num("p_mcnemar_diverged")?,
        })
    }
    fn fields(&self) -> Vec<String> {
        let mut f: Vec<String> = self.group.sweep.iter().map(|(_, v)| v.to_string()).collect();
        f.extend([
            fmt_num(self.group.alpha),
            self.a.to_string(),
            self.b.to_string(),
            self.trials.to_string(),
            fmt_opt(self.mean_diff),
            fmt_opt(self.ci_low),
            fmt_opt(self.ci_high),
            fmt_opt(self.hl),
            fmt_opt(self.hl_ci_low),
            fmt_opt(self.hl_ci_high),
            fmt_opt(self.hl_confidence),
            fmt_opt(self.p_wilcoxon),
            fmt_opt(self.p_holm),
            fmt_opt(self.rank_biserial),
            fmt_opt(self.p_better),
            fmt_opt(self.p_better_ci_low),
            fmt_opt(self.p_better_ci_high),
            self.wins.to_string(),
            self.ties.to_string(),
            self.losses.to_string(),
            fmt_num(self.margin),
            self.verdict.clone(),
            fmt_bool(self.centres_disagree),
            self.diverged_a.to_string(),
            self.diverged_b.to_string(),
            fmt_opt(self.p_mcnemar_diverged),
        ]);
        f
    }
}

/// `claims.csv`: one row per claim of the paper (or comparison of a user scheme), point and
/// comparison (report::claims), with d = A − B on the row's metric.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClaimRow {
    pub claim: String,
    /// The point of the sweep (0 without one; None for a claim no run measures).
    pub point: Option<usize>,
    /// The point's swept values (empty fields where `point` is None).
    pub sweep: Vec<(String, SweepValue)>,
    /// The α of both sides (None where they differ in α, or for a claim no run measures).
    pub alpha: Option<f64>,
    pub metric: String,
    pub a: String,
    pub b: String,
    /// The row's estimate and the interval of its own test at `confidence`, the Holm level at
    /// which the test was judged (report::inference).
    pub estimate: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
    pub confidence: Option<f64>,
    /// The margin of practical equivalence in the metric's unit (None: no equivalence verdict).
    pub margin: Option<f64>,
    /// Half the interval's width: what the run resolved, in the metric's unit.
    pub half_width: Option<f64>,
    /// For an undecided row, the trials that would decide it at the observed spread
    /// (`report::claims::trials_to_decide`, an estimate); None elsewhere.
    pub trials_to_decide: Option<u64>,
    /// The mean of d (the second estimand) and its 95 % paired bootstrap interval.
    pub mean_diff: Option<f64>,
    pub mean_ci_low: Option<f64>,
    pub mean_ci_high: Option<f64>,
    /// The paired probability that A is better, and its 95 % bootstrap interval.
    pub p_better: Option<f64>,
    pub p_better_ci_low: Option<f64>,
    pub p_better_ci_high: Option<f64>,
    pub p: Option<f64>,
    pub holm_p: Option<f64>,
    /// The Holm family: its words and its size.
    pub family: String,
    pub family_size: usize,
    /// Trials in which A or B diverged (frozen, MODEL.md §6), and the verdict with them left
    /// out (empty where none was).
    pub frozen: u64,
    pub verdict_without_frozen: String,
    pub centres_disagree: bool,
    pub verdict: String,
}

impl Record for ClaimRow {
    const FILE: &'static str = "claims.csv";
    const COLUMNS: &'static [&'static str] = &[
        "claim",
        "point",
        "alpha",
        "metric",
        "a",
        "b",
        "estimate",
        "ci_low",
        "ci_high",
        "confidence",
        "margin",
        "half_width",
        "trials_to_decide",
        "mean_diff",
        "mean_ci_low",
        "mean_ci_high",
        "p_better",
        "p_better_ci_low",
        "p_better_ci_high",
        "p",
        "holm_p",
        "family",
        "family_size",
        "frozen",
        "verdict_without_frozen",
        "centres_disagree",
        "verdict",
    ];
    type Key = String;
    fn key(&self) -> String {
        format!("{}: {} against {} on {}", self.claim, self.a, self.b, self.metric)
    }
    fn from_row(r: &Row) -> Result<Self> {
        let text = |c: &str| r.field(c).to_string();
        Ok(ClaimRow {
            claim: text("claim"),
            point: r.opt_int("point")?,
            sweep: r.sweep(),
            alpha: r.opt_num("alpha")?,
            metric: text("metric"),
            a: text("a"),
            b: text("b"),
            estimate: r.opt_num("estimate")?,
            ci_low: r.opt_num("ci_low")?,
            ci_high: r.opt_num("ci_high")?,
            confidence: r.opt_num("confidence")?,
            margin: r.opt_num("margin")?,
            half_width: r.opt_num("half_width")?,
            trials_to_decide: r.opt_int("trials_to_decide")?,
            mean_diff: r.opt_num("mean_diff")?,
            mean_ci_low: r.opt_num("mean_ci_low")?,
            mean_ci_high: r.opt_num("mean_ci_high")?,
            p_better: r.opt_num("p_better")?,
            p_better_ci_low: r.opt_num("p_better_ci_low")?,
            p_better_ci_high: r.opt_num("p_better_ci_high")?,
            p: r.opt_num("p")?,
            holm_p: r.opt_num("holm_p")?,
            family: text("family"),
            family_size: r.int("family_size")?,
            frozen: r.int("frozen")?,
            verdict_without_frozen: text("verdict_without_frozen"),
            centres_disagree: r.flag("centres_disagree")?,
            verdict: text("verdict"),
        })
    }
    fn fields(&self) -> Vec<String> {
        let mut f = vec![self.claim.clone(), fmt_opt_int(self.point)];
        f.extend(self.sweep.iter().map(|(_, v)| v.to_string()));
        f.extend([fmt_opt(self.alpha), self.metric.clone(), self.a.clone(), self.b.clone()]);
        f.extend(
            [self.estimate, self.ci_low, self.ci_high, self.confidence, self.margin, self.half_width].map(fmt_opt),
        );
        f.push(fmt_opt_int(self.trials_to_decide));
        f.extend(
            [
                self.mean_diff,
                self.mean_ci_low,
                self.mean_ci_high,
                self.p_better,
                self.p_better_ci_low,
                self.p_better_ci_high,
                self.p,
                self.holm_p,
            ]
            .map(fmt_opt),
        );
        f.extend([self.family.clone(), self.family_size.to_string(), self.frozen.to_string()]);
        f.extend([self.verdict_without_frozen.clone(), fmt_bool(self.centres_disagree), self.verdict.clone()]);
        f
    }
}

/// A `trace` file: one row per step and robot, positions in the run's precision.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceRow<R> {
    pub step: usize,
    pub robot: usize,
    pub ideal: [R; 2],
    pub lossy: [R; 2],
    /// The lossy robot's neighbors at this step (None at the last step or when it stood still).
    pub neighbors: Option<(usize, usize)>,
    /// From the cell's `diverge_step` on (MODEL.md §6): both positions are held at the step
    /// whose values the frozen cell keeps, so their distance is the l_α trials.csv counts.
    pub frozen: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotKey {
    pub step: usize,
    pub robot: usize,
}

impl fmt::Display for RobotKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "step {}, robot {}", self.step, self.robot)
    }
}

/// The keys of a trace: steps 0..=S, robots in order.
pub fn robot_keys(steps: usize, robots: usize) -> impl Iterator<Item = RobotKey> {
    (0..=steps).flat_map(move |step| (0..robots).map(move |robot| RobotKey { step, robot }))
}

impl<R: Real> Record for TraceRow<R> {
    const FILE: &'static str = "trace";
    const COLUMNS: &'static [&'static str] =
        &["step", "robot", "x_ideal", "y_ideal", "x_lossy", "y_lossy", "n1", "n2", "frozen"];
    type Key = RobotKey;
    fn key(&self) -> RobotKey {
        RobotKey { step: self.step, robot: self.robot }
    }
    fn from_row(r: &Row) -> Result<Self> {
        let neighbors = match (r.opt_int("n1")?, r.opt_int("n2")?) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        };
        Ok(TraceRow {
            step: r.int("step")?,
            robot: r.int("robot")?,
            ideal: [r.real("x_ideal")?, r.real("y_ideal")?],
            lossy: [r.real("x_lossy")?, r.real("y_lossy")?],
            neighbors,
            frozen: r.int::<u8>("frozen")? == 1,
        })
    }
    fn fields(&self) -> Vec<String> {
        let (n1, n2) = self.neighbors.map(|(a, b)| (a.to_string(), b.to_string())).unwrap_or_default();
        let [xi, yi] = self.ideal.map(fmt_num);
        let [xl, yl] = self.lossy.map(fmt_num);
        let frozen = u8::from(self.frozen).to_string();
        vec![self.step.to_string(), self.robot.to_string(), xi, yi, xl, yl, n1, n2, frozen]
    }
}

/// What the tables of an experiment hold, in order: the sweep columns, every cell's key and
/// steps, and the groups (point, α) that pairs compare within.
#[derive(Clone, Debug)]
pub struct Layout {
    pub sweep: Vec<String>,
    pub cells: Vec<CellKey>,
    pub steps: Vec<usize>,
    pub groups: Vec<GroupKey>,
    /// Schemes per group and α per point: the shape `group` and `cell` index by.
    schemes: usize,
    alphas: usize,
}

impl Layout {
    /// The layout of an experiment (its plan built for the purpose).
    pub fn of(exp: &Experiment) -> Layout {
        Layout::new(exp, &exp.plan())
    }

    /// The layout of an experiment from a plan of it (any shard's: the cells are the same).
    pub fn new(exp: &Experiment, plan: &Plan) -> Layout {
        let sweep: Vec<String> = exp.sweep.iter().map(|a| a.column().to_string()).collect();
        let cells: Vec<CellKey> = plan
            .cells
            .iter()
            .map(|c| {
                let values = &exp.points[c.point].values;
                CellKey {
                    sweep: sweep.iter().cloned().zip(values.iter().cloned()).collect(),
                    alpha: c.alpha,
                    scheme: c.scheme,
                }
            })
            .collect();
        let steps = plan.cells.iter().map(|c| plan.steps(c)).collect();
        let mut groups: Vec<GroupKey> = Vec::new();
        for c in &cells {
            if groups.last().is_none_or(|g| !(g.sweep == c.sweep && g.alpha == c.alpha)) {
                groups.push(GroupKey::of(c));
            }
        }
        Layout { sweep, cells, steps, groups, schemes: exp.schemes.len(), alphas: exp.alphas.len() }
    }

    /// The index of group (point `point`, α number `alpha`): points outermost, as the plan.
    pub fn group(&self, point: usize, alpha: usize) -> usize {
        point * self.alphas + alpha
    }

    /// The point of group `group`.
    pub fn point_of(&self, group: usize) -> usize {
        group / self.alphas
    }

    /// The index of the cell of scheme number `scheme` in group `group` (and of its column).
    pub fn cell(&self, group: usize, scheme: usize) -> usize {
        group * self.schemes + scheme
    }

    /// The cells of group `group`.
    pub fn cells_of(&self, group: usize) -> std::ops::Range<usize> {
        self.cell(group, 0)..self.cell(group + 1, 0)
    }
}
