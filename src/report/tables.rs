//! The result tables as typed records: the only code that reads or writes `trials.csv`,
//! `curves.csv`, `summary.csv`, `pairs.csv` and `trace` files. Columns are found by header
//! name; every row's key is checked against the sequence the experiment implies, so a row that
//! is missing, repeated or out of place is an error naming the file and line, and a malformed
//! field one naming the file, line and column.

use crate::error::InputError;
use crate::model::outcome::{CellRun, TrialSummary};
use crate::model::plan::Cell;
use crate::model::real::Real;
use crate::model::scheme::Scheme;
use anyhow::{Context, Result};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A number for a CSV field: the shortest text that reads back to the same value, in exponent
/// notation only where plain digits would run long.
pub fn fmt_num<R: Real>(x: R) -> String {
    let a = x.abs();
    if x == R::zero() || (a >= R::c(1e-5) && a < R::c(1e16)) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// An optional number: an empty field for None.
pub fn fmt_opt(x: Option<f64>) -> String {
    x.map(fmt_num).unwrap_or_default()
}

fn fmt_opt_int(x: Option<usize>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// One row of a table, its fields found by column name.
pub struct Row<'a> {
    file: &'a str,
    line: u64,
    fields: &'a csv::StringRecord,
    columns: &'a [usize],
    names: &'static [&'static str],
}

impl Row<'_> {
    fn field(&self, column: &'static str) -> &str {
        let k = self.names.iter().position(|c| *c == column).expect("a column of the record");
        self.fields.get(self.columns[k]).unwrap_or("")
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

    pub fn scheme(&self, column: &'static str) -> Result<Scheme> {
        let v = self.field(column);
        v.parse().map_err(|_| self.bad(column, v, &format!("a scheme ({})", Scheme::names())))
    }
}

/// A record of one of the tables.
pub trait Record: Sized {
    /// The file name (for messages and the result folder).
    const FILE: &'static str;
    const COLUMNS: &'static [&'static str];
    /// What identifies a row; the tables hold their rows in a known order of keys.
    type Key: PartialEq + fmt::Display;
    fn key(&self) -> Self::Key;
    fn from_row(row: &Row) -> Result<Self>;
    /// The fields in column order.
    fn fields(&self) -> Vec<String>;
}

/// Writes the header line of `T`'s table.
pub fn write_header<T: Record, W: Write + ?Sized>(out: &mut W) -> Result<()> {
    let mut csv = csv::Writer::from_writer(out);
    csv.write_record(T::COLUMNS)?;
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
            anyhow::bail!("refusing to write {} to {}: {}, column {}", fields[k], T::FILE, r.key(), T::COLUMNS[k]);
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
    rows: impl IntoIterator<Item = &'a T>,
) -> Result<()> {
    write_header::<T, W>(out)?;
    write_rows(out, rows)
}

/// Reads the table at `path`, checking that its rows carry exactly the keys of `expected`, in
/// order, and calling `each` on every record.
pub fn read_each<T: Record>(
    path: &Path,
    expected: impl IntoIterator<Item = T::Key>,
    mut each: impl FnMut(T) -> Result<()>,
) -> Result<()> {
    let file = path.display().to_string();
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .with_context(|| format!("cannot read {file}"))
        .map_err(|e| InputError::new(format!("{e:#}")))?;
    let head = r.headers().map_err(|e| InputError::new(format!("{file}: {e}")))?.clone();
    let columns: Vec<usize> = T::COLUMNS
        .iter()
        .map(|c| {
            head.iter().position(|h| h == *c).ok_or_else(|| {
                InputError::new(format!(
                    "{file}: no column {c} (the header is {})",
                    head.iter().collect::<Vec<_>>().join(",")
                ))
            })
        })
        .collect::<Result<_, _>>()?;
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
        let row = Row { file: &file, line, fields: &fields, columns: &columns, names: T::COLUMNS };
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
pub fn read_all<T: Record>(path: &Path, expected: impl IntoIterator<Item = T::Key>) -> Result<Vec<T>> {
    let mut v = Vec::new();
    read_each(path, expected, |r| {
        v.push(r);
        Ok(())
    })?;
    Ok(v)
}

/// A cell's label in the tables: α as the shortest f64 text (the bits round-trip) and the scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellKey {
    pub alpha: f64,
    pub scheme: Scheme,
}

impl From<&Cell> for CellKey {
    fn from(c: &Cell) -> CellKey {
        CellKey { alpha: c.alpha, scheme: c.scheme }
    }
}

impl fmt::Display for CellKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "alpha {}, scheme {}", fmt_num(self.alpha), self.scheme)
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
    /// The row of one trial's run of `cell`; a converged swarm stays below `converged_below`.
    pub fn new(trial: u64, cell: &Cell, run: &CellRun, converged_below: f64) -> TrialRow {
        TrialRow { trial, cell: cell.into(), summary: run.summary(converged_below) }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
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
    trials.flat_map(move |trial| cells.iter().map(move |&cell| TrialKey { trial, cell }))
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
        TrialKey { trial: self.trial, cell: self.cell }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(TrialRow {
            trial: r.int("trial")?,
            cell: CellKey { alpha: r.num("alpha")?, scheme: r.scheme("scheme")? },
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
        vec![
            self.trial.to_string(),
            fmt_num(self.cell.alpha),
            self.cell.scheme.to_string(),
            fmt_num(s.l_mean),
            fmt_num(s.l_final),
            fmt_opt(s.est_err_mean),
            fmt_num(s.form_err_final),
            fmt_opt_int(s.converge_step),
            fmt_opt(s.lost_fraction),
            fmt_opt_int(s.diverge_step),
        ]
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

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepKey {
    pub cell: CellKey,
    pub step: usize,
}

impl fmt::Display for StepKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, step {}", self.cell, self.step)
    }
}

/// The keys of a curves table: cells in plan order, steps 0..=S.
pub fn step_keys(cells: &[CellKey], steps: usize) -> impl Iterator<Item = StepKey> + '_ {
    cells.iter().flat_map(move |&cell| (0..=steps).map(move |step| StepKey { cell, step }))
}

impl Record for CurveRow {
    const FILE: &'static str = "curves.csv";
    const COLUMNS: &'static [&'static str] =
        &["alpha", "scheme", "step", "trials", "l_mean", "l_sd", "l_sem", "est_err_mean", "form_err_mean"];
    type Key = StepKey;
    fn key(&self) -> StepKey {
        StepKey { cell: self.cell, step: self.step }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(CurveRow {
            cell: CellKey { alpha: r.num("alpha")?, scheme: r.scheme("scheme")? },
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
        vec![
            fmt_num(self.cell.alpha),
            self.cell.scheme.to_string(),
            self.step.to_string(),
            self.trials.to_string(),
            fmt_opt(self.l_mean),
            fmt_opt(self.l_sd),
            fmt_opt(self.l_sem),
            fmt_opt(self.est_err_mean),
            fmt_opt(self.form_err_mean),
        ]
    }
}

/// Mean, sd, median, IQM and the bootstrap interval of one per-trial column.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Describe {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub median: Option<f64>,
    pub iqm: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
}

impl Describe {
    fn fields(&self) -> [String; 6] {
        [self.mean, self.sd, self.median, self.iqm, self.ci_low, self.ci_high].map(fmt_opt)
    }

    fn from_row(r: &Row, c: [&'static str; 6]) -> Result<Describe> {
        Ok(Describe {
            mean: r.opt_num(c[0])?,
            sd: r.opt_num(c[1])?,
            median: r.opt_num(c[2])?,
            iqm: r.opt_num(c[3])?,
            ci_low: r.opt_num(c[4])?,
            ci_high: r.opt_num(c[5])?,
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
    pub est_err_mean: Option<f64>,
    pub converge_step_median: Option<f64>,
    pub converged_fraction: Option<f64>,
    /// Trials whose cell diverged (MODEL.md §6); the statistics above include them, frozen.
    pub diverged_fraction: Option<f64>,
    pub rank: usize,
}

const L_MEAN: [&str; 6] =
    ["l_mean_mean", "l_mean_sd", "l_mean_median", "l_mean_iqm", "l_mean_ci_low", "l_mean_ci_high"];
const L_FINAL: [&str; 6] =
    ["l_final_mean", "l_final_sd", "l_final_median", "l_final_iqm", "l_final_ci_low", "l_final_ci_high"];

impl Record for SummaryRow {
    const FILE: &'static str = "summary.csv";
    const COLUMNS: &'static [&'static str] = &[
        "alpha",
        "scheme",
        "trials",
        L_MEAN[0],
        L_MEAN[1],
        L_MEAN[2],
        L_MEAN[3],
        L_MEAN[4],
        L_MEAN[5],
        L_FINAL[0],
        L_FINAL[1],
        L_FINAL[2],
        L_FINAL[3],
        L_FINAL[4],
        L_FINAL[5],
        "est_err_mean",
        "converge_step_median",
        "converged_fraction",
        "diverged_fraction",
        "rank",
    ];
    type Key = CellKey;
    fn key(&self) -> CellKey {
        self.cell
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(SummaryRow {
            cell: CellKey { alpha: r.num("alpha")?, scheme: r.scheme("scheme")? },
            trials: r.int("trials")?,
            l_mean: Describe::from_row(r, L_MEAN)?,
            l_final: Describe::from_row(r, L_FINAL)?,
            est_err_mean: r.opt_num("est_err_mean")?,
            converge_step_median: r.opt_num("converge_step_median")?,
            converged_fraction: r.opt_num("converged_fraction")?,
            diverged_fraction: r.opt_num("diverged_fraction")?,
            rank: r.int("rank")?,
        })
    }
    fn fields(&self) -> Vec<String> {
        let mut f = vec![fmt_num(self.cell.alpha), self.cell.scheme.to_string(), self.trials.to_string()];
        f.extend(self.l_mean.fields());
        f.extend(self.l_final.fields());
        f.extend([
            fmt_opt(self.est_err_mean),
            fmt_opt(self.converge_step_median),
            fmt_opt(self.converged_fraction),
            fmt_opt(self.diverged_fraction),
            self.rank.to_string(),
        ]);
        f
    }
}

/// `pairs.csv`: one row per α and pair of schemes (A, B), on the per-trial l_mean.
#[derive(Clone, Debug, PartialEq)]
pub struct PairRow {
    pub alpha: f64,
    pub a: Scheme,
    pub b: Scheme,
    pub trials: u64,
    pub mean_diff: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
    pub p_wilcoxon: Option<f64>,
    pub p_holm: Option<f64>,
    pub prob_improvement: Option<f64>,
    pub wins: u64,
    pub ties: u64,
    pub losses: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairKey {
    pub alpha: f64,
    pub a: Scheme,
    pub b: Scheme,
}

impl fmt::Display for PairKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "alpha {}, schemes {} and {}", fmt_num(self.alpha), self.a, self.b)
    }
}

/// The keys of a pairs table: per α, every pair (A, B) with A before B in the scheme list.
pub fn pair_keys<'a>(alphas: &'a [f64], schemes: &'a [Scheme]) -> impl Iterator<Item = PairKey> + 'a {
    alphas.iter().flat_map(move |&alpha| {
        (0..schemes.len())
            .flat_map(move |i| (i + 1..schemes.len()).map(move |j| PairKey { alpha, a: schemes[i], b: schemes[j] }))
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
        "p_wilcoxon",
        "p_holm",
        "prob_improvement",
        "wins",
        "ties",
        "losses",
    ];
    type Key = PairKey;
    fn key(&self) -> PairKey {
        PairKey { alpha: self.alpha, a: self.a, b: self.b }
    }
    fn from_row(r: &Row) -> Result<Self> {
        Ok(PairRow {
            alpha: r.num("alpha")?,
            a: r.scheme("scheme_a")?,
            b: r.scheme("scheme_b")?,
            trials: r.int("trials")?,
            mean_diff: r.opt_num("mean_diff")?,
            ci_low: r.opt_num("ci_low")?,
            ci_high: r.opt_num("ci_high")?,
            p_wilcoxon: r.opt_num("p_wilcoxon")?,
            p_holm: r.opt_num("p_holm")?,
            prob_improvement: r.opt_num("prob_improvement")?,
            wins: r.int("wins")?,
            ties: r.int("ties")?,
            losses: r.int("losses")?,
        })
    }
    fn fields(&self) -> Vec<String> {
        vec![
            fmt_num(self.alpha),
            self.a.to_string(),
            self.b.to_string(),
            self.trials.to_string(),
            fmt_opt(self.mean_diff),
            fmt_opt(self.ci_low),
            fmt_opt(self.ci_high),
            fmt_opt(self.p_wilcoxon),
            fmt_opt(self.p_holm),
            fmt_opt(self.prob_improvement),
            self.wins.to_string(),
            self.ties.to_string(),
            self.losses.to_string(),
        ]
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
    const COLUMNS: &'static [&'static str] = &["step", "robot", "x_ideal", "y_ideal", "x_lossy", "y_lossy", "n1", "n2"];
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
        })
    }
    fn fields(&self) -> Vec<String> {
        let (n1, n2) = self.neighbors.map(|(a, b)| (a.to_string(), b.to_string())).unwrap_or_default();
        let [xi, yi] = self.ideal.map(fmt_num);
        let [xl, yl] = self.lossy.map(fmt_num);
        vec![self.step.to_string(), self.robot.to_string(), xi, yi, xl, yl, n1, n2]
    }
}

/// The path of table `T` in the result folder `dir`.
pub fn path_in<T: Record>(dir: &Path) -> PathBuf {
    dir.join(T::FILE)
}
