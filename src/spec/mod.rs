//! Experiment files: parse, fill in MODEL.md §1's defaults, validate with one clear line per
//! problem naming the field and what is allowed. `check` holds the field checks, `sweep` the
//! `[sweep]` table, `document` the `--set` overrides and the TOML form `show` prints.

pub mod check;
pub mod document;
pub mod report;
pub mod schemes;
pub mod sweep;

use crate::engine::Backend;
use crate::error::InputError;
use crate::model::channel::{Channel, ChannelModel, MODEL_NAMES};
use crate::model::params::{Frame, SwarmParams};
use crate::model::plan::{Cell, Plan, Point};
use crate::model::real::{fmt_num, Precision};
use crate::model::rng;
use crate::model::scheme::Scheme;
use check::{
    check_alpha, check_name, check_seed, check_trials, int_in, length, non_negative, positive, Res, MAX_ROBOTS,
    MAX_STEPS, MIN_ROBOTS,
};
use document::Set;
use report::{Family, Look, Margins, ReportSpec};
use serde::{Deserialize, Serialize, Serializer};
use std::path::{Path, PathBuf};
use sweep::{Axis, SweepPoint};

/// The experiment `swarmplc run` runs without a file: both paper α, every scheme.
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../experiments/default.toml");

/// A validated experiment: everything a run needs, defaults resolved. Its JSON form (in every
/// manifest, checkpoint and accumulators file) reads back to the same experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    pub trials: u64,
    pub seed: u64,
    /// The file's own schemes (`[scheme.NAME]`), in its order, listed in `schemes` or not.
    /// Before `schemes`: reading them back defines them, so that the names after resolve.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        serialize_with = "schemes::serialize",
        deserialize_with = "schemes::deserialize",
        rename = "scheme"
    )]
    pub definitions: Vec<Scheme>,
    #[serde(serialize_with = "scheme_names", deserialize_with = "scheme_parse")]
    pub schemes: Vec<Scheme>,
    /// The channel and swarm as the file gives them, before any sweep.
    pub channel: Channel,
    pub alphas: Vec<f64>,
    pub backend: Backend,
    pub precision: Precision,
    pub out: Option<PathBuf>,
    pub swarm: SwarmParams,
    /// The swept keys, in the order the file lists them (none without `[sweep]`).
    pub sweep: Vec<Axis>,
    /// Every combination of the swept values, resolved (the base alone without a sweep).
    pub points: Vec<SweepPoint>,
    /// How the report shows the statistics (absent before 0.4: the defaults).
    #[serde(default, skip_serializing_if = "ReportSpec::is_default")]
    pub report: ReportSpec,
}

fn scheme_names<S: Serializer>(v: &[Scheme], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| x.name()))
}

fn scheme_parse<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Scheme>, D::Error> {
    let names: Vec<String> = Deserialize::deserialize(d)?;
    names.iter().map(|n| n.parse().map_err(serde::de::Error::custom)).collect()
}

/// The name of the experiment `name` with the overrides `changes` ("KEY=VALUE", in order):
/// "default-alpha-0.3" for `--set channel.alpha=0.3` (each key's last part and its value, other
/// characters as '_'), or, where that would pass the name's length, the first 8 hex digits of the
/// SHA-256 of the overrides, "default-set-1a2b3c4d".
fn changed_name(name: &str, changes: &[String]) -> String {
    let part = |c: &String| {
        let (key, value) = c.split_once('=').unwrap_or((c, ""));
        let value: String =
            value.chars().map(|ch| if ch.is_ascii_alphanumeric() || ch == '.' { ch } else { '_' }).collect();
        let value = value.split('_').filter(|s| !s.is_empty()).collect::<Vec<_>>().join("_");
        format!("{}-{value}", key.rsplit('.').next().unwrap_or(key))
    };
    let readable = format!("{name}-{}", changes.iter().map(part).collect::<Vec<_>>().join("-"));
    if readable.chars().count() <= check::MAX_NAME && check_name(&readable).is_ok() {
        return readable;
    }
    use sha2::Digest;
    let hash = sha2::Sha256::digest(changes.join("\n").as_bytes());
    let hex: String = hash[..4].iter().map(|b| format!("{b:02x}")).collect();
    let stem: String = name.chars().take(check::MAX_NAME - 13).collect();
    format!("{stem}-set-{hex}")
}

/// A list key that also takes one value: `alpha = 0.3` is `alpha = [0.3]`.
fn one_or_many<'de, D: serde::Deserializer<'de>, T: serde::de::DeserializeOwned>(
    d: D,
) -> Result<Option<Vec<T>>, D::Error> {
    let v = toml::Value::deserialize(d)?;
    let list = match v {
        toml::Value::Array(_) => v,
        one => toml::Value::Array(vec![one]),
    };
    Vec::<T>::deserialize(list).map(Some).map_err(serde::de::Error::custom)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: Option<String>,
    description: Option<String>,
    trials: Option<i64>,
    seed: Option<i64>,
    #[serde(default, deserialize_with = "one_or_many")]
    schemes: Option<Vec<String>>,
    #[serde(default)]
    scheme: Option<toml::Table>,
    backend: Option<Backend>,
    precision: Option<Precision>,
    out: Option<PathBuf>,
    #[serde(default)]
    swarm: FileSwarm,
    #[serde(default)]
    channel: FileChannel,
    #[serde(default)]
    sweep: Option<toml::Table>,
    #[serde(default)]
    report: FileReport,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileReport {
    figures: Option<String>,
    pairs: Option<Vec<Vec<String>>>,
    margin: Option<FileMargin>,
    precision: Option<FileMargin>,
    family: Option<String>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileMargin {
    l_mean: Option<f64>,
    convergence: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileSwarm {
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
    duration: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileChannel {
    model: Option<String>,
    #[serde(default, deserialize_with = "one_or_many")]
    alpha: Option<Vec<f64>>,
    burst: Option<f64>,
    noise: Option<f64>,
}

/// The TOML error as one line: where, and what (toml's own message names the key).
fn toml_error(origin: &str, text: Option<&str>, e: toml::de::Error) -> InputError {
    let line = text.zip(e.span()).map(|(t, s)| t[..s.start.min(t.len())].matches('\n').count() + 1);
    let msg = plain(e.message().trim()).replace('\n', " ");
    match line {
        Some(l) => InputError::new(format!("{origin}, line {l}: {msg}")),
        None => InputError::new(format!("{origin}: {msg}")),
    }
}

/// serde's message in the words of an experiment file: "got a whole number (3), expected a
/// table", not "invalid type: integer `3`, expected struct FileSwarm".
pub(crate) fn plain(msg: &str) -> String {
    let Some(rest) = msg.strip_prefix("invalid type: ") else {
        return msg.replace("unknown field", "unknown key").replace("unknown variant", "unknown value");
    };
    let (got, want) = rest.split_once(", expected ").unwrap_or((rest, ""));
    let value = got.split('`').nth(1).map(|v| format!(" ({v})")).unwrap_or_default();
    let got = match got.split([' ', '`']).next().unwrap_or("") {
        "integer" => "a whole number",
        "floating" => "a number",
        "string" => "a string",
        "boolean" => "true or false",
        "sequence" => "a list",
        "map" => "a table",
        _ => "a value of another kind",
    };
    let value = if value.is_empty() {
        rest.split('"').nth(1).map(|v| format!(" (\"{v}\")")).unwrap_or_default()
    } else {
        value
    };
    let want = match want {
        w if w.starts_with("struct ") || w == "a map" => "a table",
        "i64" | "u64" | "i32" | "u32" | "usize" => "a whole number",
        "f64" | "f32" => "a number",
        "a sequence" => "a list [ … ]",
        "a boolean" => "true or false",
        w if w.contains("string") => "a quoted string",
        "" => "another kind of value",
        w => w,
    };
    format!("got {got}{value}, expected {want}")
}

/// `[swarm]` with MODEL.md §1's defaults, checked.
pub(crate) fn swarm_params(f: &FileSwarm) -> Res<SwarmParams> {
    let robots =
        int_in("swarm.robots", f.robots.unwrap_or(10).into(), MIN_ROBOTS as i128, MAX_ROBOTS as i128)? as usize;
    let d = SwarmParams::defaults(robots);
    let spacing = length("swarm.spacing", f.spacing.unwrap_or(d.spacing), false)?;
    let dt = positive("swarm.dt", f.dt.unwrap_or(d.dt))?;
    let steps = match (f.steps, f.duration) {
        (Some(_), Some(_)) => {
            return Err(InputError::new(
                "swarm.steps and swarm.duration are both given: give one (steps = duration / dt)",
            ))
        }
        (_, Some(t)) => steps_of(positive("swarm.duration", t)?, dt)?,
        (s, None) => int_in("swarm.steps", s.unwrap_or(d.steps as i64).into(), 1, MAX_STEPS as i128)? as usize,
    };
    Ok(SwarmParams {
        robots,
        spacing,
        gain_distance: non_negative("swarm.gain_distance", f.gain_distance.unwrap_or(d.gain_distance))?,
        gain_angle: non_negative("swarm.gain_angle", f.gain_angle.unwrap_or(d.gain_angle))?,
        dt,
        steps,
        init_side: length("swarm.init_side", f.init_side.unwrap_or(d.init_side * spacing), false)?,
        min_separation: length("swarm.min_separation", f.min_separation.unwrap_or(d.min_separation * spacing), true)?,
        frame: f.frame.unwrap_or_default(),
        conceal_horizon: f
            .conceal_horizon
            .map(|h| int_in("swarm.conceal_horizon", h.into(), 0, u32::MAX.into()).map(|h| h as u32))
            .transpose()?,
        range: f.range.map(|r| length("swarm.range", r, false)).transpose()?,
        diverge_limit: length("swarm.diverge_limit", f.diverge_limit.unwrap_or(d.diverge_limit), false)?,
        duration: f.duration,
    })
}

/// The steps of `duration` seconds at `dt`: a whole number of them, 1 ..= MAX_STEPS.
fn steps_of(duration: f64, dt: f64) -> Res<usize> {
    let k = (duration / dt).round();
    if !(1.0..=MAX_STEPS as f64).contains(&k) {
        return Err(InputError::new(format!(
            "swarm.duration = {duration} is out of range at dt = {dt}: allowed dt ≤ duration ≤ {MAX_STEPS} × dt"
        )));
    }
    if (k * dt - duration).abs() > 1e-9 * duration {
        let below = (duration / dt).floor().max(1.0);
        let near = |k: f64| crate::model::real::fmt_num(k * dt);
        return Err(InputError::new(format!(
            "swarm.duration = {duration} is not a whole number of steps of dt = {dt}: allowed a multiple of dt, \
             e.g. {} or {}",
            near(below),
            near(below + 1.0)
        )));
    }
    Ok(k as usize)
}

/// `[channel]` but its α, checked against the α list.
pub(crate) fn channel(f: &FileChannel, alphas: &[f64]) -> Res<Channel> {
    let name = f.model.as_deref().unwrap_or(MODEL_NAMES[0]);
    let model = match (name, f.burst) {
        ("bernoulli", Some(_)) => {
            return Err(InputError::new(
                "channel.burst is for model = \"gilbert-elliott\"; the Bernoulli channel has no bursts",
            ))
        }
        ("bernoulli", None) => ChannelModel::Bernoulli,
        ("gilbert-elliott", None) => {
            return Err(InputError::new(
                "channel.burst is missing: a gilbert-elliott channel needs its mean burst length ≥ 1",
            ))
        }
        ("gilbert-elliott", Some(b)) => {
            if !(b.is_finite() && b >= 1.0) {
                return Err(InputError::new(format!("channel.burst = {b} is out of range: allowed 1 ≤ burst (steps)")));
            }
            for (i, &a) in alphas.iter().enumerate() {
                if a > b / (b + 1.0) {
                    return Err(InputError::new(format!(
                        "channel.alpha[{i}] = {a} needs channel.burst ≥ {:.4} (α/(1 − α)) for a gilbert-elliott channel; burst is {b}",
                        a / (1.0 - a)
                    )));
                }
            }
            ChannelModel::GilbertElliott { burst: b }
        }
        // Any other name, MODEL_NAMES' own included until its model has an arm here.
        (m, _) => {
            return Err(InputError::new(format!(
                "channel.model = \"{m}\" is unknown: allowed {}",
                MODEL_NAMES.map(|n| format!("\"{n}\"")).join(", ")
            )))
        }
    };
    Ok(Channel { model, noise: length("channel.noise", f.noise.unwrap_or(0.0), true)? })
}

fn alphas(f: &FileChannel) -> Res<Vec<f64>> {
    let mut alphas = f.alpha.clone().unwrap_or_else(|| vec![0.2, 0.5]);
    if alphas.is_empty() {
        return Err(InputError::new("channel.alpha = [] is empty: list at least one α in [0, 1]"));
    }
    for i in 0..alphas.len() {
        let a = check_alpha(&format!("channel.alpha[{i}]"), alphas[i])?;
        alphas[i] = a;
        if alphas[..i].contains(&a) {
            return Err(InputError::new(format!(
                "channel.alpha[{i}] = {a} repeats an earlier value: list each α once"
            )));
        }
    }
    Ok(alphas)
}

/// The schemes a file lists (without a list: every built-in, then the file's own).
fn schemes(names: Option<Vec<String>>, defined: &[Scheme]) -> Res<Vec<Scheme>> {
    let Some(names) = names else { return Ok(Scheme::ALL.iter().chain(defined).copied().collect()) };
    let allowed = || Scheme::ALL.iter().chain(defined).map(|s| s.name()).collect::<Vec<_>>().join(", ");
    if names.is_empty() {
        return Err(InputError::new(format!("schemes = [] is empty: list at least one of {}", allowed())));
    }
    let mut v: Vec<Scheme> = Vec::new();
    for (i, s) in names.iter().enumerate() {
        let sc = Scheme::ALL.iter().chain(defined).find(|x| x.name() == s).copied().ok_or_else(|| {
            InputError::new(format!(
                "schemes[{i}]: unknown scheme \"{s}\"; allowed: {} (or define it in a [scheme.{s}] table)",
                allowed()
            ))
        })?;
        if v.contains(&sc) {
            return Err(InputError::new(format!("schemes[{i}] = \"{s}\" is listed twice: list each scheme once")));
        }
        v.push(sc);
    }
    Ok(v)
}

/// "n = 10 robots", or the range a sweep gives them.
fn describe_robots(points: &[SweepPoint]) -> String {
    let (lo, hi) = points.iter().fold((usize::MAX, 0), |(a, b), p| (a.min(p.swarm.robots), b.max(p.swarm.robots)));
    if lo == hi {
        format!("n = {lo} robots")
    } else {
        format!("n = {lo} to {hi} robots")
    }
}

/// `[report]`, its pairs checked against the experiment's schemes.
/// `[report] SECTION`'s values per metric, each finite and ≥ 0 (> 0 where `positive`);
/// `allowed` says so in a refusal.
fn per_metric(section: &str, m: Option<&FileMargin>, positive: bool, allowed: &str) -> Res<Margins> {
    let check = |name: &str, v: Option<f64>| match v {
        Some(x) if !(x.is_finite() && (x > 0.0 || !positive && x == 0.0)) => {
            Err(InputError::new(format!("report.{section}.{name} = {x} is not allowed: {allowed}")))
        }
        _ => Ok(v),
    };
    Ok(Margins {
        l_mean: check("l_mean", m.and_then(|m| m.l_mean))?,
        convergence: check("convergence", m.and_then(|m| m.convergence))?,
    })
}

fn report_spec(f: &FileReport, schemes: &[Scheme]) -> Res<ReportSpec> {
    let mut pairs = Vec::new();
    for (i, names) in f.pairs.iter().flatten().enumerate() {
        let field = format!("report.pairs[{i}]");
        let [a, b] = names.as_slice() else {
            return Err(InputError::new(format!("{field} must name two schemes, e.g. [\"ee\", \"eef\"]")));
        };
        let scheme = |n: &String| -> Res<Scheme> {
            schemes.iter().find(|s| s.name() == n).copied().ok_or_else(|| {
                InputError::new(format!(
                    "{field}: {n} is not one of the experiment's schemes ({})",
                    schemes.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
                ))
            })
        };
        let pair = (scheme(a)?, scheme(b)?);
        if pair.0 == pair.1 {
            return Err(InputError::new(format!("{field} = [\"{a}\", \"{b}\"] pairs a scheme with itself: name two")));
        }
        if pairs.iter().any(|&(x, y)| (x, y) == pair || (y, x) == pair) {
            return Err(InputError::new(format!(
                "{field} = [\"{a}\", \"{b}\"] repeats an earlier pair: list each once"
            )));
        }
        pairs.push(pair);
    }
    if f.pairs.as_ref().is_some_and(Vec::is_empty) {
        return Err(InputError::new(
            "report.pairs = [] is empty: list pairs such as [[\"ee\", \"eef\"]], or leave it out for every pair",
        ));
    }
    let figures = match f.figures.as_deref() {
        None => None,
        Some("screen") => Some(Look::Screen),
        Some("paper") => Some(Look::Paper),
        Some(other) => {
            return Err(InputError::new(format!(
                "report.figures = \"{other}\" is not allowed: \"screen\" or \"paper\""
            )))
        }
    };
    let margin = per_metric("margin", f.margin.as_ref(), false, "a finite number ≥ 0 (0: no equivalence verdicts)")?;
    let precision = per_metric(
        "precision",
        f.precision.as_ref(),
        true,
        "a finite number > 0 (the interval half-width to resolve, in the metric's unit)",
    )?;
    let family = match f.family.as_deref() {
        None => None,
        Some("alpha") => Some(Family::Alpha),
        Some("experiment") => Some(Family::Experiment),
        Some(other) => {
            return Err(InputError::new(format!(
                "report.family = \"{other}\" is not allowed: \"alpha\" (Holm within each point and α) or \"experiment\" (one family per kind over the whole experiment)"
            )))
        }
    };
    Ok(ReportSpec { figures, pairs, margin, precision, family })
}

impl Experiment {
    /// L_div as the report's text gives it: "100 d_u", or the swept values where a sweep sets
    /// it per point.
    pub fn diverge_limit_words(&self) -> String {
        match self.sweep.iter().find(|a| a.key == "swarm.diverge_limit") {
            Some(a) => format!(
                "its point's limit ({} d_u, swept)",
                a.values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
            ),
            None => format!("{} d_u", crate::model::real::fmt_num(self.swarm.diverge_limit)),
        }
    }

    /// Parses and validates an experiment; `origin` names it in messages, `default_name` is
    /// used when the file has no `name`.
    pub fn parse(text: &str, origin: &str, default_name: &str) -> Res<Experiment> {
        Experiment::parse_with(text, origin, default_name, &[])
    }

    /// `parse` with `--set KEY=VALUE` overrides applied to the file first.
    pub fn parse_with(text: &str, origin: &str, default_name: &str, sets: &[Set]) -> Res<Experiment> {
        let mut doc: toml::Table = toml::from_str(text).map_err(|e| toml_error(origin, Some(text), e))?;
        let file_doc = doc.clone();
        sets.iter().try_for_each(|s| s.apply(&mut doc))?;
        // From the text when it is all there is, so that messages can say the line.
        let f: FileSpec = if sets.is_empty() {
            toml::from_str(text).map_err(|e| toml_error(origin, Some(text), e))?
        } else {
            doc.clone().try_into().map_err(|e| {
                // The first --set after which the file no longer reads is the one to name.
                let reads = |k: usize| {
                    let mut d = file_doc.clone();
                    sets[..k].iter().all(|s| s.apply(&mut d).is_ok()) && d.try_into::<FileSpec>().is_ok()
                };
                let culprit = (1..=sets.len()).find(|&k| !reads(k));
                let origin = culprit.map_or(format!("{origin} with --set"), |k| format!("--set {}", sets[k - 1]));
                toml_error(&origin, None, e)
            })?
        };
        let name = f.name.unwrap_or_else(|| default_name.to_string());
        check_name(&name)?;
        let changes: Vec<String> = sets.iter().filter(|s| !s.is_label()).map(|s| s.to_string()).collect();
        // What --set made of the file is another experiment: it goes to another folder.
        let name = if changes.is_empty() || sets.iter().any(|s| s.key() == "name") {
            name
        } else {
            changed_name(&name, &changes)
        };
        let swarm = swarm_params(&f.swarm)?;
        let alphas = alphas(&f.channel)?;
        let definitions = schemes::definitions(f.scheme.as_ref())?;
        let schemes = schemes(f.schemes, &definitions)?;
        let channel = channel(&f.channel, &alphas)?;
        let trials = check_trials(f.trials.unwrap_or(1000).into())?;
        let seed = check_seed("seed", f.seed.unwrap_or(2015).into())?;
        let (sweep, points) = sweep::points(f.sweep.as_ref(), &doc, &alphas, (&swarm, &channel))?;
        let report = report_spec(&f.report, &schemes)?;
        let mut description = f.description.unwrap_or_default();
        if !changes.is_empty() && !sets.iter().any(|s| s.key() == "description") {
            // The file's words describe the file, not what --set made of it.
            description = format!(
                "{}, {} steps of T = {} s, alpha {}, {} schemes: {origin} with --set {}",
                describe_robots(&points),
                swarm.steps,
                fmt_num(swarm.dt),
                alphas.iter().map(|&a| fmt_num(a)).collect::<Vec<_>>().join(", "),
                schemes.len(),
                changes.join(" --set ")
            );
        }
        Ok(Experiment {
            name,
            description,
            trials,
            seed,
            definitions,
            schemes,
            channel,
            alphas,
            backend: f.backend.unwrap_or(Backend::Auto),
            precision: f.precision.unwrap_or(Precision::F32),
            out: f.out,
            swarm,
            sweep,
            points,
            report,
        })
    }

    /// Reads an experiment file (with `--set` overrides); the name defaults to the file's stem.
    pub fn load(path: &Path, sets: &[Set]) -> Res<Experiment> {
        let text = crate::read::text(path, crate::read::EXPERIMENT_BYTES, "an experiment file")?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("experiment");
        Experiment::parse_with(&text, &path.display().to_string(), stem, sets)
    }

    /// The embedded default experiment.
    pub fn default_experiment() -> Experiment {
        Experiment::parse(DEFAULT_EXPERIMENT, "default experiment", "default").expect("the embedded default is valid")
    }

    /// The file at `path`, or the default experiment, with `--set` overrides.
    pub fn load_or_default(path: Option<&Path>, sets: &[Set]) -> Res<Experiment> {
        match path {
            Some(p) => Experiment::load(p, sets),
            None => Experiment::parse_with(DEFAULT_EXPERIMENT, "default experiment", "default", sets),
        }
    }

    /// The scheme a command line names: a built-in, or one the file defines.
    pub fn scheme_named(&self, field: &str, name: &str) -> Res<Scheme> {
        let known = || Scheme::ALL.iter().chain(&self.definitions);
        known().find(|s| s.name() == name).copied().ok_or_else(|| {
            let all: Vec<&str> = known().map(|s| s.name()).collect();
            InputError::new(format!(
                "{field}: unknown scheme \"{name}\"; allowed: {} (a scheme of your own: define it in the experiment file's [scheme.{name}])",
                all.join(", ")
            ))
        })
    }

    /// Where outputs go unless the command line says otherwise.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| Path::new("results").join(&self.name))
    }

    /// What the engines run: the cells point × α × scheme (point-major, then α), every trial.
    pub fn plan(&self) -> Plan {
        let points = self.points.iter().map(|p| Point { swarm: p.swarm.clone(), channel: p.channel }).collect();
        let cells = (0..self.points.len())
            .flat_map(|p| {
                self.alphas
                    .iter()
                    .flat_map(move |&alpha| self.schemes.iter().map(move |&scheme| Cell::at(p, alpha, scheme)))
            })
            .collect();
        Plan { points, cells, key: rng::key_of(self.seed), trials: 0..self.trials }
    }

    /// Robot-steps of the whole experiment: per point its ideal twin plus one lossy run per cell.
    pub fn robot_steps(&self) -> u64 {
        self.plan().robot_steps()
    }
}
