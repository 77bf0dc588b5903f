//! What the model's formulas need of a number. The reference engine computes them on one float
//! of the run's precision (`R` itself); the SIMD engine on a block of floats, one per trial
//! (`engine::lanes::Lanes`). Comparisons give masks and the formulas choose with `select`
//! instead of branching, so one text of each formula serves both and they round alike.

use crate::model::real::Real;
use num_traits::Float;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

pub trait Num<R: Real>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per value: a condition.
    type Mask: Copy + Send + Sync + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;
    /// Per value: a robot index.
    type Index: Copy;

    fn splat(x: R) -> Self;
    fn mask(b: bool) -> Self::Mask;
    fn index(j: usize) -> Self::Index;

    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// e^x and ln x, as the platform's libm computes them (for user schemes only).
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    /// R::min and R::max: a NaN loses to a number.
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// a where m holds, else b.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn select_index(m: Self::Mask, a: Self::Index, b: Self::Index) -> Self::Index;
    /// Where `i` is robot j.
    fn index_is(i: Self::Index, j: usize) -> Self::Mask;
    /// Whether `m` holds anywhere: lets a rare case be skipped where no value needs it.
    fn any(m: Self::Mask) -> bool;

    #[inline(always)]
    fn c(x: f64) -> Self {
        Self::splat(R::c(x))
    }

    #[inline(always)]
    fn zero() -> Self {
        Self::splat(R::zero())
    }
}

impl<R: Real> Num<R> for R {
    type Mask = bool;
    type Index = usize;

    #[inline(always)]
    fn splat(x: R) -> Self {
        x
    }
    #[inline(always)]
    fn mask(b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn index(j: usize) -> usize {
        j
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Float::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Float::abs(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Float::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Float::ln(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Float::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Float::max(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        Float::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn select_index(m: bool, a: usize, b: usize) -> usize {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn index_is(i: usize, j: usize) -> bool {
        i == j
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
}
