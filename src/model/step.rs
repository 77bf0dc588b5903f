//! The geometry of one step and the metrics of a swarm (MODEL.md §2, §5).
//! `shaders/step.wgsl` mirrors this file function for function, in the same order.
//!
//! Every robot computes in coordinates relative to itself: a believed neighbor is the vector
//! r_j = ĉ_j − p_i. All formulas of §2 subtract p_i before they use ĉ_j, so this is the same
//! model in exact arithmetic; in floats it avoids rounding p_i in and out again, and it makes a
//! lossless run bit-identical to the ideal twin in both frames.

use crate::model::params::Consts;
use crate::model::real::Real;

pub type V2<R> = [R; 2];

#[inline(always)]
pub fn vadd<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline(always)]
pub fn vsub<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
pub fn vdot<R: Real>(a: V2<R>, b: V2<R>) -> R {
    a[0] * b[0] + a[1] * b[1]
}

#[inline(always)]
pub fn vnorm<R: Real>(a: V2<R>) -> R {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

/// What one robot believes of every robot, relative to itself (entry `me` unused), as separate
/// x and y columns.
#[derive(Clone, Debug)]
pub struct Beliefs<R> {
    pub x: Vec<R>,
    pub y: Vec<R>,
    /// Robots in C_i this step (all of them without a communication range).
    pub present: Vec<bool>,
}

impl<R: Real> Beliefs<R> {
    pub fn new(n: usize) -> Self {
        Beliefs { x: vec![R::zero(); n], y: vec![R::zero(); n], present: vec![true; n] }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    #[inline(always)]
    pub fn set(&mut self, j: usize, r: V2<R>) {
        self.x[j] = r[0];
        self.y[j] = r[1];
    }

    #[inline(always)]
    pub fn get(&self, j: usize) -> V2<R> {
        [self.x[j], self.y[j]]
    }

    /// |r_j|, or the largest float for a robot out of range (a strict `<` scan never picks it).
    #[inline(always)]
    pub fn distance(&self, j: usize) -> R {
        if self.present[j] {
            vnorm(self.get(j))
        } else {
            R::max_value()
        }
    }
}

/// Whether a robot at relative position `truth` is within communication range.
#[inline(always)]
pub fn in_range<R: Real>(truth: V2<R>, range: Option<R>) -> bool {
    range.is_none_or(|r| vnorm(truth) <= r)
}

/// The neighbors a robot chose, and how clear the choice was: the smaller of the gaps between
/// the best and second-best score of n1 and of n2 (a near tie when tiny).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Selection<R> {
    pub n1: usize,
    pub n2: usize,
    pub margin: R,
}

/// Index of the smallest score of robots 0..n, skipping `skip` (strict `<`, so ties go to the
/// lower index), with its gap to the runner-up. The scan starts from the largest float.
#[inline(always)]
fn argmin_except<R: Real>(n: usize, skip: [usize; 2], score: impl Fn(usize) -> R) -> Option<(usize, R)> {
    let (mut best, mut second) = (R::max_value(), R::max_value());
    let mut at = None;
    for j in 0..n {
        if j == skip[0] || j == skip[1] {
            continue;
        }
        let v = score(j);
        if v < best {
            second = best;
            best = v;
            at = Some(j);
        } else if v < second {
            second = v;
        }
    }
    at.map(|j| (j, second - best))
}

/// n1: the nearest robot.
#[inline]
pub fn nearest<R: Real>(b: &Beliefs<R>, me: usize) -> Option<(usize, R)> {
    argmin_except(b.len(), [me, me], |j| b.distance(j))
}

/// n2: the robot that closes the smallest perimeter |r_j| + |r_j − r_n1| with n1.
#[inline]
pub fn smallest_perimeter<R: Real>(b: &Beliefs<R>, me: usize, n1: usize) -> Option<(usize, R)> {
    let r1 = b.get(n1);
    argmin_except(b.len(), [me, n1], |j| b.distance(j) + vnorm(vsub(b.get(j), r1)))
}

/// Step 3: the two neighbors of robot `me` from its beliefs; None with fewer than two robots
/// in range.
#[inline]
pub fn select_neighbors<R: Real>(b: &Beliefs<R>, me: usize) -> Option<Selection<R>> {
    let (n1, gap1) = nearest(b, me)?;
    let (n2, gap2) = smallest_perimeter(b, me, n1)?;
    Some(Selection { n1, n2, margin: gap1.min(gap2) })
}

/// Steps 4 and 5: the displacement of a robot at the origin whose neighbors are believed at
/// r1 and r2; None when |t| = 0 (the robot does not move).
#[inline]
pub fn move_delta<R: Real>(r1: V2<R>, r2: V2<R>, k: &Consts<R>) -> Option<V2<R>> {
    let half = R::c(0.5);
    let third = R::c(1.0 / 3.0);
    let m = [(r1[0] + r2[0]) * half, (r1[1] + r2[1]) * half];
    let t = vsub(r2, r1);
    let tn = vnorm(t);
    if tn == R::zero() {
        return None;
    }
    let mut nu = [-t[1] / tn, t[0] / tn];
    // p_i − m = −m; negate ν when it points away from p_i.
    if -vdot(m, nu) < R::zero() {
        nu = [-nu[0], -nu[1]];
    }
    let target = [m[0] + k.apex * nu[0], m[1] + k.apex * nu[1]];
    let c = [(r1[0] + r2[0]) * third, (r1[1] + r2[1]) * third];
    let cn = vnorm(c);
    let u = if cn == R::zero() { nu } else { [-c[0] / cn, -c[1] / cn] };
    let e = target;
    let er_len = vdot(e, u);
    let er = [er_len * u[0], er_len * u[1]];
    let et = vsub(e, er);
    Some([k.gain_radial * er[0] + k.gain_tangential * et[0], k.gain_radial * er[1] + k.gain_tangential * et[1]])
}

/// Robot i's displacement and neighbor choice from its beliefs: steps 3 to 5.
#[inline]
pub fn robot_update<R: Real>(b: &Beliefs<R>, i: usize, k: &Consts<R>) -> (V2<R>, Option<Selection<R>>) {
    match select_neighbors(b, i) {
        None => ([R::zero(); 2], None),
        Some(sel) => (move_delta(b.get(sel.n1), b.get(sel.n2), k).unwrap_or([R::zero(); 2]), Some(sel)),
    }
}

/// Robot i's share of form_err: the mean |dist − d_u| to its two nearest robots, found on
/// squared distances (√ is monotone, so the same two result) with only their roots taken.
#[inline]
pub fn form_err_term<R: Real>(pos: &[V2<R>], i: usize, spacing: R) -> R {
    let (mut a, mut b) = (R::max_value(), R::max_value());
    for (j, &q) in pos.iter().enumerate() {
        if j == i {
            continue;
        }
        let d = vsub(q, pos[i]);
        let d2 = vdot(d, d);
        if d2 < a {
            b = a;
            a = d2;
        } else if d2 < b {
            b = d2;
        }
    }
    ((a.sqrt() - spacing).abs() + (b.sqrt() - spacing).abs()) * R::c(0.5)
}

/// form_err: the robots' terms summed in robot order, over n.
pub fn form_err<R: Real>(pos: &[V2<R>], spacing: R) -> R {
    let total = (0..pos.len()).fold(R::zero(), |acc, i| acc + form_err_term(pos, i, spacing));
    total / R::c(pos.len() as f64)
}

/// l_α: the mean distance between the lossy and the ideal swarm, summed in robot order.
pub fn l_alpha<R: Real>(lossy: &[V2<R>], ideal: &[V2<R>]) -> R {
    let total = lossy.iter().zip(ideal).fold(R::zero(), |acc, (p, q)| acc + vnorm(vsub(*p, *q)));
    total / R::c(lossy.len() as f64)
}
