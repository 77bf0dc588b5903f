//! Splitting an experiment's trials: shards (one per cluster task, merged afterwards) and the
//! chunks a run checkpoints after. Trial indices are global, so no split changes a trial.

use crate::model::plan::Plan;
use crate::spec::Experiment;
use std::ops::Range;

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

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "shard {}/{}", self.index, self.count)
    }
}

/// A run's shard in words: "shard K/N" or "the whole experiment".
pub fn describe(shard: Option<Shard>) -> String {
    shard.map_or_else(|| "the whole experiment".into(), |s| s.to_string())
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

/// The plan of the experiment, or of one shard of it.
pub fn shard_plan(exp: &Experiment, shard: Option<Shard>) -> Plan {
    let mut plan = exp.plan();
    if let Some(s) = shard {
        plan.trials = s.range(exp.trials);
    }
    plan
}

/// Trials `from`.. to the end of the plan in consecutive chunks of at most `size`.
pub fn chunks_from(plan: &Plan, from: u64, size: u64) -> impl Iterator<Item = Range<u64>> {
    let (end, size) = (plan.trials.end, size.max(1));
    (0..(end - from).div_ceil(size)).map(move |c| from + c * size..(from + (c + 1) * size).min(end))
}
