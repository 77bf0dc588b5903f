//! The cells of an experiment (α × scheme, α-major) and its trials split into chunks.

use crate::conceal::Scheme;
use crate::model::{Consts, SwarmParams};
use crate::real::Real;
use crate::rng;
use crate::spec::{Channel, Experiment};
use std::ops::Range;

/// One (α, scheme) combination: every trial runs it against the same ideal twin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub alpha: f64,
    /// round(α·2²⁴): a packet is lost iff its 24 random bits are below this.
    pub threshold: u32,
    pub scheme: Scheme,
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

/// Shard K of N: trials ⌊K·T/N⌋ .. ⌊(K+1)·T/N⌋ − 1 of T.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub fn range(self, trials: u64) -> Range<u64> {
        let at = |k: u64| ((k as u128 * trials as u128) / self.count as u128) as u64;
        at(self.index)..at(self.index + 1)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s} is not allowed: write K/N with 0 ≤ K < N, e.g. 0/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (k.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Plan {
    pub fn new(exp: &Experiment) -> Plan {
        let cells = exp
            .alphas
            .iter()
            .flat_map(|&alpha| {
                exp.schemes.iter().map(move |&scheme| Cell { alpha, threshold: rng::loss_threshold(alpha), scheme })
            })
            .collect();
        Plan { swarm: exp.swarm.clone(), cells, key: rng::key_of(exp.seed), trials: 0..exp.trials, channel: exp.channel }
    }

    /// The plan of one shard of the experiment.
    pub fn shard(exp: &Experiment, shard: Option<Shard>) -> Plan {
        let mut plan = Plan::new(exp);
        if let Some(s) = shard {
            plan.trials = s.range(exp.trials);
        }
        plan
    }

    /// Robot-steps of the plan: the ideal twin plus one lossy run per cell, every trial.
    pub fn robot_steps(&self) -> u64 {
        let runs = 1 + self.cells.len() as u64;
        (self.trials.end - self.trials.start) * runs * (self.swarm.steps * self.swarm.robots) as u64
    }

    pub fn consts<R: Real>(&self) -> Consts<R> {
        Consts::new(&self.swarm)
    }

    /// Trials `from`.. to the end of the plan in consecutive chunks of at most `size`.
    pub fn chunks_from(&self, from: u64, size: u64) -> impl Iterator<Item = Range<u64>> {
        let (end, size) = (self.trials.end, size.max(1));
        (0..(end - from).div_ceil(size)).map(move |c| from + c * size..(from + (c + 1) * size).min(end))
    }
}
