//! `[report]`: how the statistics are shown and judged, which the run's trials do not depend on:
//! the figures' look, the pairs the regime maps draw, the margins of practical equivalence and
//! the family that Holm's adjustment is taken over.

use crate::model::scheme::Scheme;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// How figures are sized: for a screen (pixels, a title, the legend beside), or for an IEEE
/// two-column paper (points: one panel 3.5 in wide, small multiples at most 7.16 in, no text
/// under 7 pt, no title, the legend beneath). `report::plot` holds the sizes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Look {
    #[default]
    Screen,
    Paper,
}

/// The experiment file's `[report]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportSpec {
    /// The figures' look (`--figures` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figures: Option<Look>,
    /// The pairs of schemes the regime maps draw, in this order (empty: every pair).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        serialize_with = "pair_names",
        deserialize_with = "pair_parse"
    )]
    pub pairs: Vec<(Scheme, Scheme)>,
    /// Differences smaller than these are of no practical consequence (`report::claims`).
    #[serde(default, skip_serializing_if = "Margins::is_default")]
    pub margin: Margins,
    /// The interval half-width a claim should be resolved to, per metric in its unit (None:
    /// the half-width that would decide it, `report::claims::trials_to_decide`).
    #[serde(default, skip_serializing_if = "Margins::is_default")]
    pub precision: Margins,
    /// What a Holm family holds (`--set report.family=experiment`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<Family>,
}

/// The margins of practical equivalence, per metric; None takes the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// On l_mean, in d_u.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_mean: Option<f64>,
    /// On the restricted mean time to convergence, in seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence: Option<f64>,
}

/// A tenth of the 0.05 d_u within which a swarm counts as formed (MODEL.md §5): a difference
/// in l_mean below it cannot change whether, or when, a swarm is called formed.
pub const DEFAULT_MARGIN_L_MEAN: f64 = 0.005;
/// One second: ten steps of the paper's dt = 0.1 s, under 5 % of its 21 s horizon, and finer
/// than the paper's figures resolve a time to form.
pub const DEFAULT_MARGIN_CONVERGENCE: f64 = 1.0;

impl Margins {
    pub fn is_default(&self) -> bool {
        *self == Margins::default()
    }

    pub fn l_mean(&self) -> f64 {
        self.l_mean.unwrap_or(DEFAULT_MARGIN_L_MEAN)
    }

    pub fn convergence(&self) -> f64 {
        self.convergence.unwrap_or(DEFAULT_MARGIN_CONVERGENCE)
    }
}

/// Holm's family: the comparisons of one point and α (each α answers its own question), or
/// every comparison of the experiment of the same kind (a sweep's pairs, or its claims).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    #[default]
    Alpha,
    Experiment,
}

impl ReportSpec {
    pub fn is_default(&self) -> bool {
        *self == ReportSpec::default()
    }

    pub fn family(&self) -> Family {
        self.family.unwrap_or_default()
    }
}

fn pair_names<S: Serializer>(v: &[(Scheme, Scheme)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|(a, b)| [a.name(), b.name()]))
}

fn pair_parse<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(Scheme, Scheme)>, D::Error> {
    let names: Vec<[String; 2]> = Deserialize::deserialize(d)?;
    let parse = |n: &String| n.parse::<Scheme>().map_err(serde::de::Error::custom);
    names.iter().map(|[a, b]| Ok((parse(a)?, parse(b)?))).collect()
}
