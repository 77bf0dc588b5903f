//! A filter's link memory for a block of W = H·P trials, kept as P parts of H lanes: at 16
//! lanes a filter's state (up to 9 floats a link) spilled registers and ekf ran 3.5× slower
//! than at 8, while the step around the concealment costs less per trial at 16 lanes than at
//! 8. So the block steps at W lanes and only its filters' memories work in parts.
//!
//! Plain loops throughout: `std::array::from_fn`'s closures were not inlined into the
//! multiversioned concealment, and a call per link made a filter's ranged run 2× slower.

use super::num::{lanes_of, Lanes, Mask};
use crate::model::conceal::Memory;
use crate::model::params::Consts;
use crate::model::real::Real;
use crate::model::scheme::Scheme;

/// Memory `F` of H lanes for each of the P parts of a block; part p holds lanes p·H...
#[derive(Clone, Copy, Debug)]
pub struct Split<F, const H: usize, const P: usize>(pub [F; P]);

impl<F: Copy, const H: usize, const P: usize> Split<F, H, P> {
    /// The parts' values joined into one block of W lanes.
    #[inline(always)]
    fn join<R: Real, const W: usize>(parts: [Lanes<R, H>; P]) -> Lanes<R, W> {
        const { assert!(W == H * P) };
        let mut out = [R::zero(); W];
        for (p, part) in parts.iter().enumerate() {
            out[p * H..(p + 1) * H].copy_from_slice(&part.0);
        }
        Lanes(out)
    }
}

/// A part's lanes of a block's mask.
#[inline(always)]
fn mask_of<const W: usize, const H: usize>(m: Mask<W>, p: usize) -> Mask<H> {
    Mask(lanes_of(m.0, p))
}

/// Part p's lanes of a block's value.
#[inline(always)]
fn value_of<R: Real, const W: usize, const H: usize>(x: Lanes<R, W>, p: usize) -> Lanes<R, H> {
    Lanes(lanes_of(x.0, p))
}

// A filter predicts only in `step` (its `Batch` is `()`), so `predict_all` has nothing to pass on.
impl<R, F, const H: usize, const P: usize, const W: usize> Memory<R, Lanes<R, W>> for Split<F, H, P>
where
    R: Real,
    F: Memory<R, Lanes<R, H>, Batch = ()>,
{
    const WORDS: usize = F::WORDS;
    type Batch = ();

    #[inline(always)]
    fn predict_all(_links: &mut [Self], _wanted: &[usize], _batch: &mut (), _scheme: Scheme, _k: &Consts<R>) {}

    #[inline(always)]
    fn start(x: Lanes<R, W>, k: &Consts<R>) -> Self {
        const { assert!(W == H * P) };
        let mut parts = [F::start(value_of(x, 0), k); P];
        for (p, m) in parts.iter_mut().enumerate().skip(1) {
            *m = F::start(value_of(x, p), k);
        }
        Split(parts)
    }

    #[inline(always)]
    fn step(&mut self, seen: Lanes<R, W>, arrived: Mask<W>, k: &Consts<R>) -> Lanes<R, W> {
        let mut parts = [Lanes::<R, H>([R::zero(); H]); P];
        for (p, (m, b)) in self.0.iter_mut().zip(&mut parts).enumerate() {
            *b = m.step(value_of(seen, p), mask_of(arrived, p), k);
        }
        Self::join(parts)
    }

    #[inline(always)]
    fn hold(&mut self) -> Lanes<R, W> {
        let mut parts = [Lanes::<R, H>([R::zero(); H]); P];
        for (m, b) in self.0.iter_mut().zip(&mut parts) {
            *b = m.hold();
        }
        Self::join(parts)
    }

    #[inline(always)]
    fn select(m: Mask<W>, a: Self, b: Self) -> Self {
        let mut out = a;
        for (p, o) in out.0.iter_mut().enumerate() {
            *o = F::select(mask_of(m, p), a.0[p], b.0[p]);
        }
        out
    }

    fn to_words(&self, out: &mut [Lanes<R, W>]) {
        let mut part = vec![Lanes::<R, H>([R::zero(); H]); out.len()];
        for (p, m) in self.0.iter().enumerate() {
            m.to_words(&mut part);
            for (o, w) in out.iter_mut().zip(&part) {
                o.0[p * H..(p + 1) * H].copy_from_slice(&w.0);
            }
        }
    }

    fn samples(&self) -> Lanes<R, W> {
        Self::join(self.0.map(|m| m.samples()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::conceal::{Ekf, KfCv};
    use crate::model::params::Consts;

    /// Each lane of a split memory steps as that lane of one memory of the block's width does.
    fn same_as_whole<F16: Memory<f32, Lanes<f32, 16>>, F8: Memory<f32, Lanes<f32, 8>, Batch = ()>>() {
        let k = Consts::<f32>::new(&crate::model::params::SwarmParams::defaults(10));
        let at = |s: usize| Lanes::<f32, 16>(std::array::from_fn(|l| (l as f32 * 0.37 + s as f32 * 0.11).sin() * 3.0));
        // A fifth of the packets lost, in a pattern that differs between lanes and steps.
        let arrived =
            |s: usize| Mask::<16>(std::array::from_fn(|l| if (l * 7 + s * 3).is_multiple_of(5) { 0 } else { -1 }));
        let (mut whole, mut split) =
            (F16::start(at(0), &k), <Split<F8, 8, 2> as Memory<f32, Lanes<f32, 16>>>::start(at(0), &k));
        for s in 1..40 {
            let (a, b) = (whole.step(at(s), arrived(s), &k), split.step(at(s), arrived(s), &k));
            assert_eq!(a.0.map(f32::to_bits), b.0.map(f32::to_bits), "step {s}");
            if s % 9 == 0 {
                assert_eq!(whole.hold().0.map(f32::to_bits), split.hold().0.map(f32::to_bits), "hold at {s}");
            }
        }
        let (mut a, mut b) = (vec![Lanes([0.0; 16]); F16::WORDS], vec![Lanes([0.0; 16]); F16::WORDS]);
        whole.to_words(&mut a);
        Memory::<f32, Lanes<f32, 16>>::to_words(&split, &mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn a_split_filter_steps_as_the_whole_block() {
        same_as_whole::<Ekf<Lanes<f32, 16>>, Ekf<Lanes<f32, 8>>>();
        same_as_whole::<KfCv<Lanes<f32, 16>>, KfCv<Lanes<f32, 8>>>();
    }
}
