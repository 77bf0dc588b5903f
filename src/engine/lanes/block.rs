//! One block of W trials in SIMD lanes: the ideal twin and every cell's lossy run, each trial
//! in its own lane. The step is `engine::reference`'s, rewritten with masks: a branch of the
//! reference becomes a condition per lane, both sides are computed and `select` keeps the
//! lane's own, so each lane computes exactly what the reference computes for its trial.
//!
//! The step's functions are compiled once per instruction set (`crate::simd`) and chosen at
//! run time; everything they call is `#[inline(always)]`, so it is compiled for the same set.

use super::num::{Lanes, Mask};
use crate::engine::reference::ideal_twin_into;
use crate::model::conceal::Memory;
use crate::model::diverge::{judge, Transition};
use crate::model::num::Num;
use crate::model::outcome::CellRun;
use crate::model::params::{Consts, Frame};
use crate::model::plan::{burst_thresholds, Cell, Plan, Point};
use crate::model::real::Real;
use crate::model::rng::{self, bits24, loss_words_lanes};
use crate::model::scheme::Scheme;
use crate::model::start::{place, TooDense};
use crate::model::step::{
    form_err, in_range, l_alpha, received, robot_update, root, vadd, vnorm, vselect, vsub, Beliefs, V2,
};
use crate::simd::simd_fn;
use std::any::Any;

type V<R, const W: usize> = V2<Lanes<R, W>>;

/// A worker's buffers, reused from block to block: nothing is allocated per trial or per
/// step, only the result series each trial returns.
pub struct Scratch<R, const W: usize> {
    /// One lane's start, as `model::start` places it.
    start: Vec<V2<R>>,
    pos0: Vec<V<R, W>>,
    /// The ideal twin, (S + 1)·n.
    ideal: Vec<V<R, W>>,
    pos: Vec<V<R, W>>,
    next: Vec<V<R, W>>,
    rel: Beliefs<Lanes<R, W>, Mask<W>>,
    /// Per link (i·n + j): consecutive losses, no memory yet (out of range since the last
    /// packet), Gilbert–Elliott chain started and in its bad state.
    lost_run: Vec<[u32; W]>,
    fresh: Vec<Mask<W>>,
    burst_started: Vec<Mask<W>>,
    burst_bad: Vec<Mask<W>>,
    /// Loss words of the receiving robot, per sender.
    words: Vec<[u32; W]>,
    /// The receiving robot's lost packets, per sender.
    lost_from: Vec<Mask<W>>,
    /// Per scheme code, the link memories of its type (a `Vec<M>`), kept for the next block.
    links: Vec<Option<Box<dyn Any + Send>>>,
}

impl<R: Real, const W: usize> Default for Scratch<R, W> {
    fn default() -> Self {
        Scratch {
            start: Vec::new(),
            pos0: Vec::new(),
            ideal: Vec::new(),
            pos: Vec::new(),
            next: Vec::new(),
            rel: Beliefs::new(0),
            lost_run: Vec::new(),
            fresh: Vec::new(),
            burst_started: Vec::new(),
            burst_bad: Vec::new(),
            words: Vec::new(),
            lost_from: Vec::new(),
            links: Scheme::ALL.iter().map(|_| None).collect(),
        }
    }
}

/// Places the block's starts (lane l: trial `trials[l]`) and computes its ideal twin.
pub fn twin<R: Real, const W: usize>(
    plan: &Plan,
    point: &Point,
    k: &Consts<R>,
    trials: [u32; W],
    s: &mut Scratch<R, W>,
) -> Result<(), TooDense> {
    let n = point.swarm.robots;
    s.pos0.clear();
    s.pos0.resize(n, [Lanes::zero(); 2]);
    for (l, &t) in trials.iter().enumerate() {
        place(plan.key, t, n, k, &mut s.start)?;
        for (p, q) in s.pos0.iter_mut().zip(&s.start) {
            p[0].0[l] = q[0];
            p[1].0[l] = q[1];
        }
    }
    s.rel.reset(n);
    s.next.clear();
    s.next.resize(n, [Lanes::zero(); 2]);
    ideal_block(point.swarm.steps, k, &s.pos0, &mut s.ideal, &mut s.rel, &mut s.next);
    Ok(())
}

simd_fn! {
    fn ideal_block<R: Real, const W: usize>(
        steps: usize,
        k: &Consts<R>,
        pos0: &[V<R, W>],
        traj: &mut Vec<V<R, W>>,
        rel: &mut Beliefs<Lanes<R, W>, Mask<W>>,
        next: &mut [V<R, W>],
    ) {
        ideal_twin_into(steps, k, pos0, traj, rel, next)
    }
}

/// Whether a point has none of range, burst channel, noise and conceal horizon: its blocks
/// then run a step compiled without them (`lossy_block::<.., true, ..>`).
pub fn plain(p: &Point) -> bool {
    p.swarm.range.is_none() && p.channel.burst.is_none() && p.channel.noise == 0.0 && p.swarm.conceal_horizon.is_none()
}

/// The link memories of `M` for a run of n robots, every one at its start.
fn memories<'a, R: Real, const W: usize, M: Memory<R, Lanes<R, W>> + 'static>(
    slot: &'a mut Option<Box<dyn Any + Send>>,
    len: usize,
    k: &Consts<R>,
) -> &'a mut Vec<M> {
    let v = slot.get_or_insert_with(|| Box::new(Vec::<M>::new()));
    let v = v.downcast_mut::<Vec<M>>().expect("one memory type per scheme code");
    v.clear();
    v.resize(len, M::start(Lanes::zero(), k));
    v
}

simd_fn! {
    /// One cell's lossy runs of the block's trials against the twin `twin` computed; `PLAIN`
    /// as `plain` says of the cell's point.
    pub fn lossy_block<R: Real, const W: usize, const PLAIN: bool, M: Memory<R, Lanes<R, W>> + 'static>(
        plan: &Plan,
        k: &Consts<R>,
        cell: &Cell,
        trials: [u32; W],
        s: &mut Scratch<R, W>,
    ) -> [CellRun; W] {
        let n = s.pos0.len();
        let steps = plan.steps(cell);
        let mut state = State {
            links: memories::<R, W, M>(&mut s.links[cell.scheme.code() as usize], n * n * 2, k),
            pos: &mut s.pos,
            next: &mut s.next,
            rel: &mut s.rel,
            lost_run: &mut s.lost_run,
            fresh: &mut s.fresh,
            burst_started: &mut s.burst_started,
            burst_bad: &mut s.burst_bad,
            words: &mut s.words,
            lost_from: &mut s.lost_from,
        };
        state.reset(&s.pos0);
        let mut runs: [CellRun; W] = std::array::from_fn(|_| CellRun::starting(steps));
        let ideal = &s.ideal;
        let (mut l, mut f) = (l_alpha(state.pos, &ideal[..n]), form_err(state.pos, k.spacing));
        let mut live = Mask::<W>::splat(true);
        for st in 0..=steps {
            for (lane, run) in runs.iter_mut().enumerate() {
                run.l.push(l.lane(lane).f64());
                run.form_err.push(f.lane(lane).f64());
            }
            // MODEL.md §6 per lane: a frozen lane's later steps are computed with the others
            // and ignored; once every lane is frozen nothing is computed.
            if st == steps || !live.any() {
                continue;
            }
            let c = state.step::<PLAIN>(plan, k, cell, trials, st);
            let later = &ideal[(st + 1) * n..(st + 2) * n];
            let (l1, f1) = (l_alpha(state.pos, later), form_err(state.pos, k.spacing));
            for (lane, run) in runs.iter_mut().enumerate() {
                if !live.at(lane) {
                    continue;
                }
                let err = c.err.lane(lane);
                match judge(c.finite.at(lane), err, l1.lane(lane), f1.lane(lane), k.diverge_limit) {
                    Transition::Discarded => {
                        live.set(lane, false);
                        run.diverge_step = Some(st + 1);
                    }
                    verdict => {
                        run.est_err_sum[st] = err.f64();
                        run.lost[st] = c.lost[lane];
                        run.packets += c.drawn[lane] as u64;
                        l.0[lane] = l1.0[lane];
                        f.0[lane] = f1.0[lane];
                        if verdict == Transition::Diverged {
                            live.set(lane, false);
                            run.diverge_step = Some(st + 1);
                        }
                    }
                }
            }
        }
        runs
    }
}

/// What one step reports, per lane (`engine::reference::StepCounts` of each trial).
struct Counts<R, const W: usize> {
    err: Lanes<R, W>,
    lost: [u32; W],
    drawn: [u32; W],
    finite: Mask<W>,
}

/// The lossy swarms of a block between steps (`engine::reference::LossyState`, per lane).
struct State<'a, R, const W: usize, M> {
    links: &'a mut Vec<M>,
    pos: &'a mut Vec<V<R, W>>,
    next: &'a mut Vec<V<R, W>>,
    rel: &'a mut Beliefs<Lanes<R, W>, Mask<W>>,
    lost_run: &'a mut Vec<[u32; W]>,
    fresh: &'a mut Vec<Mask<W>>,
    burst_started: &'a mut Vec<Mask<W>>,
    burst_bad: &'a mut Vec<Mask<W>>,
    words: &'a mut Vec<[u32; W]>,
    lost_from: &'a mut Vec<Mask<W>>,
}

#[inline(always)]
fn refill<T: Copy>(v: &mut Vec<T>, len: usize, x: T) {
    v.clear();
    v.resize(len, x);
}

impl<R: Real, const W: usize, M: Memory<R, Lanes<R, W>>> State<'_, R, W, M> {
    fn reset(&mut self, pos0: &[V<R, W>]) {
        let n = pos0.len();
        self.pos.clear();
        self.pos.extend_from_slice(pos0);
        self.next.clear();
        self.next.extend_from_slice(pos0);
        self.rel.reset(n);
        refill(self.lost_run, n * n, [0; W]);
        refill(self.fresh, n * n, Mask::splat(true));
        refill(self.burst_started, n * n, Mask::splat(false));
        refill(self.burst_bad, n * n, Mask::splat(false));
        refill(self.words, n.div_ceil(4) * 4, [0; W]);
        refill(self.lost_from, n, Mask::splat(false));
    }

    /// Step s → s + 1 of every lane, as `LossyState::step` does it for one trial.
    #[inline(always)]
    fn step<const PLAIN: bool>(
        &mut self,
        plan: &Plan,
        k: &Consts<R>,
        cell: &Cell,
        trials: [u32; W],
        s: usize,
    ) -> Counts<R, W> {
        let point = plan.point(cell);
        let n = self.pos.len();
        let frame = point.swarm.frame;
        let draws = s > 0 && cell.threshold > 0;
        // A plain block has none of these: its step is compiled without them.
        let range = if PLAIN { None } else { k.range };
        let burst = if PLAIN { None } else { point.channel.burst.map(|b| burst_thresholds(cell.alpha, b)) };
        let noise = if PLAIN { 0.0 } else { point.channel.noise };
        let horizon = if PLAIN { None } else { point.swarm.conceal_horizon };
        let zero = Lanes::zero();
        let none = Mask::splat(false);
        let mut err = zero;
        let (mut lost_count, mut drawn) = ([0u32; W], [0u32; W]);
        let mut finite = Mask::splat(true);
        for i in 0..n {
            if draws {
                for g in 0..n.div_ceil(4) {
                    let w = loss_words_lanes(plan.key, trials, s as u32, i as u32, g as u32);
                    self.words[4 * g..4 * g + 4].copy_from_slice(&w);
                }
            }
            let me = self.pos[i];
            let mut robot_err = zero;
            for j in 0..n {
                if j == i {
                    continue;
                }
                let (truth, mut seen) = received(self.pos, i, j, frame);
                if noise > 0.0 {
                    for (lane, &t) in trials.iter().enumerate() {
                        let (nx, ny) = rng::noise_pair::<R>(plan.key, t, s as u32, i as u32, j as u32);
                        seen[0].0[lane] = seen[0].0[lane] + R::c(noise) * nx;
                        seen[1].0[lane] = seen[1].0[lane] + R::c(noise) * ny;
                    }
                }
                let l = i * n + j;
                let present = in_range(truth, range);
                self.rel.present[j] = present;
                // A new link (step 0, or back in range) starts on an arriving packet; one out
                // of range is new when it returns.
                let start = Mask::splat(s == 0);
                let fresh = if range.is_some() { start | self.fresh[l] } else { start };
                self.fresh[l] = !present;
                let live = present & !fresh;
                let bits = self.words[j].map(bits24);
                let lost = if !draws {
                    none
                } else {
                    match burst {
                        None => live & Mask::below(bits, cell.threshold),
                        // The chain starts from its stationary law (bad with probability α).
                        Some((recover, fall)) => {
                            let (started, was_bad) = (self.burst_started[l], self.burst_bad[l]);
                            let moved = was_bad.choose(!Mask::below(bits, recover), Mask::below(bits, fall));
                            let bad = started.choose(moved, Mask::below(bits, cell.threshold));
                            self.burst_started[l] = started | live;
                            self.burst_bad[l] = live.choose(bad, was_bad);
                            live & bad
                        }
                    }
                };
                if burst.is_some() {
                    self.burst_started[l] = self.burst_started[l] & !(present & fresh);
                }
                if s > 0 {
                    live.add_to(&mut drawn);
                }
                let past_horizon = match horizon {
                    None => none,
                    Some(h) => {
                        let mut run = self.lost_run[l];
                        let mut past = none;
                        for (lane, r) in run.iter_mut().enumerate() {
                            if lost.at(lane) {
                                *r += 1;
                            } else if present.at(lane) {
                                *r = 0;
                            }
                            past.set(lane, lost.at(lane) && *r > h);
                        }
                        self.lost_run[l] = run;
                        past
                    }
                };
                let mut belief = [zero; 2];
                for c in 0..2 {
                    let old = self.links[l * 2 + c];
                    let mut stepped = old;
                    let mut b = stepped.step(seen[c], !lost, k);
                    if horizon.is_some() {
                        let mut held = old;
                        let h = held.hold();
                        stepped = M::select(past_horizon, held, stepped);
                        b = Lanes::select(past_horizon, h, b);
                    }
                    let mem = M::select(fresh, M::start(seen[c], k), stepped);
                    belief[c] = Lanes::select(fresh, seen[c], b);
                    self.links[l * 2 + c] = M::select(present, mem, old);
                }
                let r = match frame {
                    Frame::Relative => belief,
                    Frame::Global => vsub(belief, me),
                };
                self.rel.set(j, vselect(present, r, self.rel.get(j)));
                finite = finite & (!present | (r[0].is_finite() & r[1].is_finite()));
                // The plain root here; `robot_err` turns +inf where one overflowed.
                robot_err = robot_err + Lanes::select(lost, root(vsub(r, truth)), zero);
                self.lost_from[j] = lost;
                lost.add_to(&mut lost_count);
            }
            if Mask::any(robot_err.eq(Lanes::splat(R::infinity()))) {
                // Rare: a belief so far off that its error's squares overflowed. The same sum
                // again with `vnorm`, in the same order, as the reference engine computes it.
                robot_err = zero;
                for j in (0..n).filter(|&j| j != i) {
                    let truth = received(self.pos, i, j, frame).0;
                    robot_err = robot_err + Lanes::select(self.lost_from[j], vnorm(vsub(self.rel.get(j), truth)), zero);
                }
            }
            err = err + robot_err;
            let (delta, _) = robot_update(self.rel, i, k);
            self.next[i] = vadd(me, delta);
        }
        std::mem::swap(self.pos, self.next);
        Counts { err, lost: lost_count, drawn, finite }
    }
}
