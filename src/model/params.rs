//! The parameters of one swarm and its channel (MODEL.md §1, §4 and the extensions of
//! docs/model.md §10), and the constants a step needs, computed once on the host.

use crate::model::real::Real;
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

impl Frame {
    /// The name experiment files use.
    pub fn name(self) -> &'static str {
        match self {
            Frame::Relative => "relative",
            Frame::Global => "global",
        }
    }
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
    /// L_div: a cell whose l_α exceeds this many d_u has diverged (MODEL.md §6).
    #[serde(default = "default_diverge_limit")]
    pub diverge_limit: f64,
    /// The simulated seconds `steps` was derived from (steps = duration / dt), where the file
    /// gave a duration rather than steps: a dt sweep then holds the horizon fixed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
}

/// MODEL.md §6: 100 d_u, unmistakably gone for a swarm a few d_u wide.
pub const DIVERGE_LIMIT: f64 = 100.0;

fn default_diverge_limit() -> f64 {
    DIVERGE_LIMIT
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
            diverge_limit: DIVERGE_LIMIT,
            duration: None,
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
/// transcendental function runs inside a step. The GPU receives the same values in its
/// `Params` (engine::gpu::shader).
#[derive(Clone, Copy, Debug)]
pub struct Consts<R> {
    pub spacing: R,
    pub eps: R,
    /// T, the step (s): a user scheme's `dt`.
    pub dt: R,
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
    /// L_div·d_u: l_α beyond this is divergence.
    pub diverge_limit: R,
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
            dt: R::c(p.dt),
            gain_radial: R::c(-(-p.gain_distance * p.dt).exp_m1()),
            gain_tangential: R::c(-(-p.gain_angle * p.dt).exp_m1()),
            apex: R::c(0.75f64.sqrt() * p.spacing),
            min_sep_sq: R::c(p.min_separation * p.min_separation),
            init_side: R::c(p.init_side),
            range: p.range.map(R::c),
            diverge_limit: R::c(p.diverge_limit * p.spacing),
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
