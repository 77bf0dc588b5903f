//! What the engines run: the points of the parameter space (a swarm and a channel each; one
//! point unless the experiment sweeps a parameter), the cells (point × α × scheme, in that
//! order) and the trial indices. Built from an experiment by `spec::Experiment::plan`.
//!
//! Every cell of a trial uses the trial's own counters, so cells of every point pair by trial;
//! the cells of one point share its ideal twin.

use crate::model::channel::{Channel, Thresholds};
use crate::model::params::{Consts, SwarmParams};
use crate::model::real::Real;
use crate::model::rng;
use crate::model::scheme::Scheme;
use std::ops::Range;

/// One point of the parameter space.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub swarm: SwarmParams,
    pub channel: Channel,
}

/// One (point, α, scheme) combination: every trial runs it against its point's ideal twin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Index into `Plan::points`.
    pub point: usize,
    pub alpha: f64,
    /// round(α·2²⁴): a packet is lost iff its 24 random bits are below this.
    pub threshold: u32,
    pub scheme: Scheme,
}

impl Cell {
    /// A cell of point 0.
    pub fn new(alpha: f64, scheme: Scheme) -> Cell {
        Cell::at(0, alpha, scheme)
    }

    pub fn at(point: usize, alpha: f64, scheme: Scheme) -> Cell {
        Cell { point, alpha, threshold: rng::loss_threshold(alpha), scheme }
    }
}

/// What the engines need to run any trial of an experiment.
#[derive(Clone, Debug)]
pub struct Plan {
    pub points: Vec<Point>,
    pub cells: Vec<Cell>,
    pub key: [u32; 2],
    /// Trial indices to run: indices are global, so a trial is the same in every split.
    pub trials: Range<u64>,
}

impl Plan {
    /// A plan of one point.
    pub fn single(swarm: SwarmParams, channel: Channel, cells: Vec<Cell>, key: [u32; 2], trials: Range<u64>) -> Plan {
        Plan { points: vec![Point { swarm, channel }], cells, key, trials }
    }

    /// The point a cell runs at.
    pub fn point(&self, cell: &Cell) -> &Point {
        &self.points[cell.point]
    }

    /// The thresholds of a cell's channel chain (`model::channel`).
    pub fn thresholds(&self, cell: &Cell) -> Thresholds {
        self.point(cell).channel.model.thresholds(cell.alpha, cell.threshold)
    }

    /// Steps of a cell's runs.
    pub fn steps(&self, cell: &Cell) -> usize {
        self.point(cell).swarm.steps
    }

    /// The plan of point `p` alone (its cells, renumbered to point 0).
    pub fn at_point(&self, p: usize) -> Plan {
        let cells = self.cells.iter().filter(|c| c.point == p).map(|c| Cell { point: 0, ..*c }).collect();
        Plan { points: vec![self.points[p].clone()], cells, key: self.key, trials: self.trials.clone() }
    }

    /// Robot-steps of the plan: per point its ideal twin plus one lossy run per cell, every trial.
    pub fn robot_steps(&self) -> u64 {
        let per_trial: u64 = (0..self.points.len())
            .map(|p| {
                let runs = 1 + self.cells.iter().filter(|c| c.point == p).count() as u64;
                runs * (self.points[p].swarm.steps * self.points[p].swarm.robots) as u64
            })
            .sum();
        (self.trials.end - self.trials.start) * per_trial
    }

    /// The constants of each point.
    pub fn consts<R: Real>(&self) -> Vec<Consts<R>> {
        self.points.iter().map(|p| Consts::new(&p.swarm)).collect()
    }
}
