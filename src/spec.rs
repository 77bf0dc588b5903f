//! Experiment files: parse, fill in MODEL.md §1's defaults, validate with one clear line per
//! problem naming the field and what is allowed.

use crate::engine::Backend;
use crate::error::InputError;
use crate::model::params::{Channel, ChannelModel, Frame, SwarmParams};
use crate::model::plan::{Cell, Plan};
use crate::model::real::Precision;
use crate::model::rng;
use crate::model::scheme::Scheme;
use serde::{Deserialize, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// The experiment `swarmplc run` runs without a file: both paper α, every scheme.
pub const DEFAULT_EXPERIMENT: &str = include_str!("../experiments/default.toml");

pub const MAX_ROBOTS: usize = 1024;
pub const MIN_ROBOTS: usize = 3;
/// Step numbers are a Philox counter word and 0xFFFFFFFF marks another stream; a million
/// steps is far beyond any formation transient.
pub const MAX_STEPS: usize = 1_000_000;

/// A validated experiment: everything a run needs, defaults resolved. Its JSON form (in every
/// manifest, checkpoint and accumulators file) reads back to the same experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    pub trials: u64,
    pub seed: u64,
    #[serde(serialize_with = "scheme_names", deserialize_with = "scheme_parse")]
    pub schemes: Vec<Scheme>,
    pub channel: Channel,
    pub alphas: Vec<f64>,
    pub backend: Backend,
    pub precision: Precision,
    pub out: Option<PathBuf>,
    pub swarm: SwarmParams,
}

fn scheme_names<S: Serializer>(v: &[Scheme], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| x.name()))
}

fn scheme_parse<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Scheme>, D::Error> {
    let names: Vec<String> = Deserialize::deserialize(d)?;
    names.iter().map(|n| n.parse().map_err(serde::de::Error::custom)).collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: Option<String>,
    description: Option<String>,
    trials: Option<i64>,
    seed: Option<i64>,
    schemes: Option<Vec<String>>,
    backend: Option<Backend>,
    precision: Option<Precision>,
    out: Option<PathBuf>,
    #[serde(default)]
    swarm: FileSwarm,
    #[serde(default)]
    channel: FileChannel,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileSwarm {
    robots: Option<i64>,
    spacing: Option<f64>,
    gain_distance: Option<f64>,
    gain_angle: Option<f64>,
    dt: Option<f64>,
    steps: Option<i64>,
    init_side: Option<f64>,
    min_separation: Option<f64>,
    frame: Option<Frame>,
    conceal_horizon: Option<i64>,
    range: Option<f64>,
    diverge_limit: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileChannel {
    model: Option<ChannelModel>,
    alpha: Option<Vec<f64>>,
    burst: Option<f64>,
    noise: Option<f64>,
}

type Res<T> = Result<T, InputError>;

fn int_in(field: &str, v: i128, lo: i128, hi: i128) -> Res<i128> {
    if v < lo || v > hi {
        return Err(InputError::new(format!("{field} = {v} is out of range: allowed {lo} ≤ {field} ≤ {hi}")));
    }
    Ok(v)
}

fn positive(field: &str, v: f64) -> Res<f64> {
    if !(v.is_finite() && v > 0.0) {
        return Err(InputError::new(format!("{field} = {v} is not allowed: {field} must be a finite number > 0")));
    }
    Ok(v)
}

fn non_negative(field: &str, v: f64) -> Res<f64> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(InputError::new(format!("{field} = {v} is not allowed: {field} must be a finite number ≥ 0")));
    }
    Ok(v)
}

/// The largest length a swarm may be given (spacing, sides, range, noise, the divergence
/// limit in d_u): squared distances of such swarms stay far inside f32, so no metric of a
/// valid experiment overflows before MODEL.md §6 can freeze it.
pub const MAX_LENGTH: f64 = 1e9;

/// A length: 0 < v ≤ MAX_LENGTH, or 0 ≤ v when `zero` is allowed.
fn length(field: &str, v: f64, zero: bool) -> Res<f64> {
    let low_ok = if zero { v >= 0.0 } else { v > 0.0 };
    if !(v.is_finite() && low_ok && v <= MAX_LENGTH) {
        let low = if zero { "0 ≤" } else { "0 <" };
        return Err(InputError::new(format!("{field} = {v} is out of range: allowed {low} {field} ≤ 1e9")));
    }
    Ok(v)
}

/// A probability of loss: 0 ≤ α ≤ 1.
pub fn check_alpha(field: &str, a: f64) -> Res<f64> {
    if !(0.0..=1.0).contains(&a) {
        return Err(InputError::new(format!("{field} = {a} is out of range: allowed 0 ≤ α ≤ 1")));
    }
    Ok(a)
}

/// Trials run: 1 ≤ trials ≤ 2³² (trial numbers are a 32-bit counter word).
pub fn check_trials(v: i128) -> Res<u64> {
    Ok(int_in("trials", v, 1, 1 << 32)? as u64)
}

/// The longest experiment name: it names folders such as `.NAME.shard-K-of-N.partial`.
pub const MAX_NAME: usize = 100;

fn check_name(name: &str) -> Res<()> {
    let ok = !name.is_empty()
        && name.chars().count() <= MAX_NAME
        && !name.starts_with('.')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if !ok {
        return Err(InputError::new(format!(
            "name = \"{}\" is not allowed: use 1 to {MAX_NAME} letters, digits, '-', '_' and '.', not starting with '.' (it names the output folder)",
            name.escape_debug()
        )));
    }
    Ok(())
}

/// A seed: 0 ≤ seed ≤ 2⁶³ − 1 (the largest integer a TOML file holds), from the file or the
/// command line alike.
pub fn check_seed(field: &str, v: i128) -> Res<u64> {
    Ok(int_in(field, v, 0, i64::MAX.into())? as u64)
}

/// The TOML error as one line: where, and what (toml's own message names the key).
fn toml_error(origin: &str, text: &str, e: toml::de::Error) -> InputError {
    let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    let msg = e.message().trim().replace('\n', " ");
    match line {
        Some(l) => InputError::new(format!("{origin}, line {l}: {msg}")),
        None => InputError::new(format!("{origin}: {msg}")),
    }
}

impl Experiment {
    /// Parses and validates an experiment; `origin` names it in messages, `default_name` is
    /// used when the file has no `name`.
    pub fn parse(text: &str, origin: &str, default_name: &str) -> Res<Experiment> {
        let f: FileSpec = toml::from_str(text).map_err(|e| toml_error(origin, text, e))?;
        let name = f.name.unwrap_or_else(|| default_name.to_string());
        check_name(&name)?;

        let robots =
            int_in("swarm.robots", f.swarm.robots.unwrap_or(10).into(), MIN_ROBOTS as i128, MAX_ROBOTS as i128)?
                as usize;
        let d = SwarmParams::defaults(robots);
        let spacing = length("swarm.spacing", f.swarm.spacing.unwrap_or(d.spacing), false)?;
        let swarm = SwarmParams {
            robots,
            spacing,
            gain_distance: non_negative("swarm.gain_distance", f.swarm.gain_distance.unwrap_or(d.gain_distance))?,
            gain_angle: non_negative("swarm.gain_angle", f.swarm.gain_angle.unwrap_or(d.gain_angle))?,
            dt: positive("swarm.dt", f.swarm.dt.unwrap_or(d.dt))?,
            steps: int_in("swarm.steps", f.swarm.steps.unwrap_or(d.steps as i64).into(), 1, MAX_STEPS as i128)?
                as usize,
            init_side: length("swarm.init_side", f.swarm.init_side.unwrap_or(d.init_side * spacing), false)?,
            min_separation: length(
                "swarm.min_separation",
                f.swarm.min_separation.unwrap_or(d.min_separation * spacing),
                true,
            )?,
            frame: f.swarm.frame.unwrap_or_default(),
            conceal_horizon: f
                .swarm
                .conceal_horizon
                .map(|h| int_in("swarm.conceal_horizon", h.into(), 0, u32::MAX.into()).map(|h| h as u32))
                .transpose()?,
            range: f.swarm.range.map(|r| length("swarm.range", r, false)).transpose()?,
            diverge_limit: length("swarm.diverge_limit", f.swarm.diverge_limit.unwrap_or(d.diverge_limit), false)?,
        };

        let alphas = f.channel.alpha.unwrap_or_else(|| vec![0.2, 0.5]);
        if alphas.is_empty() {
            return Err(InputError::new("channel.alpha = [] is empty: list at least one α in [0, 1]"));
        }
        for (i, &a) in alphas.iter().enumerate() {
            check_alpha(&format!("channel.alpha[{i}]"), a)?;
            if alphas[..i].contains(&a) {
                return Err(InputError::new(format!(
                    "channel.alpha[{i}] = {a} repeats an earlier value: list each α once"
                )));
            }
        }

        let schemes = match f.schemes {
            None => Scheme::ALL.to_vec(),
            Some(names) => {
                if names.is_empty() {
                    return Err(InputError::new(format!(
                        "schemes = [] is empty: list at least one of {}",
                        Scheme::names()
                    )));
                }
                let mut v: Vec<Scheme> = Vec::new();
                for (i, s) in names.iter().enumerate() {
                    let sc: Scheme = s.parse().map_err(|e| InputError::new(format!("schemes[{i}]: {e}")))?;
                    if v.contains(&sc) {
                        return Err(InputError::new(format!(
                            "schemes[{i}] = \"{s}\" is listed twice: list each scheme once"
                        )));
                    }
                    v.push(sc);
                }
                v
            }
        };

        let model = f.channel.model.unwrap_or_default();
        let burst = match (model, f.channel.burst) {
            (ChannelModel::Bernoulli, Some(_)) => {
                return Err(InputError::new(
                    "channel.burst is for model = \"gilbert-elliott\"; the Bernoulli channel has no bursts",
                ))
            }
            (ChannelModel::Bernoulli, None) => None,
            (ChannelModel::GilbertElliott, None) => {
                return Err(InputError::new(
                    "channel.burst is missing: a gilbert-elliott channel needs its mean burst length ≥ 1",
                ))
            }
            (ChannelModel::GilbertElliott, Some(b)) => {
                if !(b.is_finite() && b >= 1.0) {
                    return Err(InputError::new(format!(
                        "channel.burst = {b} is out of range: allowed 1 ≤ burst (steps)"
                    )));
                }
                for (i, &a) in alphas.iter().enumerate() {
                    if a > b / (b + 1.0) {
                        return Err(InputError::new(format!(
                            "channel.alpha[{i}] = {a} needs channel.burst ≥ {:.4} (α/(1 − α)) for a gilbert-elliott channel; burst is {b}",
                            a / (1.0 - a)
                        )));
                    }
                }
                Some(b)
            }
        };
        let channel = Channel { model, burst, noise: length("channel.noise", f.channel.noise.unwrap_or(0.0), true)? };
        let trials = check_trials(f.trials.unwrap_or(1000).into())?;
        let seed = check_seed("seed", f.seed.unwrap_or(2015).into())?;
        Ok(Experiment {
            name,
            description: f.description.unwrap_or_default(),
            trials,
            seed,
            schemes,
            channel,
            alphas,
            backend: f.backend.unwrap_or(Backend::Auto),
            precision: f.precision.unwrap_or(Precision::F32),
            out: f.out,
            swarm,
        })
    }

    /// Reads an experiment file; the name defaults to the file's stem.
    pub fn load(path: &Path) -> Res<Experiment> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(format!("cannot read experiment file {}: {e}", path.display())))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("experiment");
        Experiment::parse(&text, &path.display().to_string(), stem)
    }

    /// The embedded default experiment.
    pub fn default_experiment() -> Experiment {
        Experiment::parse(DEFAULT_EXPERIMENT, "default experiment", "default").expect("the embedded default is valid")
    }

    /// The file at `path`, or the default experiment.
    pub fn load_or_default(path: Option<&Path>) -> Res<Experiment> {
        match path {
            Some(p) => Experiment::load(p),
            None => Ok(Experiment::default_experiment()),
        }
    }

    /// Where outputs go unless the command line says otherwise.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| Path::new("results").join(&self.name))
    }

    /// What the GPU engine does not compute yet, if the experiment uses it.
    pub fn gpu_unsupported(&self) -> Option<&'static str> {
        if self.channel.model != ChannelModel::Bernoulli {
            Some("channel.model = \"gilbert-elliott\"")
        } else if self.channel.noise > 0.0 {
            Some("channel.noise")
        } else if self.swarm.conceal_horizon.is_some() {
            Some("swarm.conceal_horizon")
        } else if self.swarm.range.is_some() {
            Some("swarm.range")
        } else {
            None
        }
    }

    /// What the engines run: the cells α × scheme (α-major), every trial.
    pub fn plan(&self) -> Plan {
        let cells = self
            .alphas
            .iter()
            .flat_map(|&alpha| self.schemes.iter().map(move |&scheme| Cell::new(alpha, scheme)))
            .collect();
        Plan {
            swarm: self.swarm.clone(),
            cells,
            key: rng::key_of(self.seed),
            trials: 0..self.trials,
            channel: self.channel,
        }
    }

    /// Robot-steps of the whole experiment: the ideal twin plus one lossy run per cell.
    pub fn robot_steps(&self) -> u64 {
        let runs = 1 + (self.alphas.len() * self.schemes.len()) as u64;
        self.trials * runs * (self.swarm.steps * self.swarm.robots) as u64
    }
}
