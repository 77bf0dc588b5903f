//! Parameters and the geometry of one step (MODEL.md §1, §2).
//!
//! Every robot computes in coordinates relative to itself: a believed neighbor is the vector
//! r_j = ĉ_j − p_i. All formulas of §2 subtract p_i before they use ĉ_j, so this is the same
//! model in exact arithmetic; in floats it avoids rounding p_i in and out again, and it makes a
//! lossless run bit-identical to the ideal twin in both frames. `shaders/step.wgsl` mirrors it.

use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Coordinates a scheme extrapolates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// p_j − p_i, the paper's local frame.
    #[default]
    Relative,
    /// p_j.
    Global,
}

/// The swarm parameters of MODEL.md §1, resolved (every default filled in).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwarmParams {
    pub robots: usize,
    pub spacing: f64,
    pub gain_distance: f64,
    pub gain_angle: f64,
    pub dt: f64,
    pub steps: usize,
    pub init_side: f64,
    pub min_separation: f64,
    pub frame: Frame,
    /// Consecutive estimates a link may make before further losses hold (None: no limit).
    #[serde(default)]
    pub conceal_horizon: Option<u32>,
    /// Communication range: a robot further away is not in C_i (None: unlimited).
    #[serde(default)]
    pub range: Option<f64>,
}

impl SwarmParams {
    /// MODEL.md §1 defaults for n robots.
    pub fn defaults(robots: usize) -> Self {
        SwarmParams {
            robots,
            spacing: 1.0,
            gain_distance: 1.0,
            gain_angle: 1.0,
            dt: 0.1,
            steps: 210,
            init_side: 2.0 * (robots as f64).sqrt(),
            min_separation: 0.1,
            frame: Frame::Relative,
            conceal_horizon: None,
            range: None,
        }
    }
}

/// Filter constants of MODEL.md §3 (units d_u²).
pub const EKF_Q: [f64; 3] = [1e-4, 1e-4, 1e-4];
pub const EKF_R: f64 = 1e-4;
pub const EKF_P0: [f64; 3] = [EKF_R, 1.0, 0.01];
pub const KFCV_Q: f64 = 1e-4;
pub const KFCV_R: f64 = 1e-4;
pub const KFCV_P0: [f64; 2] = [KFCV_R, 1.0];
/// ε = 1e−6·d_u, the schemes' guard against dividing by (almost) zero.
pub const EPS_PER_SPACING: f64 = 1e-6;
/// A swarm has converged while form_err stays below this many d_u.
pub const CONVERGED_PER_SPACING: f64 = 0.05;

/// Everything a step needs, computed once on the host in f64 and rounded to R, so no
/// transcendental function runs inside a step. The GPU receives the same values in a uniform.
#[derive(Clone, Copy, Debug)]
pub struct Consts<R> {
    pub spacing: R,
    pub eps: R,
    /// 1 − e^(−aT): the radial (distance) gain of one step.
    pub gain_radial: R,
    /// 1 − e^(−kT): the tangential (angle) gain of one step.
    pub gain_tangential: R,
    /// (√3/2)·d_u: height of the target triangle.
    pub apex: R,
    pub min_sep_sq: R,
    pub init_side: R,
    /// Communication range (None: unlimited).
    pub range: Option<R>,
    /// e^(−aT): the EKF's first β.
    pub ekf_beta0: R,
    pub ekf_q: [R; 3],
    pub ekf_r: R,
    pub ekf_p0: [R; 3],
    pub kfcv_q: R,
    pub kfcv_r: R,
    pub kfcv_p0: [R; 2],
}

impl<R: Real> Consts<R> {
    pub fn new(p: &SwarmParams) -> Self {
        let s2 = p.spacing * p.spacing;
        Consts {
            spacing: R::c(p.spacing),
            eps: R::c(EPS_PER_SPACING * p.spacing),
            gain_radial: R::c(-(-p.gain_distance * p.dt).exp_m1()),
            gain_tangential: R::c(-(-p.gain_angle * p.dt).exp_m1()),
            apex: R::c(0.75f64.sqrt() * p.spacing),
            min_sep_sq: R::c(p.min_separation * p.min_separation),
            init_side: R::c(p.init_side),
            range: p.range.map(R::c),
            ekf_beta0: R::c((-p.gain_distance * p.dt).exp()),
            // x and c are lengths (d_u²); β is a pure number.
            ekf_q: [R::c(EKF_Q[0] * s2), R::c(EKF_Q[1] * s2), R::c(EKF_Q[2])],
            ekf_r: R::c(EKF_R * s2),
            ekf_p0: [R::c(EKF_P0[0] * s2), R::c(EKF_P0[1] * s2), R::c(EKF_P0[2])],
            kfcv_q: R::c(KFCV_Q * s2),
            kfcv_r: R::c(KFCV_R * s2),
            kfcv_p0: [R::c(KFCV_P0[0] * s2), R::c(KFCV_P0[1] * s2)],
        }
    }
}

pub type V2<R> = [R; 2];

#[inline(always)]
pub fn sub<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
pub fn norm<R: Real>(a: V2<R>) -> R {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

#[inline(always)]
pub fn dot<R: Real>(a: V2<R>, b: V2<R>) -> R {
    a[0] * b[0] + a[1] * b[1]
}

/// Believed positions of every robot relative to one robot, as separate x and y columns so
/// the distance loops vectorise.
#[derive(Clone, Debug)]
pub struct Beliefs<R> {
    pub x: Vec<R>,
    pub y: Vec<R>,
    /// Robots in C_i (all of them without a communication range).
    pub present: Vec<bool>,
    /// Whether some robot is absent this step.
    pub any_absent: bool,
    dist: Vec<R>,
}

impl<R: Real> Beliefs<R> {
    pub fn new(n: usize) -> Self {
        Beliefs { x: vec![R::zero(); n], y: vec![R::zero(); n], present: vec![true; n], any_absent: false, dist: vec![R::zero(); n] }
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

    /// Marks robot j in or out of C_i for this step.
    #[inline(always)]
    pub fn set_present(&mut self, j: usize, present: bool) {
        self.present[j] = present;
        self.any_absent |= !present;
    }
}

/// Whether a robot at relative position `truth` is within communication range.
#[inline(always)]
pub fn in_range<R: Real>(truth: V2<R>, range: Option<R>) -> bool {
    range.is_none_or(|r| norm(truth) <= r)
}

/// Index of the smallest score, skipping `skip` (ties to the lower index), with its gap to
/// the runner-up. The scan starts from the largest float, as the shader's does.
#[inline(always)]
fn argmin_except<R: Real>(score: &[R], skip: [usize; 2]) -> Option<(usize, R)> {
    let (mut best, mut second) = (R::max_value(), R::max_value());
    let mut at = None;
    for (j, &v) in score.iter().enumerate() {
        if j == skip[0] || j == skip[1] {
            continue;
        }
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

/// The neighbors a robot chose, and how clear the choice was: the smaller of the gaps between
/// the best and second-best score of n1 and of n2 (a near tie when tiny).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Selection<R> {
    pub n1: usize,
    pub n2: usize,
    pub margin: R,
}

/// Step 3: the two neighbors of robot `me` from its beliefs (entry `me` ignored).
/// n1 is the nearest; n2 minimises the perimeter |r_j| + |r_j − r_n1|. Ties go to the lower
/// index.
pub fn select_neighbors<R: Real>(b: &mut Beliefs<R>, me: usize) -> Option<Selection<R>> {
    let Beliefs { x, y, dist, present, any_absent } = b;
    for ((d, &px), &py) in dist.iter_mut().zip(x.iter()).zip(y.iter()) {
        *d = (px * px + py * py).sqrt();
    }
    // Robots out of range score the largest float: the scans (strict <) never pick them.
    if *any_absent {
        dist.iter_mut().zip(present.iter()).filter(|(_, p)| !**p).for_each(|(d, _)| *d = R::max_value());
        *any_absent = false;
        present.iter_mut().for_each(|p| *p = true);
    }
    let (n1, gap1) = argmin_except(dist, [me, me])?;
    let (cx, cy) = (x[n1], y[n1]);
    // The perimeter score overwrites dist in place: each entry is read once, then replaced.
    for ((d, &px), &py) in dist.iter_mut().zip(x.iter()).zip(y.iter()) {
        let (ex, ey) = (px - cx, py - cy);
        *d = *d + (ex * ex + ey * ey).sqrt();
    }
    let (n2, gap2) = argmin_except(dist, [me, n1])?;
    Some(Selection { n1, n2, margin: gap1.min(gap2) })
}

/// Steps 4 and 5: the displacement of a robot at the origin whose neighbors are believed at
/// r1 and r2; None when |t| = 0 (the robot does not move).
#[inline]
pub fn move_delta<R: Real>(r1: V2<R>, r2: V2<R>, k: &Consts<R>) -> Option<V2<R>> {
    let half = R::c(0.5);
    let third = R::c(1.0 / 3.0);
    let m = [(r1[0] + r2[0]) * half, (r1[1] + r2[1]) * half];
    let t = sub(r2, r1);
    let tn = norm(t);
    if tn == R::zero() {
        return None;
    }
    let mut nu = [-t[1] / tn, t[0] / tn];
    // p_i − m = −m; negate ν when it points away from p_i.
    if -dot(m, nu) < R::zero() {
        nu = [-nu[0], -nu[1]];
    }
    let target = [m[0] + k.apex * nu[0], m[1] + k.apex * nu[1]];
    let c = [(r1[0] + r2[0]) * third, (r1[1] + r2[1]) * third];
    let cn = norm(c);
    let u = if cn == R::zero() { nu } else { [-c[0] / cn, -c[1] / cn] };
    let e = target;
    let er_len = dot(e, u);
    let er = [er_len * u[0], er_len * u[1]];
    let et = sub(e, er);
    Some([
        k.gain_radial * er[0] + k.gain_tangential * et[0],
        k.gain_radial * er[1] + k.gain_tangential * et[1],
    ])
}

/// form_err: mean over robots of the mean |dist − d_u| to its two nearest robots. The two
/// nearest are found on squared distances (√ is monotone, so the same two values result) and
/// only their roots are taken. `sq` is n×n scratch.
pub fn form_err<R: Real>(pos: &[V2<R>], spacing: R, sq: &mut [R]) -> R {
    let n = pos.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let d = sub(pos[j], pos[i]);
            let d2 = dot(d, d);
            sq[i * n + j] = d2;
            sq[j * n + i] = d2;
        }
    }
    let mut total = R::zero();
    for i in 0..n {
        let (mut a, mut b) = (R::max_value(), R::max_value());
        for (j, &d) in sq[i * n..(i + 1) * n].iter().enumerate() {
            if j == i {
                continue;
            }
            if d < a {
                b = a;
                a = d;
            } else if d < b {
                b = d;
            }
        }
        total = total + ((a.sqrt() - spacing).abs() + (b.sqrt() - spacing).abs()) * R::c(0.5);
    }
    total / R::c(n as f64)
}

/// Initial positions uniform in [0, L]², each robot redrawn until it is at least
/// min_separation from every robot before it (MODEL.md §4).
pub fn initial_positions<R: Real>(
    key: [u32; 2],
    trial: u32,
    n: usize,
    k: &Consts<R>,
) -> Result<Vec<V2<R>>, TooDense> {
    let mut pos: Vec<V2<R>> = Vec::with_capacity(n);
    for i in 0..n {
        let placed = (0..crate::rng::MAX_PLACEMENT_ATTEMPTS).find_map(|m| {
            let (wx, wy) = crate::rng::placement_words(key, trial, i as u32, m);
            let p = [k.init_side * R::c(crate::rng::uniform24(wx)), k.init_side * R::c(crate::rng::uniform24(wy))];
            let clear = pos.iter().all(|q| {
                let d = sub(p, *q);
                dot(d, d) >= k.min_sep_sq
            });
            clear.then_some(p)
        });
        match placed {
            Some(p) => pos.push(p),
            None => return Err(TooDense { trial, robot: i }),
        }
    }
    Ok(pos)
}

/// An initial configuration that could not be placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "trial {trial}: robot {robot} found no place at least min_separation from the others in 1000 draws; \
     the swarm is too dense: raise swarm.init_side or lower swarm.min_separation"
)]
pub struct TooDense {
    pub trial: u32,
    pub robot: usize,
}
