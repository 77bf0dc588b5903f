//! A block of W floats, one per trial, as a `model::num::Num`: every operation is the scalar
//! operation on each lane (the same rounding, min and NaN rules), written as plain loops over
//! arrays that the compiler turns into SIMD instructions of the instruction set the calling
//! function was compiled for (`crate::simd`).

use crate::model::channel::LinkWords;
use crate::model::num::Num;
use crate::model::real::Real;
use num_traits::Float;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes p·H.. of `v`: part p of a block of W lanes.
#[inline(always)]
pub fn lanes_of<T: Copy, const W: usize, const H: usize>(v: [T; W], p: usize) -> [T; H] {
    // A copy, not `array::from_fn`, whose closure is not always inlined (`split`).
    let mut out = [v[0]; H];
    out.copy_from_slice(&v[p * H..(p + 1) * H]);
    out
}

/// One float per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<R, const W: usize>(pub [R; W]);

/// One condition per lane: −1 (all bits set) or 0, an integer as wide as an f32, so that
/// comparisons and selects stay in vector registers (`bool` lanes did not vectorise).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mask<const W: usize>(pub [i32; W]);

/// One robot index per lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Index<const W: usize>(pub [u32; W]);

#[inline(always)]
fn map<T: Copy, U: Copy + Default, const W: usize>(a: [T; W], f: impl Fn(T) -> U) -> [U; W] {
    let mut out = [U::default(); W];
    for l in 0..W {
        out[l] = f(a[l]);
    }
    out
}

#[inline(always)]
fn zip<T: Copy, U: Copy + Default, const W: usize>(a: [T; W], b: [T; W], f: impl Fn(T, T) -> U) -> [U; W] {
    let mut out = [U::default(); W];
    for l in 0..W {
        out[l] = f(a[l], b[l]);
    }
    out
}

/// `a` where the mask lane is set, else `b`: a select per lane, which the vectoriser turns
/// into one blend (a mask of the floats' width, not `bool`s, is what makes it do so). The
/// lane's sign bit decides, which is what `blendv` reads: a mask is all ones or all zeros, and
/// testing `!= 0` instead cost a compare before each blend of a mask read from memory.
#[inline(always)]
fn blend<T: Copy, const W: usize>(m: [i32; W], a: [T; W], b: [T; W]) -> [T; W] {
    let mut out = b;
    for (o, (&m, a)) in out.iter_mut().zip(m.iter().zip(a)) {
        *o = if m < 0 { a } else { *o };
    }
    out
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<R: Real, const W: usize> $tr for Lanes<R, W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Lanes(zip(self.0, o.0, |a, b| a $op b))
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<R: Real, const W: usize> Neg for Lanes<R, W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(map(self.0, |a| -a))
    }
}

impl<const W: usize> BitAnd for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Mask(zip(self.0, o.0, |a, b| a & b))
    }
}

impl<const W: usize> BitOr for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Mask(zip(self.0, o.0, |a, b| a | b))
    }
}

impl<const W: usize> Not for Mask<W> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Mask(map(self.0, |a| !a))
    }
}

/// A block's draws and chain states, one per lane (`model::channel::channel_step`).
impl<const W: usize> LinkWords for [u32; W] {
    type Mask = Mask<W>;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        [x; W]
    }
    #[inline(always)]
    fn below(self, t: u32) -> Mask<W> {
        Mask::below(self, t)
    }
    #[inline(always)]
    fn is(self, x: u32) -> Mask<W> {
        Mask(map(self, |v| -i32::from(v == x)))
    }
    #[inline(always)]
    fn select(m: Mask<W>, a: Self, b: Self) -> Self {
        // A lane's mask is all ones or all zeros: a blend, not a branch.
        std::array::from_fn(|l| (a[l] & m.0[l] as u32) | (b[l] & !(m.0[l] as u32)))
    }
}

impl<const W: usize> Mask<W> {
    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        Mask([-i32::from(b); W])
    }

    /// Lane l's condition. By reference, as `Lanes::lane`: a copy of the whole block was made
    /// for each lane read.
    #[inline(always)]
    pub fn at(&self, l: usize) -> bool {
        self.0[l] != 0
    }

    #[inline(always)]
    pub fn set(&mut self, l: usize, b: bool) {
        self.0[l] = -i32::from(b);
    }

    #[inline(always)]
    pub fn any(self) -> bool {
        // An OR over the lanes, not a branch per lane: it stays in vector registers.
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }

    /// Lanes where `a < b`, for the channel's 24-bit draws and thresholds (at most 2²⁴): both
    /// below 2³¹, so the signed compare, which AVX2 has, is the unsigned one (which it does
    /// not: that took a max and an equality per vector).
    #[inline(always)]
    pub fn below(a: [u32; W], b: u32) -> Self {
        debug_assert!(b < 1 << 31);
        Mask(map(a, |x| -i32::from((x as i32) < b as i32)))
    }

    /// Counts the lanes where the mask holds, one count per lane.
    #[inline(always)]
    pub fn add_to(self, counts: &mut [u32; W]) {
        // A set lane is −1: subtracting it counts one.
        for (c, m) in counts.iter_mut().zip(self.0) {
            *c = c.wrapping_sub(m as u32);
        }
    }
}

impl<R: Real, const W: usize> Lanes<R, W> {
    /// Lane l's float. By reference: taken by value, the caller's loop over the lanes (outside
    /// the multiversioned step) copied the whole block to the stack for each lane it read.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> R {
        self.0[l]
    }
}

impl<R: Real, const W: usize> Num<R> for Lanes<R, W> {
    type Mask = Mask<W>;
    type Index = Index<W>;

    #[inline(always)]
    fn splat(x: R) -> Self {
        Lanes([x; W])
    }
    #[inline(always)]
    fn mask(b: bool) -> Mask<W> {
        Mask::splat(b)
    }
    #[inline(always)]
    fn index(j: usize) -> Index<W> {
        Index([j as u32; W])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lanes(map(self.0, Float::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Lanes(map(self.0, Float::abs))
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Lanes(map(self.0, Float::exp))
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Lanes(map(self.0, Float::ln))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Lanes(zip(self.0, o.0, Float::min))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Lanes(zip(self.0, o.0, Float::max))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask<W> {
        Mask(zip(self.0, o.0, |a, b| -i32::from(a < b)))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask<W> {
        Mask(zip(self.0, o.0, |a, b| -i32::from(a <= b)))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Mask<W> {
        Mask(zip(self.0, o.0, |a, b| -i32::from(a == b)))
    }
    #[inline(always)]
    fn is_finite(self) -> Mask<W> {
        Mask(map(self.0, |a| -i32::from(Float::is_finite(a))))
    }
    #[inline(always)]
    fn select(m: Mask<W>, a: Self, b: Self) -> Self {
        Lanes(blend(m.0, a.0, b.0))
    }
    #[inline(always)]
    fn select_index(m: Mask<W>, a: Index<W>, b: Index<W>) -> Index<W> {
        Index(blend(m.0, a.0, b.0))
    }
    #[inline(always)]
    fn index_is(i: Index<W>, j: usize) -> Mask<W> {
        Mask(map(i.0, |x| -i32::from(x == j as u32)))
    }
    #[inline(always)]
    fn any(m: Mask<W>) -> bool {
        m.any()
    }
}
