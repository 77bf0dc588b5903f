//! What a trial reports (MODEL.md §5): the same record from either engine.

/// One trial's lossy run of one cell, per step s = 0..S.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRun {
    /// l_α(s): mean distance between the lossy and the ideal swarm. Every length here is in
    /// the swarm's units as an engine returns it, in d_u once `Engine::run_chunk` has passed
    /// it through `to_du`.
    pub l: Vec<f64>,
    /// Sum over the packets lost at step s of |ĉ_ij − p_j|, and how many were lost.
    pub est_err_sum: Vec<f64>,
    pub lost: Vec<u32>,
    /// form_err of the lossy swarm.
    pub form_err: Vec<f64>,
    /// Packets that could have been lost (steps 1..S−1 carry draws; step 0 always arrives and
    /// the packets of step S would steer no move, so they are not sent), while the cell was
    /// live: a frozen cell sends none.
    pub packets: u64,
    /// The step at which the cell diverged and froze (MODEL.md §6), if it did.
    pub diverge_step: Option<usize>,
}

impl CellRun {
    /// A run of `steps` steps before its first: room for every series, no packet yet.
    pub fn starting(steps: usize) -> CellRun {
        CellRun {
            l: Vec::with_capacity(steps + 1),
            est_err_sum: vec![0.0; steps + 1],
            lost: vec![0; steps + 1],
            form_err: Vec::with_capacity(steps + 1),
            packets: 0,
            diverge_step: None,
        }
    }
}

/// A trial: its index in the experiment and one run per cell, in plan order.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub trial: u64,
    pub cells: Vec<CellRun>,
}

/// What a trial reports of one cell: the values of its row in `trials.csv`. None is "no
/// value" (an empty field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialSummary {
    pub l_mean: f64,
    pub l_final: f64,
    pub est_err_mean: Option<f64>,
    pub form_err_final: f64,
    pub converge_step: Option<usize>,
    pub lost_fraction: Option<f64>,
    pub diverge_step: Option<usize>,
}

impl CellRun {
    /// Its lengths (l_α, the estimation errors, form_err) in units of the spacing d_u
    /// (MODEL.md §5), as the engines leave them in the swarm's own units. A spacing of 1
    /// changes no bit.
    pub fn to_du(&mut self, spacing: f64) {
        if spacing != 1.0 {
            for v in [&mut self.l, &mut self.est_err_sum, &mut self.form_err] {
                v.iter_mut().for_each(|x| *x /= spacing);
            }
        }
    }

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
            diverge_step: self.diverge_step,
        }
    }
}
