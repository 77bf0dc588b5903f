//! `[report]`: how the statistics are shown, which the run's numbers do not depend on: the
//! figures' look and the pairs the regime maps draw.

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
}

impl ReportSpec {
    pub fn is_default(&self) -> bool {
        *self == ReportSpec::default()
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
