//! An experiment as a TOML document: `--set KEY=VALUE` changes a key of the file before it is
//! read, and `to_toml` writes a resolved experiment back as a file (`swarmplc show`), every
//! default filled in, that reads back to the same experiment.

use super::Experiment;
use crate::error::InputError;
use crate::model::params::SwarmParams;
use crate::model::real::fmt_num;
use crate::spec::check::Res;
use crate::spec::sweep::SweepValue;
use std::str::FromStr;
use toml::{Table, Value};

/// The most dotted parts a `--set` key may have: every key of an experiment file has at most
/// 3, and a deeper one would only nest tables without end.
const MAX_KEY_DEPTH: usize = 8;

/// One `--set KEY=VALUE`: a dotted key of the experiment file and a TOML value (a bare word
/// that is not one reads as a string: `--set swarm.frame=global`).
#[derive(Clone, Debug, PartialEq)]
pub struct Set {
    path: Vec<String>,
    value: Value,
}

impl FromStr for Set {
    type Err = String;
    fn from_str(s: &str) -> Result<Set, String> {
        let bad = || format!("--set {s} is not allowed: write KEY=VALUE with a dotted key, e.g. swarm.robots=20");
        let (key, text) = s.split_once('=').ok_or_else(bad)?;
        let path: Vec<String> = key.trim().split('.').map(str::to_string).collect();
        if path.iter().any(|p| p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')) {
            return Err(bad());
        }
        if path.len() > MAX_KEY_DEPTH {
            return Err(format!(
                "--set {}…: a key has at most {MAX_KEY_DEPTH} dotted parts (the deepest is sweep.swarm.dt)",
                path[..3].join(".")
            ));
        }
        let text = text.trim();
        let parsed = toml::from_str::<Table>(&format!("v = {text}")).ok().and_then(|mut t| t.remove("v"));
        // A bare word is a string (`--set swarm.frame=global`); what starts as a number, a
        // list, a table or a quoted string must be one.
        let meant_toml = text.starts_with(|c: char| c.is_ascii_digit() || "+-[{\"'".contains(c));
        let value = match parsed {
            Some(v) => v,
            None if meant_toml => {
                let integer = text.trim_start_matches(['+', '-']).bytes().all(|b| b.is_ascii_digit());
                return Err(if integer {
                    format!("{text} is out of range: a whole number is −2^63 … 2^63 − 1")
                } else {
                    format!("{text} is not a TOML value (quote a string: KEY=\"…\")")
                });
            }
            None => Value::String(text.to_string()),
        };
        Ok(Set { path, value })
    }
}

impl std::fmt::Display for Set {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.key(), self.value)
    }
}

impl Set {
    /// The dotted key it sets.
    pub fn key(&self) -> String {
        self.path.join(".")
    }

    /// Whether it sets what the experiment is called or how it is described, not what it runs.
    pub fn is_label(&self) -> bool {
        matches!(self.key().as_str(), "name" | "description")
    }

    /// Sets the key in `doc`, making the tables on its way.
    pub fn apply(&self, doc: &mut Table) -> Res<()> {
        let (last, tables) = self.path.split_last().expect("a key has a name");
        let mut t = doc;
        for (k, name) in tables.iter().enumerate() {
            let entry = t.entry(name.clone()).or_insert_with(|| Value::Table(Table::new()));
            t = entry.as_table_mut().ok_or_else(|| {
                InputError::new(format!("--set {}: {} is not a table", self.path.join("."), self.path[..=k].join(".")))
            })?;
        }
        t.insert(last.clone(), self.value.clone());
        Ok(())
    }
}

/// The keys whose values are whole numbers.
fn integer_key(key: &str) -> bool {
    matches!(key, "robots" | "steps" | "conceal_horizon")
}

fn value_of(key: &str, v: &SweepValue) -> Value {
    match v {
        SweepValue::Num(x) if integer_key(key) => Value::Integer(*x as i64),
        SweepValue::Num(x) => Value::Float(*x),
        SweepValue::Text(s) => Value::String(s.clone()),
    }
}

/// The lengths whose default follows the swarm (MODEL.md §1): (the swarm's value, the value
/// its robots and spacing derive).
type Derived = fn(&SwarmParams) -> (f64, f64);
const DERIVED: [(&str, Derived); 2] = [
    ("init_side", |s| (s.init_side, SwarmParams::defaults(s.robots).init_side * s.spacing)),
    ("min_separation", |s| (s.min_separation, SwarmParams::defaults(s.robots).min_separation * s.spacing)),
];

/// Whether `key` is left out of the file so that each point derives it: where it differs
/// between points and every point has its derived default (a sweep over robots moves
/// init_side with it). Where all points share one value, writing it reproduces them.
fn stays_derived(exp: &Experiment, key: &str, derived: Derived) -> bool {
    let swept = exp.sweep.iter().any(|a| a.column() == key);
    let values: Vec<(f64, f64)> = exp.points.iter().map(|p| derived(&p.swarm)).collect();
    !swept && values.iter().any(|v| v.0 != values[0].0) && values.iter().all(|v| v.0 == v.1)
}

/// The points as comments: their numbers (`trace --point`) and what each resolves to where a
/// sweep moves a key that the file does not list.
fn point_comments(exp: &Experiment) -> String {
    if exp.sweep.is_empty() {
        return String::new();
    }
    let mut out = String::from("\n# The points, as trace --point numbers them:\n");
    for (k, p) in exp.points.iter().enumerate() {
        let values: Vec<String> = exp.sweep.iter().zip(&p.values).map(|(a, v)| format!("{} = {v}", a.key)).collect();
        let s = &p.swarm;
        out += &format!(
            "#   {k}: {} (steps = {}, init_side = {}, min_separation = {})\n",
            values.join(", "),
            s.steps,
            fmt_num(s.init_side),
            fmt_num(s.min_separation)
        );
    }
    out
}

/// The experiment as an experiment file.
pub fn to_toml(exp: &Experiment) -> String {
    let mut doc = Table::new();
    let s = |x: &str| Value::String(x.to_string());
    doc.insert("name".into(), s(&exp.name));
    doc.insert("description".into(), s(&exp.description));
    doc.insert("trials".into(), Value::Integer(exp.trials as i64));
    doc.insert("seed".into(), Value::Integer(exp.seed as i64));
    doc.insert("schemes".into(), Value::Array(exp.schemes.iter().map(|x| s(x.name())).collect()));
    if !exp.definitions.is_empty() {
        doc.insert("scheme".into(), Value::Table(crate::spec::schemes::to_toml(&exp.definitions)));
    }
    doc.insert("backend".into(), s(exp.backend.name()));
    doc.insert("precision".into(), s(exp.precision.name()));
    if let Some(out) = &exp.out {
        doc.insert("out".into(), s(&out.display().to_string()));
    }
    let w = &exp.swarm;
    let mut swarm = Table::new();
    swarm.insert("robots".into(), Value::Integer(w.robots as i64));
    for (k, v) in
        [("spacing", w.spacing), ("gain_distance", w.gain_distance), ("gain_angle", w.gain_angle), ("dt", w.dt)]
    {
        swarm.insert(k.into(), Value::Float(v));
    }
    match w.duration {
        Some(t) => swarm.insert("duration".into(), Value::Float(t)),
        None => swarm.insert("steps".into(), Value::Integer(w.steps as i64)),
    };
    for (key, derived) in DERIVED {
        if !stays_derived(exp, key, derived) {
            swarm.insert(key.into(), Value::Float(derived(w).0));
        }
    }
    swarm.insert("frame".into(), s(w.frame.name()));
    if let Some(h) = w.conceal_horizon {
        swarm.insert("conceal_horizon".into(), Value::Integer(h.into()));
    }
    if let Some(r) = w.range {
        swarm.insert("range".into(), Value::Float(r));
    }
    swarm.insert("diverge_limit".into(), Value::Float(w.diverge_limit));
    doc.insert("swarm".into(), Value::Table(swarm));
    let c = &exp.channel;
    let mut channel = Table::new();
    channel.insert("model".into(), s(c.model.name()));
    channel.insert("alpha".into(), Value::Array(exp.alphas.iter().map(|&a| Value::Float(a)).collect()));
    if let Some((key, v)) = c.model.parameter() {
        channel.insert(key.into(), Value::Float(v));
    }
    channel.insert("noise".into(), Value::Float(c.noise));
    doc.insert("channel".into(), Value::Table(channel));
    if !exp.sweep.is_empty() {
        let mut sweep = Table::new();
        for axis in &exp.sweep {
            let (section, key) = axis.key.split_once('.').expect("section.key");
            let t = sweep.entry(section.to_string()).or_insert_with(|| Value::Table(Table::new()));
            let values = axis.values.iter().map(|v| value_of(key, v)).collect();
            t.as_table_mut().expect("a table").insert(key.into(), Value::Array(values));
        }
        doc.insert("sweep".into(), Value::Table(sweep));
    }
    if !exp.report.is_default() {
        let report = toml::Table::try_from(&exp.report).expect("[report] serialises");
        doc.insert("report".into(), Value::Table(report));
    }
    toml::to_string(&doc).expect("a TOML table serialises") + &point_comments(exp)
}
