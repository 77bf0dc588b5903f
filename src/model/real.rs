//! The float type an engine computes in: f32 (the default, mirrored by the GPU) or f64.

use num_traits::Float;
use std::fmt::{Debug, Display, LowerExp};
use std::str::FromStr;

pub trait Real: Float + Debug + Display + LowerExp + FromStr + Send + Sync + Default + 'static {
    /// Conversion from a host constant (rounded to nearest in f32).
    fn c(x: f64) -> Self;
    fn f64(self) -> f64;
}

impl Real for f32 {
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    #[inline(always)]
    fn c(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
}

/// Which float type a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

/// A number as the tables and messages write it: the shortest text that reads back to the same value, in exponent
/// notation only where plain digits would run long.
pub fn fmt_num<R: Real>(x: R) -> String {
    let a = x.abs();
    if x == R::zero() || (a >= R::c(1e-5) && a < R::c(1e16)) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}
