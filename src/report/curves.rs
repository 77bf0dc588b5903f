//! The streaming aggregates that `curves.csv` is made of: per cell and step, Welford states
//! in f64, fed trial by trial in trial order, so memory does not grow with the trials and the
//! bytes out do not depend on chunking or threads. Shards merge them exactly.

use crate::model::outcome::TrialResult;
use crate::model::plan::Plan;
use crate::report::tables::{write_header, write_rows, CellKey, CurveRow};
use rayon::prelude::*;

/// Welford's running mean and sum of squared deviations, in f64. Serialised as
/// [n, mean, m2]; JSON keeps f64 exactly (shortest round-trip text).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "(u64, f64, f64)", from = "(u64, f64, f64)")]
pub struct Welford {
    pub n: u64,
    pub mean: f64,
    pub m2: f64,
}

impl Welford {
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Combines two disjoint samples (Chan, Golub and LeVeque's parallel formula).
    pub fn merge(&mut self, o: &Welford) {
        if o.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *o;
            return;
        }
        let n = self.n + o.n;
        let d = o.mean - self.mean;
        self.mean += d * (o.n as f64 / n as f64);
        self.m2 += o.m2 + d * d * (self.n as f64 * o.n as f64 / n as f64);
        self.n = n;
    }

    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// Sample standard deviation (n − 1 in the denominator).
    pub fn sd(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt())
    }

    pub fn sem(&self) -> Option<f64> {
        self.sd().map(|sd| sd / (self.n as f64).sqrt())
    }
}

impl From<Welford> for (u64, f64, f64) {
    fn from(w: Welford) -> Self {
        (w.n, w.mean, w.m2)
    }
}

impl From<(u64, f64, f64)> for Welford {
    fn from((n, mean, m2): (u64, f64, f64)) -> Self {
        Welford { n, mean, m2 }
    }
}

/// Per step of one cell: l_α over trials, est_err over the trials that lost a packet at that
/// step, form_err over trials.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellCurve {
    pub l: Vec<Welford>,
    pub est_err: Vec<Welford>,
    pub form_err: Vec<Welford>,
}

/// The aggregates of every cell; fed trial by trial in trial order, so the bytes out do not
/// depend on how trials were chunked or threaded.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Curves {
    pub cells: Vec<CellCurve>,
}

impl Curves {
    /// Empty aggregates of the plan's cells, each over its own steps.
    pub fn new(plan: &Plan) -> Curves {
        let cell = |steps: usize| {
            let w = vec![Welford::default(); steps + 1];
            CellCurve { l: w.clone(), est_err: w.clone(), form_err: w }
        };
        Curves { cells: plan.cells.iter().map(|c| cell(plan.steps(c))).collect() }
    }

    /// Adds the aggregates of disjoint trials of the same cells.
    pub fn merge(&mut self, o: &Curves) {
        for (a, b) in self.cells.iter_mut().zip(&o.cells) {
            for (x, y) in [(&mut a.l, &b.l), (&mut a.est_err, &b.est_err), (&mut a.form_err, &b.form_err)] {
                x.iter_mut().zip(y).for_each(|(p, q)| p.merge(q));
            }
        }
    }

    /// Adds `trials` in their order, the cells in parallel (each cell's aggregates see the
    /// same sequence of values as one by one).
    pub fn add(&mut self, trials: &[TrialResult]) {
        self.cells.par_iter_mut().enumerate().for_each(|(k, curve)| {
            for run in trials.iter().map(|t| &t.cells[k]) {
                for s in 0..run.l.len() {
                    curve.l[s].push(run.l[s]);
                    curve.form_err[s].push(run.form_err[s]);
                    if let Some(e) = run.est_err(s) {
                        curve.est_err[s].push(e);
                    }
                }
            }
        });
    }

    /// The rows of cell `k` (labelled by `key`), steps 0..=S.
    fn cell_rows(&self, k: usize, key: &CellKey) -> Vec<CurveRow> {
        let curve = &self.cells[k];
        let row = |(s, l): (usize, &Welford)| CurveRow {
            cell: key.clone(),
            step: s,
            trials: l.n,
            l_mean: l.mean(),
            l_sd: l.sd(),
            l_sem: l.sem(),
            est_err_mean: curve.est_err[s].mean(),
            form_err_mean: curve.form_err[s].mean(),
        };
        curve.l.iter().enumerate().map(row).collect()
    }

    /// Writes `curves.csv`, cells in plan order (labelled by `keys`), a cell at a time: the whole table of a sweep over hundreds of α
    /// would be hundreds of MB in memory.
    pub fn write(&self, w: &mut dyn std::io::Write, sweep: &[String], keys: &[CellKey]) -> anyhow::Result<()> {
        write_header::<CurveRow, _>(w, sweep)?;
        (0..keys.len()).try_for_each(|k| write_rows(w, &self.cell_rows(k, &keys[k])))
    }
}
