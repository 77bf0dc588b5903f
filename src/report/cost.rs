//! `cost.csv`: what each scheme costs, as `bench --schemes --accuracy DIR` measured it into a
//! result folder, so that the report's cost claim quotes the measurement.

use crate::model::scheme::Scheme;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const FILE: &str = "cost.csv";

/// One scheme's cost: nanoseconds per concealment and per arrival (f32, one core), and the
/// words of memory a link keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchemeCost {
    #[serde(with = "scheme_name")]
    pub scheme: Scheme,
    pub ns_conceal: f64,
    pub ns_arrival: f64,
    pub words_per_link: usize,
}

mod scheme_name {
    use crate::model::scheme::Scheme;
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(s: &Scheme, ser: S) -> Result<S::Ok, S::Error> {
        ser.serialize_str(s.name())
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Scheme, D::Error> {
        String::deserialize(d)?.parse().map_err(serde::de::Error::custom)
    }
}

/// The table's bytes.
pub fn to_csv(costs: &[SchemeCost]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    costs.iter().try_for_each(|c| w.serialize(c))?;
    w.into_inner().context("writing cost.csv")
}

/// The folder's `cost.csv`, where bench wrote one.
pub fn read(dir: &Path) -> Result<Option<Vec<SchemeCost>>> {
    let path = dir.join(FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let mut r = csv::Reader::from_reader(std::io::BufReader::new(crate::read::open(&path)?));
    let rows = r.deserialize().collect::<Result<Vec<SchemeCost>, _>>();
    Ok(Some(rows.with_context(|| format!("{} does not read as a cost table", path.display()))?))
}
