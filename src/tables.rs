//! `trials.csv` and `curves.csv`: the columns README.md documents, in plan order.

use crate::model::CONVERGED_PER_SPACING;
use crate::plan::Plan;
use crate::real::{fmt_num, fmt_opt};
use crate::results::{Curves, TrialResult};
use anyhow::Result;
use std::io::Write;

pub const TRIALS_HEADER: [&str; 9] =
    ["trial", "alpha", "scheme", "l_mean", "l_final", "est_err_mean", "form_err_final", "converge_step", "lost_fraction"];

pub const CURVES_HEADER: [&str; 9] =
    ["alpha", "scheme", "step", "trials", "l_mean", "l_sd", "l_sem", "est_err_mean", "form_err_mean"];

/// Streams `trials.csv` one chunk at a time.
pub struct TrialsWriter<W: Write> {
    out: W,
    converged_below: f64,
}

pub fn write_trials_header(out: &mut impl Write) -> Result<()> {
    let mut csv = csv::Writer::from_writer(out);
    csv.write_record(TRIALS_HEADER)?;
    csv.flush()?;
    Ok(())
}

impl<W: Write> TrialsWriter<W> {
    /// Rows only: `write_trials_header` starts a file, a resumed run appends.
    pub fn new(out: W, plan: &Plan) -> Self {
        TrialsWriter { out, converged_below: CONVERGED_PER_SPACING * plan.swarm.spacing }
    }

    /// Writes the rows of `trials` (formatted whole, then handed to `W` in one piece).
    pub fn write(&mut self, plan: &Plan, trials: &[TrialResult]) -> Result<()> {
        let mut csv = csv::Writer::from_writer(Vec::new());
        for t in trials {
            for (cell, run) in plan.cells.iter().zip(&t.cells) {
                let s = run.summary(self.converged_below);
                csv.write_record([
                    t.trial.to_string(),
                    fmt_num(cell.alpha),
                    cell.scheme.to_string(),
                    fmt_num(s.l_mean),
                    fmt_num(s.l_final),
                    fmt_opt(s.est_err_mean),
                    fmt_num(s.form_err_final),
                    s.converge_step.map(|c| c.to_string()).unwrap_or_default(),
                    fmt_opt(s.lost_fraction),
                ])?;
            }
        }
        let rows = csv.into_inner().map_err(|e| anyhow::anyhow!("cannot format trials.csv rows: {}", e.error()))?;
        self.out.write_all(&rows)?;
        Ok(())
    }

    /// Pushes every row written so far through to `W`, and returns it.
    pub fn flush(&mut self) -> Result<&mut W> {
        self.out.flush()?;
        Ok(&mut self.out)
    }
}

pub fn write_curves(out: &mut dyn Write, plan: &Plan, curves: &Curves) -> Result<()> {
    let mut csv = csv::Writer::from_writer(out);
    csv.write_record(CURVES_HEADER)?;
    for (cell, curve) in plan.cells.iter().zip(&curves.cells) {
        for s in 0..curve.l.len() {
            let l = &curve.l[s];
            csv.write_record([
                fmt_num(cell.alpha),
                cell.scheme.to_string(),
                s.to_string(),
                l.n.to_string(),
                fmt_opt(l.mean()),
                fmt_opt(l.sd()),
                fmt_opt(l.sem()),
                fmt_opt(curve.est_err[s].mean()),
                fmt_opt(curve.form_err[s].mean()),
            ])?;
        }
    }
    csv.flush()?;
    Ok(())
}
