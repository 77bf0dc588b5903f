//! The concealment schemes of MODEL.md §3 with the paper's misprints corrected (the errata of
//! docs/model.md §3), one small pure function each, and the
//! per-link memories that feed them (model::scheme declares which scheme uses which).
//! `shaders/conceal.wgsl` mirrors this file name for name.
//!
//! A history h = [x(s−4), x(s−3), x(s−2), x(s−1)] holds its `len` newest samples right-aligned.
//! Every function is written over `Num` (model::num): branches are selects, so a block of
//! trials computes exactly what each trial would alone.
//! Every prediction that is not finite (an overflow on a history near the float range) falls
//! back to hold, so no scheme returns NaN or ±Inf from a finite history.

use crate::model::num::Num;
use crate::model::params::Consts;
use crate::model::program::eval::{Registers, CHUNK};
use crate::model::real::Real;
use crate::model::scheme::{predict_history, with_memory, Scheme};

#[inline(always)]
fn finite_or_hold<R: Real, T: Num<R>>(pred: T, x2: T) -> T {
    T::select(pred.is_finite(), pred, x2)
}

/// Zero-order hold: x(s−1).
#[inline(always)]
pub fn zoh<R: Real, T: Num<R>>(x2: T) -> T {
    x2
}

/// Linear extrapolation: 2·x(s−1) − x(s−2).
#[inline(always)]
pub fn linear<R: Real, T: Num<R>>(x1: T, x2: T) -> T {
    finite_or_hold(x2 + x2 - x1, x2)
}

/// Exponential extrapolation. r = x2/x1 in (0, 1): approaching, eq. (9), x2·r.
/// r in (1, 2): receding, the corrected (18), x2 + (x2 − x1)²/x1 (evaluated as d·(d/x1) so
/// it cannot overflow where the answer does not). Otherwise, or when |x1| < ε, hold.
#[inline(always)]
pub fn ee<R: Real, T: Num<R>>(x1: T, x2: T, eps: T) -> T {
    let (zero, one) = (T::zero(), T::c(1.0));
    let r = x2 / x1;
    let d = x2 - x1;
    let approaching = zero.lt(r) & r.lt(one);
    let receding = one.lt(r) & r.lt(T::c(2.0));
    let pred = T::select(approaching, x2 * r, T::select(receding, x2 + d * (d / x1), x2));
    T::select(x1.abs().lt(eps), x2, finite_or_hold(pred, x2))
}

/// Extended exponential extrapolation, (19)–(22): the ee prediction reflected about x2.
#[inline(always)]
pub fn eee<R: Real, T: Num<R>>(x1: T, x2: T, eps: T) -> T {
    finite_or_hold(x2 + x2 - ee(x1, x2, eps), x2)
}

/// The exponential term of A·q^t + C·t + D through four samples: the next second difference
/// b1·q, q = b1/b2 (second differences cancel C and D), and where it is in the model's
/// domain: not when |b2| < ε (the samples are linear), |b1| < ε (after a linear estimate b1
/// is 0 exactly and its computed value is rounding noise whose sign would pick the branch;
/// MODEL.md §3, erratum of 2026-12-16) or q ∉ (0, 1) (no B > 0 fits).
///
/// The test of |b2| is implied by the others, so it is not computed (3 of a coordinate's 33
/// vector operations in the SIMD engine): a correctly rounded quotient in (0, 1) has an exact
/// one there (rounding is monotone and 0 and 1 are floats), so |b2| > |b1| ≥ ε; b2 = ±0, ±∞
/// or NaN gives q = ±∞, ±0 or NaN, outside. (`shaders/conceal.wgsl` keeps the test: WGSL's
/// division may be off by 2.5 ulp.)
#[inline(always)]
pub fn eef_correction<R: Real, T: Num<R>>(x0: T, x1: T, x2: T, x3: T, eps: T) -> (T::Mask, T) {
    let b2 = x0 - x1 - x1 + x2;
    let b1 = x1 - x2 - x2 + x3;
    let q = b1 / b2;
    (!b1.abs().lt(eps) & T::zero().lt(q) & q.lt(T::c(1.0)), b1 * q)
}

/// Exponential plus first-degree polynomial: 2·x3 − x2 + b1·q; linear out of its domain.
#[inline(always)]
pub fn eef<R: Real, T: Num<R>>(x0: T, x1: T, x2: T, x3: T, eps: T) -> T {
    let lin = linear(x2, x3);
    let (fits, corr) = eef_correction(x0, x1, x2, x3, eps);
    T::select(fits, finite_or_hold(lin + corr, x3), lin)
}

/// eef reflected about x3; out of eef's domain it is eef's fallback (linear).
#[inline(always)]
pub fn eeef<R: Real, T: Num<R>>(x0: T, x1: T, x2: T, x3: T, eps: T) -> T {
    let lin = linear(x2, x3);
    let (fits, corr) = eef_correction(x0, x1, x2, x3, eps);
    T::select(fits, finite_or_hold(x3 + x3 - finite_or_hold(lin + corr, x3), x3), lin)
}

/// What one link coordinate remembers, and how it turns an arrival or a loss into a belief.
/// `T` is the run's float (the reference engine) or a block of trials' floats (the SIMD
/// engine), so the same memory serves both.
pub trait Memory<R: Real, T: Num<R>>: Copy + Send + Sync {
    /// Floats of this memory in the GPU engine's layout (the history's length is implied by
    /// the step there: min(s, 4)).
    const WORDS: usize;
    /// What `predict_all` works in, kept by the engine from step to step.
    type Batch: Default + Send + Clone;
    /// Before a step of `links`: a user scheme's program predicts for those the step may
    /// conceal (the indices `wanted`) at once, its code decoded once per chunk of links rather than per
    /// link; the others predict in `step`.
    #[inline(always)]
    fn predict_all(_links: &mut [Self], _wanted: &[usize], _batch: &mut Self::Batch, _scheme: Scheme, _k: &Consts<R>) {}
    /// The first sample (step 0, when every packet arrives, or back in range).
    fn start(x: T, k: &Consts<R>) -> Self;
    /// One step: `seen` where the packet arrived, a loss elsewhere. Returns the belief: what
    /// arrived, or the scheme's estimate.
    fn step(&mut self, seen: T, arrived: T::Mask, k: &Consts<R>) -> T;
    /// `step` where the caller knows the memory is full: it started `HISTORY` steps ago or
    /// earlier and took a sample every step since (a history then skips the test of its
    /// length, which stays `HISTORY`).
    #[inline(always)]
    fn step_full(&mut self, seen: T, arrived: T::Mask, k: &Consts<R>) -> T {
        self.step(seen, arrived, k)
    }
    /// A lost packet past the conceal horizon: the last value again, extrapolating no further.
    fn hold(&mut self) -> T;
    /// `a` where `m` holds, else `b`.
    fn select(m: T::Mask, a: Self, b: Self) -> Self;
    /// Writes the `WORDS` floats, in the order `shaders/conceal.wgsl` reads them.
    fn to_words(&self, out: &mut [T]);
    /// Samples a history holds (1 to 4); a filter's state does not count them (4).
    fn samples(&self) -> T {
        T::c(4.0)
    }
}

/// The reference engine's view of a memory: one float, an arrival or a loss.
pub trait LinkMemory<R: Real>: Memory<R, R> {
    /// One step: the received value, or None when the packet was lost. Returns the belief.
    fn advance(&mut self, received: Option<R>, k: &Consts<R>) -> R {
        self.step(received.unwrap_or_else(R::zero), received.is_some(), k)
    }
}

impl<R: Real, M: Memory<R, R>> LinkMemory<R> for M {}

/// Samples a history holds.
pub const HISTORY: usize = 4;

/// The last four values of a link, received or estimated, for the history schemes; `S` is the
/// scheme's code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History<T, const S: u8> {
    pub h: [T; HISTORY],
    /// How many of `h` are samples, 1 to 4 (a float, so that a block of trials holds one each).
    pub len: T,
}

impl<T: Copy, const S: u8> History<T, S> {
    /// The scheme's prediction from every slot of `h`, samples or not.
    #[inline(always)]
    fn predict<R: Real>(&self, k: &Consts<R>) -> T
    where
        T: Num<R>,
    {
        predict_history(Scheme::from_code(S), &self.h, T::splat(k.eps))
    }

    /// x into the newest slot, the oldest out; the length as it was.
    #[inline(always)]
    fn shift(&mut self, x: T) {
        self.h = [self.h[1], self.h[2], self.h[3], x];
    }

    #[inline(always)]
    fn push<R: Real>(&mut self, x: T)
    where
        T: Num<R>,
    {
        self.shift(x);
        self.len = (self.len + T::c(1.0)).min(T::c(HISTORY as f64));
    }
}

impl<R: Real, T: Num<R> + Send + Sync, const S: u8> Memory<R, T> for History<T, S> {
    const WORDS: usize = HISTORY;
    type Batch = ();

    #[inline(always)]
    fn start(x: T, _k: &Consts<R>) -> Self {
        let z = T::zero();
        History { h: [z, z, z, x], len: T::c(1.0) }
    }

    #[inline(always)]
    fn step(&mut self, seen: T, arrived: T::Mask, k: &Consts<R>) -> T {
        // A scheme that needs more samples than the memory holds returns the last value.
        let enough = T::c(Scheme::Builtin(Scheme::from_code(S)).needs() as f64).le(self.len);
        let estimate = T::select(enough, self.predict(k), self.h[3]);
        let x = T::select(arrived, seen, estimate);
        self.push(x);
        x
    }

    /// Every scheme needs at most `HISTORY` samples, so a full history always predicts.
    #[inline(always)]
    fn step_full(&mut self, seen: T, arrived: T::Mask, k: &Consts<R>) -> T {
        let x = T::select(arrived, seen, self.predict(k));
        self.shift(x);
        x
    }

    #[inline(always)]
    fn hold(&mut self) -> T {
        let x = self.h[3];
        self.push(x);
        x
    }

    #[inline(always)]
    fn select(m: T::Mask, a: Self, b: Self) -> Self {
        History { h: std::array::from_fn(|i| T::select(m, a.h[i], b.h[i])), len: T::select(m, a.len, b.len) }
    }

    fn to_words(&self, out: &mut [T]) {
        out[..4].copy_from_slice(&self.h);
    }

    fn samples(&self) -> T {
        self.len
    }
}

/// A user scheme's memory: a history, and what `predict_all` made of it for the coming step
/// (the program's value, or the last value where it holds). Its history only keeps samples:
/// a user scheme's code names no built-in, so its own `step` is never called.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Programmed<T> {
    pub history: History<T, { crate::model::scheme::USER_CODE }>,
    pub estimate: T,
}

impl<R: Real, T: Num<R> + Send + Sync> Memory<R, T> for Programmed<T> {
    const WORDS: usize = HISTORY;
    type Batch = Registers<T, T::Mask>;

    /// The program on the wanted links' histories, a chunk at a time. As for the built-ins, a
    /// value that is not finite, or a history with fewer samples than the program reads,
    /// holds.
    #[inline(always)]
    fn predict_all(links: &mut [Self], wanted: &[usize], regs: &mut Self::Batch, scheme: Scheme, k: &Consts<R>) {
        let program = scheme.program().expect("a user scheme's memory runs its program");
        let needs = T::c(program.needs as f64);
        for chunk in wanted.chunks(CHUNK) {
            let out = program.code.run(regs, chunk.len(), |v| &links[chunk[v]].history.h, k);
            for (&m, &p) in chunk.iter().zip(out) {
                let m = &mut links[m];
                let last = m.history.h[3];
                m.estimate = T::select(needs.le(m.history.len), finite_or_hold(p, last), last);
            }
        }
    }

    #[inline(always)]
    fn start(x: T, k: &Consts<R>) -> Self {
        Programmed { history: Memory::<R, T>::start(x, k), estimate: x }
    }

    #[inline(always)]
    fn step(&mut self, seen: T, arrived: T::Mask, _k: &Consts<R>) -> T {
        let x = T::select(arrived, seen, self.estimate);
        self.history.push(x);
        x
    }

    #[inline(always)]
    fn hold(&mut self) -> T {
        Memory::<R, T>::hold(&mut self.history)
    }

    #[inline(always)]
    fn select(m: T::Mask, a: Self, b: Self) -> Self {
        Programmed {
            history: Memory::<R, T>::select(m, a.history, b.history),
            estimate: T::select(m, a.estimate, b.estimate),
        }
    }

    fn to_words(&self, out: &mut [T]) {
        Memory::<R, T>::to_words(&self.history, out)
    }

    fn samples(&self) -> T {
        self.history.len
    }
}

/// The EKF of MODEL.md §3 on x(s+1) = c + β(x(s) − c): state [x, c, β] and the upper
/// triangle of its covariance P = [p00 p01 p02; p11 p12; p22].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ekf<T> {
    pub z: [T; 3],
    pub p: [T; 6],
}

/// Floats of the largest filter (the EKF): room enough for any filter's words.
const MAX_FILTER_WORDS: usize = 9;

impl<R: Real, T: Num<R> + Send + Sync> Filter<R, T> for Ekf<T> {
    const WORDS: usize = MAX_FILTER_WORDS;
    #[inline(always)]
    fn first(x: T, k: &Consts<R>) -> Self {
        let z = T::zero();
        let p0 = k.ekf_p0.map(T::splat);
        Ekf { z: [x, x, T::splat(k.ekf_beta0)], p: [p0[0], z, z, p0[1], z, p0[2]] }
    }

    /// x ← c + β(x − c); P ← F P Fᵀ + Q with F = [[β, 1 − β, x − c], e₁, e₂].
    #[inline(always)]
    fn predict(&mut self, k: &Consts<R>) {
        let [x, c, b] = self.z;
        let [p00, p01, p02, p11, p12, p22] = self.p;
        let q = k.ekf_q.map(T::splat);
        let g = x - c;
        let f = [b, T::c(1.0) - b, g];
        let v0 = p00 * f[0] + p01 * f[1] + p02 * f[2];
        let v1 = p01 * f[0] + p11 * f[1] + p12 * f[2];
        let v2 = p02 * f[0] + p12 * f[1] + p22 * f[2];
        self.z[0] = c + b * g;
        self.p = [f[0] * v0 + f[1] * v1 + f[2] * v2 + q[0], v1, v2, p11 + q[1], p12, p22 + q[2]];
    }

    /// Measurement y of x (H = [1, 0, 0]); β clamped to [0, 1] afterwards.
    #[inline(always)]
    fn update(&mut self, y: T, k: &Consts<R>) {
        let [p00, p01, p02, p11, p12, p22] = self.p;
        let s = p00 + T::splat(k.ekf_r);
        let kg = [p00 / s, p01 / s, p02 / s];
        let innov = y - self.z[0];
        self.z = [self.z[0] + kg[0] * innov, self.z[1] + kg[1] * innov, self.z[2] + kg[2] * innov];
        self.z[2] = self.z[2].max(T::zero()).min(T::c(1.0));
        self.p = [
            p00 - kg[0] * p00,
            p01 - kg[0] * p01,
            p02 - kg[0] * p02,
            p11 - kg[1] * p01,
            p12 - kg[1] * p02,
            p22 - kg[2] * p02,
        ];
    }

    #[inline(always)]
    fn estimate(&self) -> T {
        self.z[0]
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(T, T) -> T) -> Self {
        Ekf { z: std::array::from_fn(|i| f(self.z[i], o.z[i])), p: std::array::from_fn(|i| f(self.p[i], o.p[i])) }
    }
    #[inline(always)]
    fn to_words(&self, out: &mut [T]) {
        out[..3].copy_from_slice(&self.z);
        out[3..9].copy_from_slice(&self.p);
    }
}

/// Constant-velocity Kalman predictor: state [x, v], P = [p00 p01; p11].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KfCv<T> {
    pub z: [T; 2],
    pub p: [T; 3],
}

impl<R: Real, T: Num<R> + Send + Sync> Filter<R, T> for KfCv<T> {
    const WORDS: usize = 5;
    #[inline(always)]
    fn first(x: T, k: &Consts<R>) -> Self {
        KfCv { z: [x, T::zero()], p: [T::splat(k.kfcv_p0[0]), T::zero(), T::splat(k.kfcv_p0[1])] }
    }

    /// F = [[1, 1], [0, 1]], Q = q·[[1/3, 1/2], [1/2, 1]].
    #[inline(always)]
    fn predict(&mut self, k: &Consts<R>) {
        let [p00, p01, p11] = self.p;
        let q = T::splat(k.kfcv_q);
        self.z[0] = self.z[0] + self.z[1];
        self.p = [p00 + p01 + p01 + p11 + q * T::c(1.0 / 3.0), p01 + p11 + q * T::c(0.5), p11 + q];
    }

    #[inline(always)]
    fn update(&mut self, y: T, k: &Consts<R>) {
        let [p00, p01, p11] = self.p;
        let s = p00 + T::splat(k.kfcv_r);
        let kg = [p00 / s, p01 / s];
        let innov = y - self.z[0];
        self.z = [self.z[0] + kg[0] * innov, self.z[1] + kg[1] * innov];
        self.p = [p00 - kg[0] * p00, p01 - kg[0] * p01, p11 - kg[1] * p01];
    }

    #[inline(always)]
    fn estimate(&self) -> T {
        self.z[0]
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(T, T) -> T) -> Self {
        KfCv { z: std::array::from_fn(|i| f(self.z[i], o.z[i])), p: std::array::from_fn(|i| f(self.p[i], o.p[i])) }
    }
    #[inline(always)]
    fn to_words(&self, out: &mut [T]) {
        out[..2].copy_from_slice(&self.z);
        out[2..5].copy_from_slice(&self.p);
    }
}

/// A Kalman-type link memory: it predicts every step and updates on every arrival.
pub trait Filter<R: Real, T: Num<R>>: Copy + Send + Sync {
    const WORDS: usize;
    fn first(x: T, k: &Consts<R>) -> Self;
    fn predict(&mut self, k: &Consts<R>);
    fn update(&mut self, y: T, k: &Consts<R>);
    fn estimate(&self) -> T;
    /// The filter whose every float is f of the two filters' floats.
    fn zip(self, o: Self, f: impl Fn(T, T) -> T) -> Self;
    /// State then covariance, as `Memory::to_words`.
    fn to_words(&self, out: &mut [T]);

    /// `a` where `m` holds, else `b`.
    #[inline(always)]
    fn choose(m: T::Mask, a: Self, b: Self) -> Self {
        a.zip(b, |x, y| T::select(m, x, y))
    }
}

/// Predicts every step, updates on every arrival. A state driven out of the float range
/// (histories near ±f32::MAX) restarts from the last finite value instead of going NaN.
#[inline(always)]
pub(crate) fn filter_step<R: Real, T: Num<R>, F: Filter<R, T>>(
    f: &mut F,
    seen: T,
    arrived: T::Mask,
    k: &Consts<R>,
) -> T {
    let last = f.estimate();
    let mut predicted = *f;
    predicted.predict(k);
    let predicted = restart_where_not_finite(predicted, last, k);
    let mut updated = predicted;
    updated.update(seen, k);
    let updated = restart_where_not_finite(updated, seen, k);
    *f = F::choose(arrived, updated, predicted);
    T::select(arrived, seen, predicted.estimate())
}

/// `f`, restarted from `x` in the lanes where a float of its state is not finite. Every float
/// is finite nearly always, so the check per float and the selects are skipped then: the sum
/// of the floats is finite only where each of them is (an infinity or a NaN makes it
/// infinite or NaN), one check per lane instead of one per float. A sum that overflowed on
/// finite floats only takes the exact way: the same result.
#[inline(always)]
fn restart_where_not_finite<R: Real, T: Num<R>, F: Filter<R, T>>(f: F, x: T, k: &Consts<R>) -> F {
    let mut w = [T::zero(); MAX_FILTER_WORDS];
    f.to_words(&mut w[..F::WORDS]);
    let words = &w[..F::WORDS];
    let mut sum = words[0];
    for &v in &words[1..] {
        sum = sum + v;
    }
    if T::any(!sum.is_finite()) {
        let mut finite = T::mask(true);
        for v in words {
            finite = finite & v.is_finite();
        }
        F::choose(finite, f, F::first(x, k))
    } else {
        f
    }
}

/// The memory of a filter type (a blanket impl would overlap `History`'s); the scheme registry
/// applies it to every filter it lists.
macro_rules! filter_memory {
    ($t:ident) => {
        impl<R: $crate::model::real::Real, T: $crate::model::num::Num<R> + Send + Sync>
            $crate::model::conceal::Memory<R, T> for $crate::model::conceal::$t<T>
        {
            const WORDS: usize = <Self as $crate::model::conceal::Filter<R, T>>::WORDS;
            type Batch = ();
            #[inline(always)]
            fn start(x: T, k: &$crate::model::params::Consts<R>) -> Self {
                <Self as $crate::model::conceal::Filter<R, T>>::first(x, k)
            }
            #[inline(always)]
            fn step(&mut self, seen: T, arrived: T::Mask, k: &$crate::model::params::Consts<R>) -> T {
                $crate::model::conceal::filter_step(self, seen, arrived, k)
            }
            /// The current estimate, without predicting further.
            #[inline(always)]
            fn hold(&mut self) -> T {
                <Self as $crate::model::conceal::Filter<R, T>>::estimate(self)
            }
            #[inline(always)]
            fn select(m: T::Mask, a: Self, b: Self) -> Self {
                <Self as $crate::model::conceal::Filter<R, T>>::choose(m, a, b)
            }
            fn to_words(&self, out: &mut [T]) {
                $crate::model::conceal::Filter::to_words(self, out)
            }
        }
    };
}
pub(crate) use filter_memory;

/// The scheme's next value after `samples` (oldest first): the first starts the memory, each
/// later one arrives, then one packet is lost. This is `swarmplc predict`.
pub fn predict_after<R: Real>(scheme: Scheme, samples: &[R], k: &Consts<R>) -> R {
    fn run<R: Real, M: LinkMemory<R>>(scheme: Scheme, samples: &[R], k: &Consts<R>) -> R {
        let (mut m, mut batch) = (M::start(samples[0], k), M::Batch::default());
        for x in samples[1..].iter().map(|&x| Some(x)).chain([None]) {
            M::predict_all(std::slice::from_mut(&mut m), &[0], &mut batch, scheme, k);
            let belief = m.advance(x, k);
            if x.is_none() {
                return belief;
            }
        }
        unreachable!("the last step is the loss")
    }
    assert!(!samples.is_empty(), "predict_after needs a sample");
    with_memory!(scheme, R, run::<R>(scheme, samples, k))
}
