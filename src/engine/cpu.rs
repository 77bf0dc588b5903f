//! The reference engine (MODEL.md §2, §5): the ideal twin once per trial, then every cell's
//! lossy run against it. Trials run in parallel; each is a pure function of its index.

use crate::conceal::{with_memory, LinkMemory};
use crate::model::{self, form_err, initial_positions, move_delta, select_neighbors, sub, Beliefs, Consts, Frame, TooDense, V2};
use crate::plan::{Cell, Plan};
use crate::real::{Precision, Real};
use crate::results::{CellRun, TrialResult};
use crate::rng;
use rayon::prelude::*;
use std::ops::Range;

/// Neighbors of each robot at a step (None: it did not move).
pub type Neighbors = Option<(usize, usize)>;

/// Sees the lossy swarm after every step (for `trace`); the engine's hot path uses `()`.
pub trait Observer<R> {
    /// Positions at step s, and the neighbors each robot chose at step s (None at s = S).
    fn step(&mut self, s: usize, pos: &[V2<R>], neighbors: Option<&[Neighbors]>);
}

impl<R> Observer<R> for () {
    #[inline(always)]
    fn step(&mut self, _: usize, _: &[V2<R>], _: Option<&[Neighbors]>) {}
}

/// Runs trials `range` of the plan, in parallel, results in trial order.
pub fn run_chunk(plan: &Plan, precision: Precision, range: Range<u64>) -> Result<Vec<TrialResult>, TooDense> {
    fn go<R: Real>(plan: &Plan, range: Range<u64>) -> Result<Vec<TrialResult>, TooDense> {
        let k = plan.consts::<R>();
        range.into_par_iter().map(|t| run_trial(plan, &k, t)).collect()
    }
    match precision {
        Precision::F32 => go::<f32>(plan, range),
        Precision::F64 => go::<f64>(plan, range),
    }
}

/// One trial: its ideal twin and every cell.
pub fn run_trial<R: Real>(plan: &Plan, k: &Consts<R>, trial: u64) -> Result<TrialResult, TooDense> {
    let t = trial as u32;
    let pos0 = initial_positions(plan.key, t, plan.swarm.robots, k)?;
    let ideal = ideal_twin(plan, k, &pos0);
    let cells = plan.cells.iter().map(|cell| lossy_run(plan, k, cell, t, &pos0, &ideal, &mut ())).collect();
    Ok(TrialResult { trial, cells })
}

/// Robot i's displacement and neighbors from its beliefs (entry i unused).
#[inline]
fn robot_update<R: Real>(b: &mut Beliefs<R>, i: usize, k: &Consts<R>) -> (V2<R>, Neighbors) {
    match select_neighbors(b, i) {
        None => ([R::zero(); 2], None),
        Some((n1, n2)) => (move_delta(b.get(n1), b.get(n2), k).unwrap_or([R::zero(); 2]), Some((n1, n2))),
    }
}

#[inline(always)]
fn add<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] + b[0], a[1] + b[1]]
}

/// The lossless swarm: positions at s = 0..S, flattened (S + 1)·n.
pub fn ideal_twin<R: Real>(plan: &Plan, k: &Consts<R>, pos0: &[V2<R>]) -> Vec<V2<R>> {
    let n = pos0.len();
    let steps = plan.swarm.steps;
    let mut traj = Vec::with_capacity((steps + 1) * n);
    traj.extend_from_slice(pos0);
    let mut rel = Beliefs::new(n);
    let mut next = vec![[R::zero(); 2]; n];
    for s in 0..steps {
        let cur = &traj[s * n..(s + 1) * n];
        for i in 0..n {
            for j in 0..n {
                rel.set(j, sub(cur[j], cur[i]));
            }
            next[i] = add(cur[i], robot_update(&mut rel, i, k).0);
        }
        traj.extend_from_slice(&next);
    }
    traj
}

/// l_α: mean distance between two swarms.
fn mean_distance<R: Real>(a: &[V2<R>], b: &[V2<R>]) -> R {
    let total = a.iter().zip(b).fold(R::zero(), |acc, (p, q)| acc + model::norm(sub(*p, *q)));
    total / R::c(a.len() as f64)
}

/// One cell's lossy run of trial t against its ideal twin.
pub fn lossy_run<R: Real>(
    plan: &Plan,
    k: &Consts<R>,
    cell: &Cell,
    t: u32,
    pos0: &[V2<R>],
    ideal: &[V2<R>],
    obs: &mut impl Observer<R>,
) -> CellRun {
    with_memory!(cell.scheme, R, lossy_run_with(plan, k, cell, t, pos0, ideal, obs))
}

fn lossy_run_with<R: Real, M: LinkMemory<R>>(
    plan: &Plan,
    k: &Consts<R>,
    cell: &Cell,
    t: u32,
    pos0: &[V2<R>],
    ideal: &[V2<R>],
    obs: &mut impl Observer<R>,
) -> CellRun {
    let n = pos0.len();
    let steps = plan.swarm.steps;
    let frame = plan.swarm.frame;
    let groups = n.div_ceil(4);
    let mut run = CellRun {
        l: Vec::with_capacity(steps + 1),
        est_err_sum: vec![0.0; steps + 1],
        lost: vec![0; steps + 1],
        form_err: Vec::with_capacity(steps + 1),
        packets: (steps.saturating_sub(1) * n * (n - 1)) as u64,
    };
    let mut pos = pos0.to_vec();
    let mut next = pos.clone();
    let mut rel = Beliefs::new(n);
    let mut pair_dist = vec![R::zero(); n * n];
    let mut words = vec![0u32; groups * 4];
    let mut neighbors: Vec<Neighbors> = vec![None; n];
    // Link (i, j), coordinate c lives at (i·n + j)·2 + c; the diagonal is never touched.
    let mut links: Vec<M> = vec![M::start(R::zero(), k); n * n * 2];

    run.l.push(mean_distance(&pos, &ideal[..n]).f64());
    run.form_err.push(form_err(&pos, k.spacing, &mut pair_dist).f64());
    for s in 0..steps {
        let mut err = R::zero();
        let mut lost_count = 0u32;
        for i in 0..n {
            let draws = s > 0 && cell.threshold > 0;
            if draws {
                for g in 0..groups {
                    words[g * 4..g * 4 + 4]
                        .copy_from_slice(&rng::loss_words(plan.key, t, s as u32, i as u32, g as u32));
                }
            }
            let me = pos[i];
            for j in 0..n {
                if j == i {
                    continue;
                }
                let truth = sub(pos[j], me);
                let seen = match frame {
                    Frame::Relative => truth,
                    Frame::Global => pos[j],
                };
                let link = &mut links[(i * n + j) * 2..(i * n + j) * 2 + 2];
                let lost = draws && rng::bits24(words[j]) < cell.threshold;
                let belief = if s == 0 {
                    link[0] = M::start(seen[0], k);
                    link[1] = M::start(seen[1], k);
                    seen
                } else {
                    let arrived = |c: usize| (!lost).then_some(seen[c]);
                    [link[0].advance(arrived(0), k), link[1].advance(arrived(1), k)]
                };
                let r = match frame {
                    Frame::Relative => belief,
                    Frame::Global => sub(belief, me),
                };
                rel.set(j, r);
                if lost {
                    err = err + model::norm(sub(r, truth));
                    lost_count += 1;
                }
            }
            let (delta, nb) = robot_update(&mut rel, i, k);
            next[i] = add(me, delta);
            neighbors[i] = nb;
        }
        obs.step(s, &pos, Some(&neighbors));
        std::mem::swap(&mut pos, &mut next);
        run.est_err_sum[s] = err.f64();
        run.lost[s] = lost_count;
        run.l.push(mean_distance(&pos, &ideal[(s + 1) * n..(s + 2) * n]).f64());
        run.form_err.push(form_err(&pos, k.spacing, &mut pair_dist).f64());
    }
    obs.step(steps, &pos, None);
    run
}
