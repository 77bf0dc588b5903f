//! Divergence (MODEL.md §6): what a transition s → s + 1 of a live cell means. The CPU engines
//! (`engine::reference::lossy_run_from`, `engine::lanes` per lane) and the GPU's reduction
//! (`judge` in shaders/swarm.wgsl) apply the same rule.
//!
//! MODEL.md freezes a cell "at its step-s values" when a value turns non-finite; those values
//! cannot be kept (they are not finite), so the step is discarded and the cell frozen at the
//! last finite state instead. Every value that reaches a table is then finite.

use crate::model::real::Real;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// The step stands and the cell goes on.
    Live,
    /// The step stands, l_α(s + 1) exceeds the limit: the cell freezes at step s + 1.
    Diverged,
    /// A belief, the step's error sum, l_α(s + 1) or form_err(s + 1) is not finite: the step
    /// is discarded, the cell freezes at step s's state and metrics, and the step's packets
    /// count nothing.
    Discarded,
}

/// The verdict on a transition from what it produced; `limit` is L_div·d_u.
pub fn judge<R: Real>(beliefs_finite: bool, err: R, l: R, form: R, limit: R) -> Transition {
    if !(beliefs_finite && err.is_finite() && l.is_finite() && form.is_finite()) {
        Transition::Discarded
    } else if l > limit {
        Transition::Diverged
    } else {
        Transition::Live
    }
}
