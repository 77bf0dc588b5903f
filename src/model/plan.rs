//! What the engines run: the swarm, the channel, the cells (α × scheme, α-major) and the
//! trial indices. Built from an experiment by `spec::Experiment::plan`.

use crate::model::params::{Channel, Consts, SwarmParams};
use crate::model::real::Real;
use crate::model::rng;
use crate::model::scheme::Scheme;
use std::ops::Range;

/// One (α, scheme) combination: every trial runs it against the same ideal twin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub alpha: f64,
    /// round(α·2²⁴): a packet is lost iff its 24 random bits are below this.
    pub threshold: u32,
    pub scheme: Scheme,
}

impl Cell {
    pub fn new(alpha: f64, scheme: Scheme) -> Cell {
        Cell { alpha, threshold: rng::loss_threshold(alpha), scheme }
    }
}

/// What the engines need to run any trial of an experiment.
#[derive(Clone, Debug)]
pub struct Plan {
    pub swarm: SwarmParams,
    pub cells: Vec<Cell>,
    pub key: [u32; 2],
    /// Trial indices to run: indices are global, so a trial is the same in every split.
    pub trials: Range<u64>,
    pub channel: Channel,
}

/// Integer thresholds of a Gilbert–Elliott link at loss α and mean burst L: recover (Bad → Good)
/// iff 24 random bits < round(2²⁴/L); fall (Good → Bad) iff < round(2²⁴·α/(L(1 − α))).
pub fn burst_thresholds(alpha: f64, burst: f64) -> (u32, u32) {
    let fall = if alpha >= 1.0 { 1.0 } else { (alpha / (burst * (1.0 - alpha))).min(1.0) };
    (rng::loss_threshold(1.0 / burst), rng::loss_threshold(fall))
}

impl Plan {
    /// Robot-steps of the plan: the ideal twin plus one lossy run per cell, every trial.
    pub fn robot_steps(&self) -> u64 {
        let runs = 1 + self.cells.len() as u64;
        (self.trials.end - self.trials.start) * runs * (self.swarm.steps * self.swarm.robots) as u64
    }

    pub fn consts<R: Real>(&self) -> Consts<R> {
        Consts::new(&self.swarm)
    }
}
