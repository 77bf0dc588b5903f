//! `[scheme.NAME]` tables: the user's own schemes (docs/schemes.md), compiled and checked at
//! load, and their form in an experiment's JSON (a table of `needs` and `predict` per name).

use crate::error::InputError;
use crate::model::program::{Program, ProgramError};
use crate::model::scheme::{Scheme, UserScheme};
use crate::spec::check::Res;
use serde::{Deserialize, Serialize, Serializer};

/// The longest scheme name.
pub const MAX_NAME: usize = 32;

/// One `[scheme.NAME]` table as the file writes it.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FileScheme {
    /// Samples the program reads (1 to 4); without it, as many as its oldest `x` needs.
    needs: Option<i64>,
    predict: Option<String>,
}

fn check_name(name: &str) -> Res<()> {
    let field = format!("scheme.{name}");
    if Scheme::ALL.iter().any(|s| s.name() == name) || name == "all" {
        return Err(InputError::new(format!(
            "{field}: \"{name}\" is a built-in scheme's name (or `all`): give yours another name"
        )));
    }
    let first = name.chars().next().is_some_and(|c| c.is_ascii_lowercase());
    let rest = name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-');
    if !first || !rest || name.len() > MAX_NAME {
        return Err(InputError::new(format!(
            "{field}: a scheme's name is a lower-case letter, then letters, digits, `_` or `-`, at most {MAX_NAME} characters"
        )));
    }
    Ok(())
}

/// The program error as the one line a user reads first, then the line and a caret.
fn program_error(field: &str, source: &str, e: ProgramError) -> InputError {
    let (line, excerpt) = e.render(source);
    InputError::new(format!("{field}, {line}")).with_excerpt(excerpt)
}

/// The scheme `[scheme.NAME]` defines, the `look`-th of the file's.
pub fn define(name: &str, f: &FileScheme, look: usize) -> Res<Scheme> {
    check_name(name)?;
    let field = format!("scheme.{name}");
    let Some(source) = &f.predict else {
        return Err(InputError::new(format!(
            "{field}: no predict: give the program, e.g. predict = \"x3 + (x3 - x2)\""
        )));
    };
    let needs = match f.needs {
        Some(n) => usize::try_from(n).ok().filter(|n| (1..=4).contains(n)).ok_or_else(|| {
            InputError::new(format!(
                "{field}.needs = {n} is out of range: allowed 1 ≤ needs ≤ 4 (samples x3, x2, x1, x0)"
            ))
        })?,
        None => oldest_read(source).map_err(|e| program_error(&format!("{field}.predict"), source, e))?,
    };
    let program = Program::compile(source, needs).map_err(|e| program_error(&format!("{field}.predict"), source, e))?;
    if let Err(e) = crate::engine::gpu::shader::validate_user(&program) {
        return Err(InputError::new(format!("{field}.predict: its WGSL does not validate: {e}")));
    }
    Ok(UserScheme::define(name, program, look))
}

/// The samples a program reads when `needs` is not given: down to its oldest `x`.
fn oldest_read(source: &str) -> Result<usize, ProgramError> {
    let program = Program::compile(source, 4)?;
    let oldest = program.nodes.nodes.iter().filter_map(|n| match n {
        crate::model::program::check::Node::Sample(s) => Some(*s),
        _ => None,
    });
    Ok(4 - oldest.min().unwrap_or(3))
}

/// Every `[scheme.NAME]` of a file, in its order.
pub fn definitions(tables: Option<&toml::Table>) -> Res<Vec<Scheme>> {
    let Some(tables) = tables else { return Ok(Vec::new()) };
    let mut v = Vec::new();
    for (look, (name, value)) in tables.iter().enumerate() {
        let f: FileScheme = value.clone().try_into().map_err(|e: toml::de::Error| {
            InputError::new(format!("scheme.{name}: {}", crate::spec::plain(e.message().trim())))
        })?;
        v.push(define(name, &f, look)?);
    }
    Ok(v)
}

/// The definitions as a table of name → { needs, predict }, in order.
pub fn serialize<S: Serializer>(v: &[Scheme], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(v.iter().map(|x| {
        let p = x.program().expect("definitions are user schemes");
        (x.name(), FileScheme { needs: Some(p.needs as i64), predict: Some(p.source.clone()) })
    }))
}

/// Defines the schemes of an experiment's JSON, so that the scheme names after it resolve.
pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Scheme>, D::Error> {
    let tables: toml::Table = Deserialize::deserialize(d)?;
    definitions(Some(&tables)).map_err(serde::de::Error::custom)
}

/// The TOML of `show`: one table per definition.
pub fn to_toml(v: &[Scheme]) -> toml::Table {
    v.iter()
        .map(|x| {
            let p = x.program().expect("definitions are user schemes");
            let mut t = toml::Table::new();
            t.insert("needs".into(), toml::Value::Integer(p.needs as i64));
            t.insert("predict".into(), toml::Value::String(p.source.clone()));
            (x.name().to_string(), toml::Value::Table(t))
        })
        .collect()
}
