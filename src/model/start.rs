//! The initial state of a trial (MODEL.md §4): robots placed uniformly in [0, L]², each
//! redrawn until it is at least `min_separation` from every robot before it. Both engines
//! take their starts from here, so they are the same bits by construction.

use crate::model::params::Consts;
use crate::model::real::Real;
use crate::model::rng::{placement_words, uniform24, MAX_PLACEMENT_ATTEMPTS};
use crate::model::step::{vdot, vsub, V2};

/// Initial positions of trial `trial`: robot i's attempt m draws from its own counter.
pub fn initial_positions<R: Real>(key: [u32; 2], trial: u32, n: usize, k: &Consts<R>) -> Result<Vec<V2<R>>, TooDense> {
    let mut pos = Vec::with_capacity(n);
    place(key, trial, n, k, &mut pos)?;
    Ok(pos)
}

/// `initial_positions` into `pos` (cleared first), so an engine can reuse one buffer.
pub fn place<R: Real>(
    key: [u32; 2],
    trial: u32,
    n: usize,
    k: &Consts<R>,
    pos: &mut Vec<V2<R>>,
) -> Result<(), TooDense> {
    pos.clear();
    for i in 0..n {
        let placed = (0..MAX_PLACEMENT_ATTEMPTS).find_map(|m| {
            let (wx, wy) = placement_words(key, trial, i as u32, m);
            let p = [k.init_side * R::c(uniform24(wx)), k.init_side * R::c(uniform24(wy))];
            let clear = pos.iter().all(|q| {
                let d = vsub(p, *q);
                vdot(d, d) >= k.min_sep_sq
            });
            clear.then_some(p)
        });
        match placed {
            Some(p) => pos.push(p),
            None => return Err(TooDense { trial, robot: i }),
        }
    }
    Ok(())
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
