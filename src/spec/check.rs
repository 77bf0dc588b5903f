//! Checks of single fields: each returns the value, or one line naming the field, the value
//! and what is allowed.

use crate::error::InputError;

pub type Res<T> = Result<T, InputError>;

pub const MAX_ROBOTS: usize = 1024;
pub const MIN_ROBOTS: usize = 3;
/// Step numbers are a Philox counter word and 0xFFFFFFFF marks another stream; a million
/// steps is far beyond any formation transient.
pub const MAX_STEPS: usize = 1_000_000;
/// The longest experiment name: it names folders such as `.NAME.shard-K-of-N.partial`.
pub const MAX_NAME: usize = 100;
/// The largest length a swarm may be given (spacing, sides, range, noise, the divergence
/// limit in d_u): squared distances of such swarms stay far inside f32, so no metric of a
/// valid experiment overflows before MODEL.md §6 can freeze it.
pub const MAX_LENGTH: f64 = 1e9;

pub fn int_in(field: &str, v: i128, lo: i128, hi: i128) -> Res<i128> {
    if v < lo || v > hi {
        return Err(InputError::new(format!("{field} = {v} is out of range: allowed {lo} ≤ {field} ≤ {hi}")));
    }
    Ok(v)
}

pub fn positive(field: &str, v: f64) -> Res<f64> {
    if !(v.is_finite() && v > 0.0) {
        return Err(InputError::new(format!("{field} = {v} is not allowed: {field} must be a finite number > 0")));
    }
    Ok(v)
}

pub fn non_negative(field: &str, v: f64) -> Res<f64> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(InputError::new(format!("{field} = {v} is not allowed: {field} must be a finite number ≥ 0")));
    }
    Ok(v)
}

/// A length: 0 < v ≤ MAX_LENGTH, or 0 ≤ v when `zero` is allowed.
pub fn length(field: &str, v: f64, zero: bool) -> Res<f64> {
    let low_ok = if zero { v >= 0.0 } else { v > 0.0 };
    if !(v.is_finite() && low_ok && v <= MAX_LENGTH) {
        let low = if zero { "0 ≤" } else { "0 <" };
        return Err(InputError::new(format!("{field} = {v} is out of range: allowed {low} {field} ≤ 1e9")));
    }
    Ok(v)
}

/// A probability of loss: 0 ≤ α ≤ 1, with −0 read as 0 (one α, one label).
pub fn check_alpha(field: &str, a: f64) -> Res<f64> {
    if !(0.0..=1.0).contains(&a) {
        return Err(InputError::new(format!("{field} = {a} is out of range: allowed 0 ≤ α ≤ 1")));
    }
    Ok(if a == 0.0 { 0.0 } else { a })
}

/// Trials run: 1 ≤ trials ≤ 2³² (trial numbers are a 32-bit counter word).
pub fn check_trials(v: i128) -> Res<u64> {
    Ok(int_in("trials", v, 1, 1 << 32)? as u64)
}

/// A seed: 0 ≤ seed ≤ 2⁶³ − 1 (the largest integer a TOML file holds), from the file or the
/// command line alike.
pub fn check_seed(field: &str, v: i128) -> Res<u64> {
    Ok(int_in(field, v, 0, i64::MAX.into())? as u64)
}

pub fn check_name(name: &str) -> Res<()> {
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
