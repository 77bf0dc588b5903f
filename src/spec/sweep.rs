//! `[sweep]`: keys of `[swarm]` or `[channel]` with a list of values each
//! (`swarm.robots = [5, 10, 20]`, `channel.burst = [1, 4, 16]`). The experiment's points are
//! every combination, the first key varying slowest; each point is the file with its values set
//! and is checked exactly as a file would be, so a bad value is named as the file would name it.
//! α has its own list (`channel.alpha`) and is crossed with every point.

use super::{channel, swarm_params, FileChannel, FileSwarm};
use crate::error::InputError;
use crate::model::channel::Channel;
use crate::model::params::SwarmParams;
use crate::model::real::fmt_num;
use crate::spec::check::Res;
use serde::{Deserialize, Serialize};
use std::fmt;

/// At most this many points: each is a full experiment's worth of cells.
pub const MAX_POINTS: usize = 1024;

/// The keys a sweep may vary.
const SWARM_KEYS: [&str; 13] = [
    "robots",
    "spacing",
    "gain_distance",
    "gain_angle",
    "dt",
    "steps",
    "init_side",
    "min_separation",
    "frame",
    "conceal_horizon",
    "range",
    "diverge_limit",
    "duration",
];
const CHANNEL_KEYS: [&str; 3] = ["model", "burst", "noise"];

/// One swept key (`swarm.dt`) and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub key: String,
    pub values: Vec<SweepValue>,
}

impl Axis {
    /// The key without its table (`dt`): the column the tables give it.
    pub fn column(&self) -> &str {
        self.key.split_once('.').map_or(&self.key, |(_, k)| k)
    }
}

/// A value of a swept key: a number, or a name (`frame = ["relative", "global"]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SweepValue {
    Num(f64),
    Text(String),
}

impl fmt::Display for SweepValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepValue::Num(x) => f.write_str(&fmt_num(*x)),
            SweepValue::Text(s) => f.write_str(s),
        }
    }
}

/// One combination of the swept values, resolved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// One value per axis, in axis order.
    pub values: Vec<SweepValue>,
    pub swarm: SwarmParams,
    pub channel: Channel,
}

fn value(field: &str, v: &toml::Value) -> Res<SweepValue> {
    match v {
        toml::Value::Integer(i) => Ok(SweepValue::Num(*i as f64)),
        toml::Value::Float(x) => Ok(SweepValue::Num(*x)),
        toml::Value::String(s) => Ok(SweepValue::Text(s.clone())),
        other => Err(InputError::new(format!("{field} = {other} is not allowed: sweep values are numbers or names"))),
    }
}

/// The axes of `sweep` (the file's `[sweep]` table), with the raw values to set.
fn axes(sweep: &toml::Table) -> Res<Vec<(Axis, Vec<toml::Value>)>> {
    let mut out = Vec::new();
    for (section, keys) in sweep {
        let allowed: &[&str] = match section.as_str() {
            "swarm" => &SWARM_KEYS,
            "channel" => &CHANNEL_KEYS,
            _ => {
                return Err(InputError::new(format!(
                "sweep.{section} is not allowed: sweep keys of [swarm] or [channel], e.g. swarm.robots = [5, 10, 20]"
            )))
            }
        };
        let Some(keys) = keys.as_table() else {
            return Err(InputError::new(format!(
                "sweep.{section} must be a table of keys, e.g. swarm.robots = [5, 10, 20]"
            )));
        };
        for (key, list) in keys {
            let field = format!("sweep.{section}.{key}");
            if section == "channel" && key == "alpha" {
                return Err(InputError::new(format!(
                    "{field} is not allowed: list α in channel.alpha, which every point runs"
                )));
            }
            if !allowed.contains(&key.as_str()) {
                return Err(InputError::new(format!("{field}: unknown key; allowed: {}", allowed.join(", "))));
            }
            let raw = match list.as_array() {
                Some(a) if !a.is_empty() => a.clone(),
                _ => return Err(InputError::new(format!("{field} must be a list of at least one value, e.g. [1, 2]"))),
            };
            let values =
                raw.iter().enumerate().map(|(i, v)| value(&format!("{field}[{i}]"), v)).collect::<Res<Vec<_>>>()?;
            if let Some(i) = (1..values.len()).find(|&i| values[..i].contains(&values[i])) {
                return Err(InputError::new(format!(
                    "{field}[{i}] = {} repeats an earlier value: list each once",
                    values[i]
                )));
            }
            out.push((Axis { key: format!("{section}.{key}"), values }, raw));
        }
    }
    Ok(out)
}

/// The swept axes and every point. `doc` is the whole file (its `[swarm]` and `[channel]` are
/// the base each point starts from), `base` those tables resolved.
pub fn points(
    sweep: Option<&toml::Table>,
    doc: &toml::Table,
    alphas: &[f64],
    base: (&SwarmParams, &Channel),
) -> Res<(Vec<Axis>, Vec<SweepPoint>)> {
    let axes = match sweep {
        Some(s) => axes(s)?,
        None => Vec::new(),
    };
    let count = axes.iter().try_fold(1usize, |n, (a, _)| n.checked_mul(a.values.len())).filter(|&n| n <= MAX_POINTS);
    let Some(count) = count else {
        return Err(InputError::new(format!("[sweep] makes more than {MAX_POINTS} points: sweep fewer values")));
    };
    if axes.is_empty() {
        let point = SweepPoint { values: Vec::new(), swarm: base.0.clone(), channel: *base.1 };
        return Ok((Vec::new(), vec![point]));
    }
    let table = |name: &str| doc.get(name).and_then(|t| t.as_table()).cloned().unwrap_or_default();
    let mut points = Vec::with_capacity(count);
    for k in 0..count {
        // The k-th combination, the first axis varying slowest.
        let (mut swarm, mut chan) = (table("swarm"), table("channel"));
        let (mut rest, mut values, mut at) = (k, Vec::new(), Vec::new());
        let strides: Vec<usize> =
            (0..axes.len()).map(|a| axes[a + 1..].iter().map(|(x, _)| x.values.len()).product()).collect();
        for ((axis, raw), stride) in axes.iter().zip(&strides) {
            let i = rest / stride;
            rest %= stride;
            let (section, key) = axis.key.split_once('.').expect("section.key");
            let t = if section == "swarm" { &mut swarm } else { &mut chan };
            t.insert(key.to_string(), raw[i].clone());
            values.push(axis.values[i].clone());
            at.push(format!("{}[{i}]", axis.key));
        }
        let context = |e: InputError| InputError::new(format!("sweep {}: {e}", at.join(", ")));
        let fs: FileSwarm = toml::Value::Table(swarm)
            .try_into()
            .map_err(|e| InputError::new(format!("sweep {}: {e}", at.join(", "))))?;
        let fc: FileChannel = toml::Value::Table(chan)
            .try_into()
            .map_err(|e| InputError::new(format!("sweep {}: {e}", at.join(", "))))?;
        let point = SweepPoint {
            values,
            swarm: swarm_params(&fs).map_err(context)?,
            channel: channel(&fc, alphas).map_err(context)?,
        };
        points.push(point);
    }
    Ok((axes.into_iter().map(|(a, _)| a).collect(), points))
}
