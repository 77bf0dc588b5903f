//! What a trial reports (MODEL.md §5), the same record from either engine, and the streaming
//! aggregates that `curves.csv` is made of.

/// One trial's lossy run of one cell, per step s = 0..S.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRun {
    /// l_α(s): mean distance between the lossy and the ideal swarm.
    pub l: Vec<f64>,
    /// Sum over the packets lost at step s of |ĉ_ij − p_j|, and how many were lost.
    pub est_err_sum: Vec<f64>,
    pub lost: Vec<u32>,
    /// form_err of the lossy swarm.
    pub form_err: Vec<f64>,
    /// Packets that could have been lost (steps 1..S−1 carry draws; step 0 always arrives and
    /// the packets of step S would steer no move, so they are not sent).
    pub packets: u64,
}

/// Packets of a run that could be lost: n·(n − 1) at each of steps 1 … S − 1.
pub fn packets(steps: usize, robots: usize) -> u64 {
    (steps.saturating_sub(1) * robots * (robots - 1)) as u64
}

/// A trial: its index in the experiment and one run per cell, in plan order.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub trial: u64,
    pub cells: Vec<CellRun>,
}

/// The per-trial row of `trials.csv`. None is "no value" (an empty field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialSummary {
    pub l_mean: f64,
    pub l_final: f64,
    pub est_err_mean: Option<f64>,
    pub form_err_final: f64,
    pub converge_step: Option<usize>,
    pub lost_fraction: Option<f64>,
}

impl CellRun {
    pub fn steps(&self) -> usize {
        self.l.len() - 1
    }

    /// est_err(s): mean error over the packets lost at step s; None when none was lost.
    pub fn est_err(&self, s: usize) -> Option<f64> {
        (self.lost[s] > 0).then(|| self.est_err_sum[s] / self.lost[s] as f64)
    }

    pub fn lost_total(&self) -> u64 {
        self.lost.iter().map(|&c| c as u64).sum()
    }

    /// The first step from which form_err stays below `threshold` to the end.
    pub fn converge_step(&self, threshold: f64) -> Option<usize> {
        let tail = self.form_err.iter().rev().take_while(|&&f| f < threshold).count();
        (tail > 0).then(|| self.form_err.len() - tail)
    }

    /// l_mean is the mean of l_α(1..S); est_err_mean pools every lost packet of the trial.
    pub fn summary(&self, converge_threshold: f64) -> TrialSummary {
        let s = self.steps();
        let lost = self.lost_total();
        TrialSummary {
            l_mean: self.l[1..].iter().sum::<f64>() / s as f64,
            l_final: self.l[s],
            est_err_mean: (lost > 0).then(|| self.est_err_sum.iter().sum::<f64>() / lost as f64),
            form_err_final: self.form_err[s],
            converge_step: self.converge_step(converge_threshold),
            lost_fraction: (self.packets > 0).then(|| lost as f64 / self.packets as f64),
        }
    }
}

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
    pub fn new(cells: usize, steps: usize) -> Curves {
        let w = vec![Welford::default(); steps + 1];
        Curves { cells: vec![CellCurve { l: w.clone(), est_err: w.clone(), form_err: w }; cells] }
    }

    /// Adds the aggregates of disjoint trials of the same cells.
    pub fn merge(&mut self, o: &Curves) {
        for (a, b) in self.cells.iter_mut().zip(&o.cells) {
            for (x, y) in [(&mut a.l, &b.l), (&mut a.est_err, &b.est_err), (&mut a.form_err, &b.form_err)] {
                x.iter_mut().zip(y).for_each(|(p, q)| p.merge(q));
            }
        }
    }

    pub fn add(&mut self, trial: &TrialResult) {
        for (curve, run) in self.cells.iter_mut().zip(&trial.cells) {
            for s in 0..run.l.len() {
                curve.l[s].push(run.l[s]);
                curve.form_err[s].push(run.form_err[s]);
                if let Some(e) = run.est_err(s) {
                    curve.est_err[s].push(e);
                }
            }
        }
    }
}
