//! The geometry of one step and the metrics of a swarm (MODEL.md §2, §5).
//! `shaders/step.wgsl` mirrors the geometry (`nearest` to `l_alpha`) function for function, in
//! the same order; `received` and `in_range` belong to the receive step, `lossy_step` and
//! `in_range` in `shaders/swarm.wgsl`.
//!
//! Every robot computes in coordinates relative to itself: a believed neighbor is the vector
//! r_j = ĉ_j − p_i. All formulas of §2 subtract p_i before they use ĉ_j, so this is the same
//! model in exact arithmetic; in floats it avoids rounding p_i in and out again, and it makes a
//! lossless run bit-identical to the ideal twin in both frames.

use crate::model::num::Num;
use crate::model::params::{Consts, Frame};
use crate::model::real::Real;
use std::hint::black_box;

pub type V2<T> = [T; 2];

#[inline(always)]
pub fn vadd<R: Real, T: Num<R>>(a: V2<T>, b: V2<T>) -> V2<T> {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline(always)]
pub fn vsub<R: Real, T: Num<R>>(a: V2<T>, b: V2<T>) -> V2<T> {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
pub fn vdot<R: Real, T: Num<R>>(a: V2<T>, b: V2<T>) -> T {
    a[0] * b[0] + a[1] * b[1]
}

/// |a|, without overflow for finite a (MODEL.md §5): √(x² + y²) as written, and where that
/// overflows (|a| beyond ~1.8e19 in f32, a belief of a link lost for long) the root of the
/// squares of x·2⁻⁷⁰ and y·2⁻⁷⁰, times 2⁷⁰, as hypot scales: powers of two, so exact. Where
/// nothing overflows the bits are those of √(x² + y²); the scaled root is computed only for a
/// block of values where one overflowed.
#[inline(always)]
pub fn vnorm<R: Real, T: Num<R>>(a: V2<T>) -> T {
    let n = root(a);
    // +inf exactly: a NaN (of a step that will be discarded) never asks for the scaled root.
    let big = n.eq(T::splat(R::infinity()));
    if T::any(big) {
        T::select(big, scaled_root(a), n)
    } else {
        n
    }
}

/// √(x² + y²) as written: `vnorm` where nothing overflows.
#[inline(always)]
pub fn root<R: Real, T: Num<R>>(a: V2<T>) -> T {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

/// 2⁻⁷⁰: brings any finite pair whose squares overflow f32 or f64 to one whose squares do not
/// (f32::MAX·2⁻⁷⁰ ≈ 2.9e17), while the larger coordinate's square stays far from underflow.
const NORM_DOWN: f64 = 1.0 / (1u128 << 70) as f64;

#[inline(always)]
fn scaled_root<R: Real, T: Num<R>>(a: V2<T>) -> T {
    let s = T::c(NORM_DOWN);
    root([a[0] * s, a[1] * s]) * T::c(1.0 / NORM_DOWN)
}

/// |a| in a robot's scans and move: `vnorm` when `SCALED`, else the plain root (see
/// `robot_update` for why that is exact where it is used).
#[inline(always)]
fn norm<R: Real, T: Num<R>, const SCALED: bool>(a: V2<T>) -> T {
    if SCALED {
        vnorm(a)
    } else {
        root(a)
    }
}

/// Scores below this (2⁶²) leave every norm of a robot's scans and move below the overflow of
/// f32: the chosen beliefs are shorter, so |r2 − r1|² + … < 2¹²⁷.
const PLAIN_BELOW: f64 = 4.611686018427388e18;

/// `a` where `m` holds, else `b`.
#[inline(always)]
pub fn vselect<R: Real, T: Num<R>>(m: T::Mask, a: V2<T>, b: V2<T>) -> V2<T> {
    [T::select(m, a[0], b[0]), T::select(m, a[1], b[1])]
}

/// What one robot believes of every robot, relative to itself (entry `me` unused), as separate
/// x and y columns; `M` is the numbers' mask type.
#[derive(Clone, Debug)]
pub struct Beliefs<T, M> {
    pub x: Vec<T>,
    pub y: Vec<T>,
    /// The scans' score of r_j: |r_j| by the plain root, taken when the belief is set (both
    /// scans read it, so each belief's root is taken once: a third of a robot-step's square
    /// roots were the second scan's), and the largest float for a robot out of range (a strict
    /// `<` scan never picks it), so that the scans need no select per robot.
    root: Vec<T>,
    /// Robots in C_i this step (all of them without a communication range).
    present: Vec<M>,
}

impl<T: Copy, M: Copy> Beliefs<T, M> {
    pub fn new<R: Real>(n: usize) -> Self
    where
        T: Num<R, Mask = M>,
    {
        let mut b = Beliefs { x: Vec::new(), y: Vec::new(), root: Vec::new(), present: Vec::new() };
        b.reset(n);
        b
    }

    /// Beliefs of n robots, all at the origin and present, in the buffers already held.
    pub fn reset<R: Real>(&mut self, n: usize)
    where
        T: Num<R, Mask = M>,
    {
        for (v, x) in [(&mut self.x, T::zero()), (&mut self.y, T::zero()), (&mut self.root, T::zero())] {
            v.clear();
            v.resize(n, x);
        }
        self.present.clear();
        self.present.resize(n, T::mask(true));
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Robot j believed at r, in range where `present` holds.
    #[inline(always)]
    pub fn set<R: Real>(&mut self, j: usize, r: V2<T>, present: M)
    where
        T: Num<R, Mask = M>,
    {
        self.set_in_range::<R>(j, r);
        self.root[j] = T::select(present, self.root[j], T::splat(R::max_value()));
        self.present[j] = present;
    }

    /// Robot j believed at r, as `set` with `present` holding, where it holds already (every
    /// robot of a run without a range is present from `reset` on): the mask is not stored
    /// again.
    #[inline(always)]
    pub fn set_in_range<R: Real>(&mut self, j: usize, r: V2<T>)
    where
        T: Num<R, Mask = M>,
    {
        self.x[j] = r[0];
        self.y[j] = r[1];
        self.root[j] = root(r);
    }

    /// Every robot but `me` believed at `r(j)`, in robot order, each in range where it is
    /// already (as `set_in_range`); returns their scores summed in that order. The columns are
    /// sliced once: through `set_in_range` each belief cost a bounds check and a reload of the
    /// buffers' pointers per column, since a store might have changed them.
    #[inline(always)]
    pub fn set_others_in_range<R: Real>(&mut self, me: usize, mut r: impl FnMut(usize) -> V2<T>) -> T
    where
        T: Num<R, Mask = M>,
    {
        let n = self.x.len();
        let (x, y, roots) = (&mut self.x[..n], &mut self.y[..n], &mut self.root[..n]);
        let mut sum = T::zero();
        for j in (0..n).filter(|&j| j != me) {
            let rj = r(j);
            let d = root(rj);
            (x[j], y[j], roots[j]) = (rj[0], rj[1], d);
            sum = sum + d;
        }
        sum
    }

    /// Robot j out of range: its belief kept, never chosen.
    #[inline(always)]
    pub fn absent<R: Real>(&mut self, j: usize)
    where
        T: Num<R, Mask = M>,
    {
        self.root[j] = T::splat(R::max_value());
        self.present[j] = T::mask(false);
    }

    #[inline(always)]
    pub fn get(&self, j: usize) -> V2<T> {
        [self.x[j], self.y[j]]
    }

    /// |r_j|, or the largest float for a robot out of range (a strict `<` scan never picks it).
    #[inline(always)]
    pub fn distance<R: Real, const SCALED: bool>(&self, j: usize) -> T
    where
        T: Num<R, Mask = M>,
    {
        if SCALED {
            T::select(self.present[j], vnorm(self.get(j)), T::splat(R::max_value()))
        } else {
            self.root[j]
        }
    }
}

/// Packet j → i before the channel: the truth p_j − p_i, and what j sends in the scheme's
/// frame (the same in the relative frame, p_j in the global one).
#[inline(always)]
pub fn received<R: Real, T: Num<R>>(pos: &[V2<T>], i: usize, j: usize, frame: Frame) -> (V2<T>, V2<T>) {
    let truth = vsub(pos[j], pos[i]);
    match frame {
        Frame::Relative => (truth, truth),
        Frame::Global => (truth, pos[j]),
    }
}

/// Whether a robot at relative position `truth` is within communication range.
///
/// This function and the metrics below avoid `Option::map_or` and `Iterator::fold`: those
/// generic callees were not inlined into the SIMD engine's multiversioned step, so they ran as
/// baseline-SSE2 calls (with `vzeroupper` and their vectors through memory), 45 % of the
/// twin's time.
#[inline(always)]
pub fn in_range<R: Real, T: Num<R>>(truth: V2<T>, range: Option<R>) -> T::Mask {
    match range {
        None => T::mask(true),
        Some(r) => vnorm(truth).le(T::splat(r)),
    }
}

/// A scan for the smallest score: its robot, its belief, the runner-up's score, and whether
/// any robot had a score below the largest float.
#[derive(Clone, Copy, Debug)]
pub struct Scan<T: Copy, I, M> {
    pub at: I,
    pub r: V2<T>,
    pub best: T,
    pub second: T,
    pub found: M,
}

/// The smallest score of robots 0..n but `me` (strict `<`, so ties go to the lower index),
/// from the largest float. Without `n1` the score is |r_j|: n1 is the nearest robot. With it,
/// n1 is skipped and the score is the perimeter |r_j| + |r_j − r_n1|: n2.
#[inline(always)]
fn argmin_except<R: Real, T: Num<R>, const SCALED: bool>(
    b: &Beliefs<T, T::Mask>,
    me: usize,
    n1: Option<&Scan<T, T::Index, T::Mask>>,
) -> Scan<T, T::Index, T::Mask> {
    let max = T::splat(R::max_value());
    let mut s = Scan { at: T::index(me), r: [T::zero(); 2], best: max, second: max, found: T::mask(false) };
    // Slices of one length, so that indexing them in the loop needs no checks (through
    // `get` and `distance` the scans took 6 % more instructions); `root[j]` is
    // `distance::<R, false>(j)`.
    let n = b.len();
    let (x, y, root) = (&b.x[..n], &b.y[..n], &b.root[..n]);
    for j in 0..n {
        if j == me {
            continue;
        }
        let rj = [x[j], y[j]];
        let score = if SCALED { b.distance::<R, true>(j) } else { root[j] };
        let (v, other) = match n1 {
            None => (score, T::mask(true)),
            Some(n1) => (score + norm::<R, T, SCALED>(vsub(rj, n1.r)), !T::index_is(n1.at, j)),
        };
        let take = other & v.lt(s.best);
        let runner_up = other & !take & v.lt(s.second);
        s.second = T::select(take, s.best, T::select(runner_up, v, s.second));
        s.best = T::select(take, v, s.best);
        s.at = T::select_index(take, T::index(j), s.at);
        s.r = vselect(take, rj, s.r);
    }
    // A robot was taken exactly where the best score fell below the largest float it started
    // from (each take lowers it, strictly); a mask carried through the loop cost registers.
    s.found = s.best.lt(max);
    s
}

/// n1: the nearest robot.
#[inline(always)]
fn nearest<R: Real, T: Num<R>, const SCALED: bool>(b: &Beliefs<T, T::Mask>, me: usize) -> Scan<T, T::Index, T::Mask> {
    argmin_except::<R, T, SCALED>(b, me, None)
}

/// n2: the robot that closes the smallest perimeter |r_j| + |r_j − r_n1| with n1.
#[inline(always)]
fn smallest_perimeter<R: Real, T: Num<R>, const SCALED: bool>(
    b: &Beliefs<T, T::Mask>,
    me: usize,
    n1: &Scan<T, T::Index, T::Mask>,
) -> Scan<T, T::Index, T::Mask> {
    argmin_except::<R, T, SCALED>(b, me, Some(n1))
}

/// The neighbors a robot chose, their beliefs, and how clear the choice was: the smaller of
/// the gaps between the best and second-best score of n1 and of n2 (a near tie when tiny).
/// `found` fails with fewer than two robots in range.
#[derive(Clone, Copy, Debug)]
pub struct Selection<T: Copy, I, M> {
    pub n1: I,
    pub n2: I,
    pub r1: V2<T>,
    pub r2: V2<T>,
    /// The winning and the runner-up score of each scan (n1's, n2's).
    pub best: [T; 2],
    pub runner_up: [T; 2],
    pub found: M,
}

impl<T: Copy, I, M> Selection<T, I, M> {
    /// How clear the choice was: the smaller gap between a winner and its runner-up.
    pub fn margin<R: Real>(&self) -> T
    where
        T: Num<R>,
    {
        (self.runner_up[0] - self.best[0]).min(self.runner_up[1] - self.best[1])
    }
}

/// Step 3: the two neighbors of robot `me` from its beliefs.
#[inline(always)]
fn select_neighbors<R: Real, T: Num<R>, const SCALED: bool>(
    b: &Beliefs<T, T::Mask>,
    me: usize,
) -> Selection<T, T::Index, T::Mask> {
    let first = nearest::<R, T, SCALED>(b, me);
    let second = smallest_perimeter::<R, T, SCALED>(b, me, &first);
    Selection {
        n1: first.at,
        n2: second.at,
        r1: first.r,
        r2: second.r,
        best: [first.best, second.best],
        runner_up: [first.second, second.second],
        found: first.found & second.found,
    }
}

/// Steps 4 and 5: the displacement of a robot at the origin whose neighbors are believed at
/// r1 and r2, and whether it moves: not when |t| = 0.
#[inline(always)]
pub fn move_delta<R: Real, T: Num<R>>(r1: V2<T>, r2: V2<T>, k: &Consts<R>) -> (V2<T>, T::Mask) {
    move_delta_with::<R, T, true>(r1, r2, k)
}

#[inline(always)]
fn move_delta_with<R: Real, T: Num<R>, const SCALED: bool>(r1: V2<T>, r2: V2<T>, k: &Consts<R>) -> (V2<T>, T::Mask) {
    let half = T::c(0.5);
    let third = T::c(1.0 / 3.0);
    let m = [(r1[0] + r2[0]) * half, (r1[1] + r2[1]) * half];
    let t = vsub(r2, r1);
    let tn = norm::<R, T, SCALED>(t);
    let nu = [-t[1] / tn, t[0] / tn];
    // p_i − m = −m; negate ν when it points away from p_i.
    let nu = vselect((-vdot(m, nu)).lt(T::zero()), [-nu[0], -nu[1]], nu);
    let apex = T::splat(k.apex);
    let target = [m[0] + apex * nu[0], m[1] + apex * nu[1]];
    let c = [(r1[0] + r2[0]) * third, (r1[1] + r2[1]) * third];
    let cn = norm::<R, T, SCALED>(c);
    let u = vselect(cn.eq(T::zero()), nu, [-c[0] / cn, -c[1] / cn]);
    let e = target;
    let er_len = vdot(e, u);
    let er = [er_len * u[0], er_len * u[1]];
    let et = vsub(e, er);
    // Opaque to the vectoriser: two gains broadcast from the constants made it pair them
    // lane by lane ({gr, gt} against {er, et}), which interleaved even and odd lanes through
    // the whole move (shuffles and 4-lane halves: 10 % of the twin's instructions).
    let (gr, gt) = (black_box(T::splat(k.gain_radial)), black_box(T::splat(k.gain_tangential)));
    let moves = !tn.eq(T::zero());
    (vselect(moves, [gr * er[0] + gt * et[0], gr * er[1] + gt * et[1]], [T::zero(); 2]), moves)
}

/// Robot i's displacement and neighbor choice from its beliefs: steps 3 to 5. No move with
/// fewer than two robots in range.
#[inline(always)]
pub fn robot_update<R: Real, T: Num<R>>(
    b: &Beliefs<T, T::Mask>,
    i: usize,
    k: &Consts<R>,
) -> (V2<T>, Selection<T, T::Index, T::Mask>) {
    // The scans on the plain root first. A score that overflowed is +inf there and finite
    // (≥ 1.8e19) with `vnorm`; either way it loses to any score below 2⁶², so where both
    // choices scored below that, the scaled scans would choose the same, and the chosen beliefs
    // are too short for a norm of the move to overflow. Otherwise (some lane chose nothing, or
    // far away) the robot's update is redone with `vnorm`. (Only a runner-up's score, which
    // feeds the diagnostic `margin` and no table, can differ from the scaled scans'.)
    let plain = select_neighbors::<R, T, false>(b, i);
    let below = T::c(PLAIN_BELOW);
    // Each scan's lanes reduced apart: one mask of both made the vectoriser interleave the two
    // scans' scores, which put the scans in 4-lane halves with packs (16 % of the twin's
    // instructions).
    let (sel, (delta, _)) = if T::any(!plain.best[0].lt(below)) || T::any(!plain.best[1].lt(below)) {
        let sel = select_neighbors::<R, T, true>(b, i);
        (sel, move_delta_with::<R, T, true>(sel.r1, sel.r2, k))
    } else {
        (plain, move_delta_with::<R, T, false>(plain.r1, plain.r2, k))
    };
    (vselect(sel.found, delta, [T::zero(); 2]), sel)
}

/// Robot i's share of form_err: the mean |dist − d_u| to its two nearest robots, found on
/// squared distances (√ is monotone, so the same two result) with only their roots taken.
#[inline(always)]
pub fn form_err_term<R: Real, T: Num<R>>(pos: &[V2<T>], i: usize, spacing: R) -> T {
    let max = T::splat(R::max_value());
    let (mut a, mut b) = (max, max);
    for (j, &q) in pos.iter().enumerate() {
        if j == i {
            continue;
        }
        let d = vsub(q, pos[i]);
        let d2 = vdot(d, d);
        let below_a = d2.lt(a);
        b = T::select(below_a, a, T::select(d2.lt(b), d2, b));
        a = T::select(below_a, d2, a);
    }
    let sp = T::splat(spacing);
    ((a.sqrt() - sp).abs() + (b.sqrt() - sp).abs()) * T::c(0.5)
}

/// form_err: the robots' terms summed in robot order, over n.
#[inline(always)]
pub fn form_err<R: Real, T: Num<R>>(pos: &[V2<T>], spacing: R) -> T {
    let mut total = T::zero();
    for i in 0..pos.len() {
        total = total + form_err_term(pos, i, spacing);
    }
    total / T::c(pos.len() as f64)
}

/// l_α: the mean distance between the lossy and the ideal swarm, summed in robot order.
#[inline(always)]
pub fn l_alpha<R: Real, T: Num<R>>(lossy: &[V2<T>], ideal: &[V2<T>]) -> T {
    let mut total = T::zero();
    for (p, q) in lossy.iter().zip(ideal) {
        total = total + vnorm(vsub(*p, *q));
    }
    total / T::c(lossy.len() as f64)
}
