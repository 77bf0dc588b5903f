//! The reference engine (MODEL.md §2, §5): the ideal twin once per trial, then every cell's
//! lossy run against it. Trials run in parallel; each is a pure function of its index.

use crate::engine::{check_stop, TRIALS_DONE};
use crate::error::InputError;
use crate::model::channel::channel_step;
use crate::model::conceal::{LinkMemory, Memory};
use crate::model::diverge::{judge, Transition};
use crate::model::num::Num;
use crate::model::outcome::{CellRun, TrialResult};
use crate::model::params::{Consts, Frame};
use crate::model::plan::{Cell, Plan, Point};
use crate::model::real::{Precision, Real};
use crate::model::rng;
use crate::model::scheme::with_memory;
use crate::model::start::{initial_positions, TooDense};
use crate::model::step::{form_err, in_range, l_alpha, received, robot_update, vadd, vnorm, vsub, Beliefs, V2};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::Ordering;

/// Neighbors of each robot at a step (None: it did not move).
pub type Neighbors = Option<(usize, usize)>;

/// Sees the lossy swarm after every step (for `trace`); the engine's hot path uses `()`.
pub trait Observer<R> {
    /// Positions at step s, and the neighbors each robot chose at step s (None at s = S).
    fn step(&mut self, s: usize, pos: &[V2<R>], neighbors: Option<&[Neighbors]>);
    /// The cell froze (MODEL.md §6): from step `from` on, its values are those of step `held`.
    fn frozen(&mut self, _from: usize, _held: usize) {}
    /// After `step(s, …)` of a step that ran: whether the packet of link (i, j) was lost at s.
    fn lost(&mut self, _s: usize, _lost: &dyn Fn(usize, usize) -> bool) {}
}

impl<R> Observer<R> for () {
    #[inline(always)]
    fn step(&mut self, _: usize, _: &[V2<R>], _: Option<&[Neighbors]>) {}
}

/// Runs trials `range` of the plan, in parallel, results in trial order. Gives up (`Stopped`)
/// when a stop is asked for; a swarm too dense to place is bad input.
pub fn run_chunk(plan: &Plan, precision: Precision, range: Range<u64>) -> anyhow::Result<Vec<TrialResult>> {
    fn go<R: Real>(plan: &Plan, range: Range<u64>) -> anyhow::Result<Vec<TrialResult>> {
        let consts = plan.consts::<R>();
        range
            .into_par_iter()
            .map(|t| {
                check_stop()?;
                let r = run_trial(plan, &consts, t).map_err(|e| InputError::new(e.to_string()))?;
                TRIALS_DONE.fetch_add(1, Ordering::Relaxed);
                Ok(r)
            })
            .collect()
    }
    match precision {
        Precision::F32 => go::<f32>(plan, range),
        Precision::F64 => go::<f64>(plan, range),
    }
}

/// A point's start and ideal twin within one trial.
struct Twin<R> {
    point: usize,
    pos0: Vec<V2<R>>,
    ideal: Vec<V2<R>>,
}

/// One trial: every cell in plan order, each against its point's start and ideal twin
/// (computed once per run of cells of one point); `consts` are the points' constants
/// (`Plan::consts`).
pub fn run_trial<R: Real>(plan: &Plan, consts: &[Consts<R>], trial: u64) -> Result<TrialResult, TooDense> {
    let t = trial as u32;
    let mut twin: Option<Twin<R>> = None;
    let mut cells = Vec::with_capacity(plan.cells.len());
    for cell in &plan.cells {
        let (point, k) = (plan.point(cell), &consts[cell.point]);
        if twin.as_ref().is_none_or(|w| w.point != cell.point) {
            let pos0 = initial_positions(plan.key, t, point.swarm.robots, k)?;
            let ideal = ideal_twin(point, k, &pos0);
            twin = Some(Twin { point: cell.point, pos0, ideal });
        }
        let w = twin.as_ref().expect("set above");
        cells.push(lossy_run(plan, k, cell, t, &w.pos0, &w.ideal, &mut ()));
    }
    Ok(TrialResult { trial, cells })
}

/// The lossless swarm of a point: positions at s = 0..S, flattened (S + 1)·n.
pub fn ideal_twin<R: Real>(point: &Point, k: &Consts<R>, pos0: &[V2<R>]) -> Vec<V2<R>> {
    let mut traj = Vec::new();
    let n = pos0.len();
    ideal_twin_into(point.swarm.steps, k, pos0, &mut traj, &mut Beliefs::new(n), &mut vec![[R::zero(); 2]; n]);
    traj
}

/// `ideal_twin` into `traj`, on one trial's floats or a block's (`engine::lanes`), with
/// `rel` and `next` (n each) as scratch.
#[inline(always)]
pub fn ideal_twin_into<R: Real, T: Num<R>>(
    steps: usize,
    k: &Consts<R>,
    pos0: &[V2<T>],
    traj: &mut Vec<V2<T>>,
    rel: &mut Beliefs<T, T::Mask>,
    next: &mut [V2<T>],
) {
    let n = pos0.len();
    traj.clear();
    traj.extend_from_slice(pos0);
    for s in 0..steps {
        let cur = &traj[s * n..(s + 1) * n];
        for i in 0..n {
            // Entry i is never read (`Beliefs`). Without a range every robot stays present
            // from `reset` on, so only the beliefs are set.
            match k.range {
                None => {
                    rel.set_others_in_range::<R>(i, |j| vsub(cur[j], cur[i]));
                }
                Some(_) => {
                    for j in (0..n).filter(|&j| j != i) {
                        let truth = vsub(cur[j], cur[i]);
                        rel.set::<R>(j, truth, in_range(truth, k.range));
                    }
                }
            }
            next[i] = vadd(cur[i], robot_update(rel, i, k).0);
        }
        traj.extend_from_slice(next);
    }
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
    with_memory!(cell.scheme, R, lossy_run_from::<R>(plan, k, cell, t, LossyState::new(pos0, k), ideal, obs))
}

/// What one step of a lossy run reports.
pub struct StepCounts<R> {
    /// Σ |ĉ_ij − p_j| over the packets lost.
    pub err: R,
    pub lost: u32,
    /// Packets that could have been lost (in range, on a link that has memory).
    pub drawn: u32,
    /// Whether every belief of the step was finite.
    pub finite: bool,
}

/// `LossyState::link_state`.
#[derive(Clone, Copy, Debug)]
pub struct LinkState {
    pub lost_run: u32,
    pub fresh: bool,
    /// The channel chain's state (0: not started).
    pub chain: u32,
}

/// The lossy swarm of one cell between steps: positions and link memories. A run is a
/// sequence of `step` calls; the GPU agreement tests load such a state into the GPU engine.
#[derive(Clone)]
pub struct LossyState<R: Real, M: LinkMemory<R>> {
    pub pos: Vec<V2<R>>,
    /// Link (i, j), coordinate c at (i·n + j)·2 + c; the diagonal is never touched.
    pub links: Vec<M>,
    /// What a user scheme's program predicts in (`Memory::predict_all`), and the memories
    /// it predicts for: every link but the diagonal (i, i), which no robot receives (listed
    /// on a user scheme's first step).
    batch: <M as Memory<R, R>>::Batch,
    off_diagonal: Vec<usize>,
    /// The robots' neighbors and selection margins of the last step.
    pub neighbors: Vec<Neighbors>,
    pub margins: Vec<R>,
    /// Consecutive losses of each link (i·n + j), for the conceal horizon.
    lost_run: Vec<u32>,
    /// Links without memory (out of range since their last packet): they restart on arrival.
    fresh: Vec<bool>,
    /// The channel chain's state of each link (`model::channel`; 0: not started).
    chain: Vec<u32>,
    next: Vec<V2<R>>,
    rel: Beliefs<R, bool>,
    words: Vec<u32>,
}

impl<R: Real, M: LinkMemory<R>> LossyState<R, M> {
    pub fn new(pos0: &[V2<R>], k: &Consts<R>) -> Self {
        let n = pos0.len();
        LossyState {
            pos: pos0.to_vec(),
            links: vec![M::start(R::zero(), k); n * n * 2],
            batch: Default::default(),
            off_diagonal: Vec::new(),
            neighbors: vec![None; n],
            margins: vec![R::infinity(); n],
            lost_run: vec![0; n * n],
            fresh: vec![true; n * n],
            chain: vec![0; n * n],
            next: pos0.to_vec(),
            rel: Beliefs::new(n),
            words: vec![0; n.div_ceil(4) * 4],
        }
    }

    /// Step s → s + 1 of trial t: the summed estimation error and the counts of the packets
    /// lost and drawn at step s.
    pub fn step(&mut self, plan: &Plan, k: &Consts<R>, cell: &Cell, t: u32, s: usize) -> StepCounts<R> {
        let point = plan.point(cell);
        let n = self.pos.len();
        let frame = point.swarm.frame;
        let draws = s > 0 && cell.threshold > 0;
        let (chain, thresholds) = (point.channel.model.chain(), plan.thresholds(cell));
        let noise = point.channel.noise;
        let mut err = R::zero();
        let (mut lost_count, mut drawn) = (0u32, 0u32);
        let mut finite = true;
        if cell.scheme.program().is_some() {
            // Listed on a user scheme's first step only: a built-in never reads the list.
            if self.off_diagonal.is_empty() {
                self.off_diagonal = (0..n * n * 2).filter(|m| (m / 2) % (n + 1) != 0).collect();
            }
            <M as Memory<R, R>>::predict_all(&mut self.links, &self.off_diagonal, &mut self.batch, cell.scheme, k);
        }
        for i in 0..n {
            if draws {
                for (g, w) in self.words.chunks_exact_mut(4).enumerate() {
                    w.copy_from_slice(&rng::loss_words(plan.key, t, s as u32, i as u32, g as u32));
                }
            }
            let me = self.pos[i];
            // Per-robot partial sums, then over robots: the GPU adds in the same order.
            let mut robot_err = R::zero();
            for j in 0..n {
                if j == i {
                    continue;
                }
                let (truth, mut seen) = received(&self.pos, i, j, frame);
                if noise > 0.0 {
                    let (nx, ny) = rng::noise_pair::<R>(plan.key, t, s as u32, i as u32, j as u32);
                    seen = [seen[0] + R::c(noise) * nx, seen[1] + R::c(noise) * ny];
                }
                let l = i * n + j;
                let present = in_range(truth, k.range);
                if !present {
                    self.rel.absent::<R>(j);
                    self.fresh[l] = true;
                    continue;
                }
                let link = &mut self.links[l * 2..l * 2 + 2];
                // A new link (step 0, or back in range) starts on an arriving packet.
                let fresh = s == 0 || (k.range.is_some() && self.fresh[l]);
                let bits = rng::bits24(self.words[j]);
                let lost = channel_step(chain, &thresholds, &mut self.chain[l], bits, !fresh && draws);
                drawn += u32::from(!fresh && s > 0);
                let belief = if fresh {
                    link[0] = M::start(seen[0], k);
                    link[1] = M::start(seen[1], k);
                    self.fresh[l] = false;
                    self.lost_run[l] = 0;
                    self.chain[l] = 0;
                    seen
                } else if !lost {
                    self.lost_run[l] = 0;
                    [link[0].advance(Some(seen[0]), k), link[1].advance(Some(seen[1]), k)]
                } else {
                    let run = &mut self.lost_run[l];
                    *run += 1;
                    if point.swarm.conceal_horizon.is_some_and(|h| *run > h) {
                        [link[0].hold(), link[1].hold()]
                    } else {
                        [link[0].advance(None, k), link[1].advance(None, k)]
                    }
                };
                let r = match frame {
                    Frame::Relative => belief,
                    Frame::Global => vsub(belief, me),
                };
                self.rel.set::<R>(j, r, true);
                finite &= r[0].is_finite() && r[1].is_finite();
                if lost {
                    robot_err = robot_err + vnorm(vsub(r, truth));
                    lost_count += 1;
                }
            }
            err = err + robot_err;
            let (delta, sel) = robot_update(&self.rel, i, k);
            self.next[i] = vadd(me, delta);
            self.neighbors[i] = sel.found.then_some((sel.n1, sel.n2));
            self.margins[i] = if sel.found { sel.margin() } else { R::infinity() };
        }
        std::mem::swap(&mut self.pos, &mut self.next);
        StepCounts { err, lost: lost_count, drawn, finite }
    }

    /// What link l = i·n + j carries besides its memory: the consecutive losses, whether it
    /// is out of range since its last packet, its channel chain state (GPU agreement checks
    /// load it with the memories).
    pub fn link_state(&self, l: usize) -> LinkState {
        LinkState { lost_run: self.lost_run[l], fresh: self.fresh[l], chain: self.chain[l] }
    }

    /// Positions before the last step.
    pub fn previous(&self) -> &[V2<R>] {
        &self.next
    }

    /// Discards the last step's move: the positions are those before it again.
    pub fn undo(&mut self) {
        std::mem::swap(&mut self.pos, &mut self.next);
    }
}

/// A lossy run of trial t from `state` at step 0 (its positions and memories), with the
/// divergence rule of MODEL.md §6.
pub fn lossy_run_from<R: Real, M: LinkMemory<R>>(
    plan: &Plan,
    k: &Consts<R>,
    cell: &Cell,
    t: u32,
    mut state: LossyState<R, M>,
    ideal: &[V2<R>],
    obs: &mut impl Observer<R>,
) -> CellRun {
    let n = state.pos.len();
    let steps = plan.steps(cell);
    let mut run = CellRun::starting(steps);
    let (mut l, mut f) = (l_alpha(&state.pos, &ideal[..n]), form_err(&state.pos, k.spacing));
    run.l.push(l.f64());
    run.form_err.push(f.f64());
    for s in 0..steps {
        // MODEL.md §6: a frozen cell keeps its positions and metrics and sends no packets.
        if run.diverge_step.is_none() {
            let c = state.step(plan, k, cell, t, s);
            let (l1, f1) = (l_alpha(&state.pos, &ideal[(s + 1) * n..(s + 2) * n]), form_err(&state.pos, k.spacing));
            match judge(c.finite, c.err, l1, f1, k.diverge_limit) {
                Transition::Discarded => {
                    state.undo();
                    obs.step(s, &state.pos, None);
                    obs.frozen(s + 1, s);
                    run.diverge_step = Some(s + 1);
                }
                verdict => {
                    obs.step(s, state.previous(), Some(&state.neighbors));
                    // A link's run of losses is nonzero after step s exactly when its packet was lost.
                    obs.lost(s, &|i, j| state.link_state(i * n + j).lost_run > 0);
                    run.est_err_sum[s] = c.err.f64();
                    run.lost[s] = c.lost;
                    run.packets += c.drawn as u64;
                    (l, f) = (l1, f1);
                    if verdict == Transition::Diverged {
                        obs.frozen(s + 1, s + 1);
                        run.diverge_step = Some(s + 1);
                    }
                }
            }
        } else {
            obs.step(s, &state.pos, None);
        }
        run.l.push(l.f64());
        run.form_err.push(f.f64());
    }
    obs.step(steps, &state.pos, None);
    run
}
