//! The cells of an experiment (α × scheme, α-major) and its trials split into chunks.

use crate::conceal::Scheme;
use crate::model::{Consts, SwarmParams};
use crate::real::Real;
use crate::rng;
use crate::spec::Experiment;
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
    pub trials: u64,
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
        Plan { swarm: exp.swarm.clone(), cells, key: rng::key_of(exp.seed), trials: exp.trials }
    }

    pub fn consts<R: Real>(&self) -> Consts<R> {
        Consts::new(&self.swarm)
    }

    /// Trials [0, trials) in consecutive chunks of at most `size`.
    pub fn chunks(&self, size: u64) -> impl Iterator<Item = Range<u64>> {
        let (n, size) = (self.trials, size.max(1));
        (0..n.div_ceil(size)).map(move |c| c * size..((c + 1) * size).min(n))
    }
}
