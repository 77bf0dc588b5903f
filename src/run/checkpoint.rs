//! What a result folder says about itself: the checkpoint of an unfinished run, the exact
//! aggregates (`accumulators.json`) that shards merge from, and how two experiments differ.

use crate::error::InputError;
use crate::report::curves::Curves;
use crate::run::shard::Shard;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::borrow::Cow;

pub const CHECKPOINT: &str = "checkpoint.json";
pub const ACCUMULATORS: &str = "accumulators.json";

/// Where an interrupted run stood after its last finished chunk: `trials.csv` holds exactly
/// `trials_csv_bytes` bytes (`trials_csv_rows` rows, hashing to `trials_csv_sha256`) for the
/// trials before `next_trial`, and `curves` their aggregates.
/// Written from borrowed state after every chunk (no copy of the aggregates), read back owned.
#[derive(Serialize, Deserialize)]
pub struct Checkpoint<'a> {
    pub experiment: Cow<'a, Value>,
    pub shard: Option<Shard>,
    pub next_trial: u64,
    pub trials_csv_bytes: u64,
    pub trials_csv_rows: u64,
    pub trials_csv_sha256: String,
    pub curves: Cow<'a, Curves>,
}

/// The aggregates of a finished run or shard, exactly (f64 round-trips through JSON), with
/// what they are of.
#[derive(Serialize, Deserialize)]
pub struct Accumulators {
    pub experiment: Value,
    pub shard: Option<Shard>,
    pub first_trial: u64,
    pub end_trial: u64,
    pub curves: Curves,
}

/// The first field (as a dotted path) where two JSON values differ, with both values.
pub fn first_difference(a: &Value, b: &Value, path: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                first_difference(x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null), &p)
            })
        }
        _ if a == b => None,
        _ => Some(format!("{path}: {a} vs {b}")),
    }
}

/// Refuses to continue or combine results of different experiments, naming the field.
pub fn same_experiment(what: &str, expected: &Value, found: &Value) -> Result<(), InputError> {
    match first_difference(expected, found, "experiment") {
        None => Ok(()),
        Some(d) => Err(InputError::new(format!("{what} is of a different experiment: {d}"))),
    }
}
