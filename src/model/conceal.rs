//! The concealment schemes of MODEL.md §3 and ERRATA.md, one small pure function each, and the
//! per-link memories that feed them (model::scheme declares which scheme uses which).
//! `shaders/conceal.wgsl` mirrors this file name for name.
//!
//! A history h = [x(s−4), x(s−3), x(s−2), x(s−1)] holds its `len` newest samples right-aligned.
//! Every prediction that is not finite (an overflow on a history near the float range) falls
//! back to hold, so no scheme returns NaN or ±Inf from a finite history.

use crate::model::params::Consts;
use crate::model::real::Real;
use crate::model::scheme::{predict_history, with_memory, Scheme};

#[inline(always)]
fn finite_or_hold<R: Real>(pred: R, x2: R) -> R {
    if pred.is_finite() {
        pred
    } else {
        x2
    }
}

/// Zero-order hold: x(s−1).
#[inline]
pub fn zoh<R: Real>(x2: R) -> R {
    x2
}

/// Linear extrapolation: 2·x(s−1) − x(s−2).
#[inline]
pub fn linear<R: Real>(x1: R, x2: R) -> R {
    finite_or_hold(x2 + x2 - x1, x2)
}

/// Exponential extrapolation. r = x2/x1 in (0, 1): approaching, eq. (9), x2·r.
/// r in (1, 2): receding, the corrected (18), x2 + (x2 − x1)²/x1 (evaluated as d·(d/x1) so
/// it cannot overflow where the answer does not). Otherwise hold.
#[inline]
pub fn ee<R: Real>(x1: R, x2: R, eps: R) -> R {
    if x1.abs() < eps {
        return x2;
    }
    let r = x2 / x1;
    let one = R::one();
    let pred = if r > R::zero() && r < one {
        x2 * r
    } else if r > one && r < R::c(2.0) {
        let d = x2 - x1;
        x2 + d * (d / x1)
    } else {
        x2
    };
    finite_or_hold(pred, x2)
}

/// Extended exponential extrapolation, (19)–(22): the ee prediction reflected about x2.
#[inline]
pub fn eee<R: Real>(x1: R, x2: R, eps: R) -> R {
    finite_or_hold(x2 + x2 - ee(x1, x2, eps), x2)
}

/// The exponential term of A·q^t + C·t + D through four samples: the next second difference
/// b1·q, q = b1/b2 (second differences cancel C and D). None outside the model's domain:
/// |b2| < ε (the samples are linear) or q ∉ (0, 1) (no B > 0 fits).
#[inline]
pub fn eef_correction<R: Real>(x0: R, x1: R, x2: R, x3: R, eps: R) -> Option<R> {
    let b2 = x0 - x1 - x1 + x2;
    if b2.abs() < eps {
        return None;
    }
    let b1 = x1 - x2 - x2 + x3;
    let q = b1 / b2;
    (q > R::zero() && q < R::one()).then_some(b1 * q)
}

/// Exponential plus first-degree polynomial: 2·x3 − x2 + b1·q; linear out of its domain.
#[inline]
pub fn eef<R: Real>(x0: R, x1: R, x2: R, x3: R, eps: R) -> R {
    let lin = linear(x2, x3);
    match eef_correction(x0, x1, x2, x3, eps) {
        Some(corr) => finite_or_hold(lin + corr, x3),
        None => lin,
    }
}

/// eef reflected about x3; out of eef's domain it is eef's fallback (linear).
#[inline]
pub fn eeef<R: Real>(x0: R, x1: R, x2: R, x3: R, eps: R) -> R {
    let lin = linear(x2, x3);
    match eef_correction(x0, x1, x2, x3, eps) {
        Some(corr) => finite_or_hold(x3 + x3 - finite_or_hold(lin + corr, x3), x3),
        None => lin,
    }
}

/// What one link coordinate remembers, and how it turns an arrival or a loss into a belief.
pub trait LinkMemory<R: Real>: Copy + Send + Sync {
    /// The first sample (step 0, when every packet arrives).
    fn start(x: R, k: &Consts<R>) -> Self;
    /// One step: the received value, or None when the packet was lost. Returns the belief.
    fn advance(&mut self, received: Option<R>, k: &Consts<R>) -> R;
    /// A lost packet past the conceal horizon: the last value again, extrapolating no further.
    fn hold(&mut self) -> R;
    /// Floats of this memory in the GPU engine's layout (the history's length is implied by
    /// the step there: min(s, 4)).
    const WORDS: usize;
    /// Writes those floats, in the order `shaders/conceal.wgsl` reads them.
    fn to_words(&self, out: &mut [R]);
}

/// The last four values of a link, received or estimated, for the history schemes; `S` is the
/// scheme's code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History<R, const S: u8> {
    pub h: [R; 4],
    pub len: u8,
}

impl<R: Real, const S: u8> History<R, S> {
    #[inline(always)]
    fn push(&mut self, x: R) {
        self.h = [self.h[1], self.h[2], self.h[3], x];
        if self.len < 4 {
            self.len += 1;
        }
    }
}

impl<R: Real, const S: u8> LinkMemory<R> for History<R, S> {
    #[inline(always)]
    fn start(x: R, _k: &Consts<R>) -> Self {
        History { h: [R::zero(), R::zero(), R::zero(), x], len: 1 }
    }

    #[inline(always)]
    fn advance(&mut self, received: Option<R>, k: &Consts<R>) -> R {
        let x = match received {
            Some(x) => x,
            None => predict_history(Scheme::from_code(S), &self.h, self.len as usize, k.eps),
        };
        self.push(x);
        x
    }

    fn hold(&mut self) -> R {
        let x = self.h[3];
        self.push(x);
        x
    }

    const WORDS: usize = 4;
    fn to_words(&self, out: &mut [R]) {
        out[..4].copy_from_slice(&self.h);
    }
}

/// The EKF of MODEL.md §3 on x(s+1) = c + β(x(s) − c): state [x, c, β] and the upper
/// triangle of its covariance P = [p00 p01 p02; p11 p12; p22].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ekf<R> {
    pub z: [R; 3],
    pub p: [R; 6],
}

impl<R: Real> Filter<R> for Ekf<R> {
    const WORDS: usize = 9;
    fn first(x: R, k: &Consts<R>) -> Self {
        let z = R::zero();
        Ekf { z: [x, x, k.ekf_beta0], p: [k.ekf_p0[0], z, z, k.ekf_p0[1], z, k.ekf_p0[2]] }
    }

    /// x ← c + β(x − c); P ← F P Fᵀ + Q with F = [[β, 1 − β, x − c], e₁, e₂].
    fn predict(&mut self, k: &Consts<R>) {
        let [x, c, b] = self.z;
        let [p00, p01, p02, p11, p12, p22] = self.p;
        let g = x - c;
        let f = [b, R::one() - b, g];
        let v0 = p00 * f[0] + p01 * f[1] + p02 * f[2];
        let v1 = p01 * f[0] + p11 * f[1] + p12 * f[2];
        let v2 = p02 * f[0] + p12 * f[1] + p22 * f[2];
        self.z[0] = c + b * g;
        self.p = [f[0] * v0 + f[1] * v1 + f[2] * v2 + k.ekf_q[0], v1, v2, p11 + k.ekf_q[1], p12, p22 + k.ekf_q[2]];
    }

    /// Measurement y of x (H = [1, 0, 0]); β clamped to [0, 1] afterwards.
    fn update(&mut self, y: R, k: &Consts<R>) {
        let [p00, p01, p02, p11, p12, p22] = self.p;
        let s = p00 + k.ekf_r;
        let kg = [p00 / s, p01 / s, p02 / s];
        let innov = y - self.z[0];
        self.z = [self.z[0] + kg[0] * innov, self.z[1] + kg[1] * innov, self.z[2] + kg[2] * innov];
        self.z[2] = self.z[2].max(R::zero()).min(R::one());
        self.p = [
            p00 - kg[0] * p00,
            p01 - kg[0] * p01,
            p02 - kg[0] * p02,
            p11 - kg[1] * p01,
            p12 - kg[1] * p02,
            p22 - kg[2] * p02,
        ];
    }

    fn estimate(&self) -> R {
        self.z[0]
    }
    fn to_words(&self, out: &mut [R]) {
        out[..3].copy_from_slice(&self.z);
        out[3..9].copy_from_slice(&self.p);
    }
}

/// Constant-velocity Kalman predictor: state [x, v], P = [p00 p01; p11].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KfCv<R> {
    pub z: [R; 2],
    pub p: [R; 3],
}

impl<R: Real> Filter<R> for KfCv<R> {
    const WORDS: usize = 5;
    fn first(x: R, k: &Consts<R>) -> Self {
        KfCv { z: [x, R::zero()], p: [k.kfcv_p0[0], R::zero(), k.kfcv_p0[1]] }
    }

    /// F = [[1, 1], [0, 1]], Q = q·[[1/3, 1/2], [1/2, 1]].
    fn predict(&mut self, k: &Consts<R>) {
        let [p00, p01, p11] = self.p;
        let q = k.kfcv_q;
        self.z[0] = self.z[0] + self.z[1];
        self.p = [p00 + p01 + p01 + p11 + q * R::c(1.0 / 3.0), p01 + p11 + q * R::c(0.5), p11 + q];
    }

    fn update(&mut self, y: R, k: &Consts<R>) {
        let [p00, p01, p11] = self.p;
        let s = p00 + k.kfcv_r;
        let kg = [p00 / s, p01 / s];
        let innov = y - self.z[0];
        self.z = [self.z[0] + kg[0] * innov, self.z[1] + kg[1] * innov];
        self.p = [p00 - kg[0] * p00, p01 - kg[0] * p01, p11 - kg[1] * p01];
    }

    fn estimate(&self) -> R {
        self.z[0]
    }
    fn to_words(&self, out: &mut [R]) {
        out[..2].copy_from_slice(&self.z);
        out[2..5].copy_from_slice(&self.p);
    }
}

/// A Kalman-type link memory: it predicts every step and updates on every arrival.
pub trait Filter<R: Real>: Copy + Send + Sync {
    const WORDS: usize;
    fn first(x: R, k: &Consts<R>) -> Self;
    fn predict(&mut self, k: &Consts<R>);
    fn update(&mut self, y: R, k: &Consts<R>);
    fn estimate(&self) -> R;
    /// State then covariance, as `LinkMemory::to_words`.
    fn to_words(&self, out: &mut [R]);

    fn is_finite(&self) -> bool {
        let mut w = [R::zero(); 9];
        self.to_words(&mut w);
        w.iter().all(|v| v.is_finite())
    }
}

/// Predicts every step, updates on every arrival. A state driven out of the float range
/// (histories near ±f32::MAX) restarts from the last finite value instead of going NaN.
fn filter_advance<R: Real, F: Filter<R>>(f: &mut F, received: Option<R>, k: &Consts<R>) -> R {
    let last = f.estimate();
    f.predict(k);
    if !f.is_finite() {
        *f = F::first(last, k);
    }
    let prior = f.estimate();
    match received {
        Some(y) => {
            f.update(y, k);
            if !f.is_finite() {
                *f = F::first(y, k);
            }
            y
        }
        None => prior,
    }
}

/// The link memory of a filter type (a blanket impl would overlap `History`'s).
macro_rules! filter_memory {
    ($t:ident) => {
        impl<R: Real> LinkMemory<R> for $t<R> {
            fn start(x: R, k: &Consts<R>) -> Self {
                <Self as Filter<R>>::first(x, k)
            }
            fn advance(&mut self, received: Option<R>, k: &Consts<R>) -> R {
                filter_advance(self, received, k)
            }
            /// The current estimate, without predicting further.
            fn hold(&mut self) -> R {
                self.estimate()
            }
            const WORDS: usize = <Self as Filter<R>>::WORDS;
            fn to_words(&self, out: &mut [R]) {
                Filter::to_words(self, out)
            }
        }
    };
}
filter_memory!(Ekf);
filter_memory!(KfCv);

/// The scheme's next value after `samples` (oldest first): the first starts the memory, each
/// later one arrives, then one packet is lost. This is `swarmplc predict`.
pub fn predict_after<R: Real>(scheme: Scheme, samples: &[R], k: &Consts<R>) -> R {
    fn run<R: Real, M: LinkMemory<R>>(samples: &[R], k: &Consts<R>) -> R {
        let mut m = M::start(samples[0], k);
        for &x in &samples[1..] {
            m.advance(Some(x), k);
        }
        m.advance(None, k)
    }
    assert!(!samples.is_empty(), "predict_after needs a sample");
    with_memory!(scheme, R, run(samples, k))
}
