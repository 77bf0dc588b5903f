//! One block of W trials in SIMD lanes: the ideal twin and every cell's lossy run, each trial
//! in its own lane. The step is `engine::reference`'s, rewritten with masks: a branch of the
//! reference becomes a condition per lane, both sides are computed and `select` keeps the
//! lane's own, so each lane computes exactly what the reference computes for its trial.
//!
//! The step's functions are compiled once per instruction set (`crate::simd`) and chosen at
//! run time; everything they call is `#[inline(always)]`, so it is compiled for the same set.

use super::num::{lanes_of, Lanes, Mask};
use crate::engine::reference::ideal_twin_into;
use crate::model::channel::{channel_step, LinkWords};
use crate::model::conceal::{Memory, HISTORY};
use crate::model::diverge::{judge, Transition};
use crate::model::num::Num;
use crate::model::outcome::CellRun;
use crate::model::params::{Consts, Frame};
use crate::model::plan::{Cell, Plan, Point};
use crate::model::real::Real;
use crate::model::rng::{self, bits24, loss_words_lanes};
use crate::model::scheme::{Scheme, USER_CODE};
use crate::model::start::{place, TooDense};
use crate::model::step::{
    form_err, in_range, l_alpha, received, robot_update, root, vadd, vnorm, vselect, vsub, Beliefs, V2,
};
use crate::simd::simd_fn;
use std::any::Any;

type V<R, const W: usize> = V2<Lanes<R, W>>;

/// Lanes the ideal twin runs at: a block's twin is computed in parts this wide. At 16 lanes
/// (two AVX2 vectors per value) its neighbor scans spilled registers and the twin ran 1.3×
/// slower per trial than at 8, while the lossy step is faster at 16 (the same split of the
/// lossy step's scans measured slower: BENCHMARKS.md). Since the twin's belief loop stopped
/// being vectorised across robots, 16 lanes take 9 % fewer instructions but ran no faster.
pub const TWIN_LANES: usize = 8;
type Narrow<R> = Lanes<R, TWIN_LANES>;

/// A part of a block's twin (`TWIN_LANES` of its trials): start, trajectory, next positions
/// and a robot's beliefs.
struct TwinPart<R> {
    pos0: Vec<V2<Narrow<R>>>,
    traj: Vec<V2<Narrow<R>>>,
    next: Vec<V2<Narrow<R>>>,
    rel: Beliefs<Narrow<R>, Mask<TWIN_LANES>>,
}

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
    twin_part: TwinPart<R>,
    /// Per link (i·n + j): consecutive losses, no memory yet (out of range since the last
    /// packet), the channel chain's state.
    lost_run: Vec<[u32; W]>,
    fresh: Vec<Mask<W>>,
    chain: Vec<[u32; W]>,
    /// Loss words of the receiving robot, per sender.
    words: Vec<[u32; W]>,
    /// Every loss word of the block's run, step by step and receiver by receiver (each
    /// receiver's `words`), drawn once for all cells of a point when several draw: the words
    /// are the trial's, not the cell's (MODEL.md §4). Empty when each cell draws its own.
    shared_words: Vec<[u32; W]>,
    /// The receiving robot's packets of the step.
    inbox: Inbox<R, W>,
    /// Per scheme code (every user scheme shares one), the link memories of its type and
    /// their `Memory::Batch` (a `Links<M>`), kept for the next block.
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
            twin_part: TwinPart { pos0: Vec::new(), traj: Vec::new(), next: Vec::new(), rel: Beliefs::new(0) },
            lost_run: Vec::new(),
            fresh: Vec::new(),
            chain: Vec::new(),
            words: Vec::new(),
            shared_words: Vec::new(),
            inbox: Inbox::new(),
            links: (0..=USER_CODE).map(|_| None).collect(),
        }
    }
}

/// Bytes of a worker's `shared_words` at most (1.6 MB for the paper's swarm in f32); a larger
/// run draws its words per cell.
const SHARED_WORDS_BYTES: usize = 4 << 20;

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
    let steps = point.swarm.steps;
    s.ideal.clear();
    s.ideal.resize((steps + 1) * n, [Lanes::zero(); 2]);
    // The twin runs in parts of TWIN_LANES lanes, each scattered into the block's trajectory.
    let t = &mut s.twin_part;
    for p in 0..W / TWIN_LANES {
        t.pos0.clear();
        t.pos0.extend(s.pos0.iter().map(|v| v.map(|c| Lanes(lanes_of(c.0, p)))));
        t.rel.reset(n);
        refill(&mut t.next, n, [Lanes::zero(); 2]);
        ideal_block(steps, k, &t.pos0, &mut t.traj, &mut t.rel, &mut t.next);
        for (wide, part) in s.ideal.iter_mut().zip(&t.traj) {
            for c in 0..2 {
                wide[c].0[p * TWIN_LANES..(p + 1) * TWIN_LANES].copy_from_slice(&part[c].0);
            }
        }
    }
    Ok(())
}

/// The block's loss words at point `at`, drawn once into `shared_words` where several of its
/// cells draw them and they fit; else `shared_words` is left empty and each cell draws its own.
pub fn share_words<R: Real, const W: usize>(plan: &Plan, at: usize, trials: [u32; W], s: &mut Scratch<R, W>) {
    let swarm = &plan.points[at].swarm;
    let drawing = plan.cells.iter().filter(|c| c.point == at && c.threshold > 0).count();
    let len = swarm.steps * swarm.robots * swarm.robots.div_ceil(4) * 4;
    s.shared_words.clear();
    if drawing > 1 && len * size_of::<[u32; W]>() <= SHARED_WORDS_BYTES {
        loss_words_block(plan.key, trials, swarm.steps, swarm.robots, &mut s.shared_words);
    }
}

/// Receiver i's loss words at step s (`rng::loss_words_lanes` for each group of senders).
#[inline(always)]
fn receiver_words<const W: usize>(key: [u32; 2], trials: [u32; W], s: usize, i: usize, out: &mut [[u32; W]]) {
    for (g, w) in out.chunks_exact_mut(4).enumerate() {
        w.copy_from_slice(&loss_words_lanes(key, trials, s as u32, i as u32, g as u32));
    }
}

simd_fn! {
    /// Every receiver's loss words of steps 1..steps (step 0 draws none), in `shared_words`'s
    /// layout.
    fn loss_words_block<const W: usize>(key: [u32; 2], trials: [u32; W], steps: usize, n: usize, out: &mut Vec<[u32; W]>) {
        let per = n.div_ceil(4) * 4;
        out.resize(steps * n * per, [0; W]);
        for (at, words) in out.chunks_exact_mut(per).enumerate().skip(n) {
            receiver_words(key, trials, at / n, at % n, words);
        }
    }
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

/// Whether a point has none of range, noise and conceal horizon: its blocks then run a step
/// compiled without them (`lossy_block::<.., true, ..>`).
pub fn plain(p: &Point) -> bool {
    p.swarm.range.is_none() && p.channel.noise == 0.0 && p.swarm.conceal_horizon.is_none()
}

/// A cell's link memories and what their `predict_all` works in.
type Links<M, B> = (Vec<M>, B);

/// The link memories of `M` for a run of n robots, every one at its start.
fn memories<'a, R: Real, const W: usize, M: Memory<R, Lanes<R, W>> + 'static>(
    slot: &'a mut Option<Box<dyn Any + Send>>,
    len: usize,
    k: &Consts<R>,
) -> &'a mut Links<M, M::Batch> {
    let v = slot.get_or_insert_with(|| Box::new(Links::<M, M::Batch>::default()));
    let v = v.downcast_mut::<Links<M, M::Batch>>().expect("one memory type per scheme code");
    v.0.clear();
    v.0.resize(len, M::start(Lanes::zero(), k));
    v
}

/// One cell's lossy runs of the block's trials against the twin `twin` computed; `PLAIN` when
/// the cell's point has none of range, noise and conceal horizon (its step is compiled without
/// them, which made it 1.6× faster). Only the concealment of a robot's packets
/// (`conceal_inbox`) is compiled per scheme; the step around it once per precision.
pub fn lossy_block<R: Real, const W: usize, const PLAIN: bool, M: Memory<R, Lanes<R, W>> + 'static>(
    plan: &Plan,
    k: &Consts<R>,
    cell: &Cell,
    trials: [u32; W],
    s: &mut Scratch<R, W>,
) -> [CellRun; W] {
    let n = s.pos0.len();
    let steps = plan.steps(cell);
    let (links, batch) = memories::<R, W, M>(&mut s.links[cell.scheme.code() as usize], n * n * 2, k);
    let horizon = plan.point(cell).swarm.conceal_horizon.is_some();
    let mut conceal = |inbox: &mut Inbox<R, W>| {
        if inbox.step > 0 && cell.scheme.program().is_some() {
            predict_block::<R, W, M>(links, batch, cell.scheme, inbox, k);
        }
        conceal_inbox::<R, W, PLAIN, M>(links, inbox, horizon, k)
    };
    let mut state = State {
        pos: &mut s.pos,
        next: &mut s.next,
        rel: &mut s.rel,
        lost_run: &mut s.lost_run,
        fresh: &mut s.fresh,
        chain: &mut s.chain,
        words: &mut s.words,
        shared_words: &s.shared_words,
        inbox: &mut s.inbox,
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
        let later = &ideal[(st + 1) * n..(st + 2) * n];
        let c = lossy_step::<R, W, PLAIN>(&mut state, &mut conceal, plan, k, cell, trials, st, later);
        for (lane, run) in runs.iter_mut().enumerate() {
            if !live.at(lane) {
                continue;
            }
            let err = c.err.lane(lane);
            match judge(c.finite.at(lane), err, c.l.lane(lane), c.form_err.lane(lane), k.diverge_limit) {
                Transition::Discarded => {
                    live.set(lane, false);
                    run.diverge_step = Some(st + 1);
                }
                verdict => {
                    run.est_err_sum[st] = err.f64();
                    run.lost[st] = c.lost[lane];
                    run.packets += c.drawn[lane] as u64;
                    l.0[lane] = c.l.0[lane];
                    f.0[lane] = c.form_err.0[lane];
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

/// What one step reports, per lane (`engine::reference::StepCounts` of each trial), and the
/// metrics of the state it leads to.
struct Counts<R, const W: usize> {
    err: Lanes<R, W>,
    lost: [u32; W],
    drawn: [u32; W],
    finite: Mask<W>,
    l: Lanes<R, W>,
    form_err: Lanes<R, W>,
}

/// The packets of a step, per link (i·n + j): what `conceal_inbox` reads (what was seen, and
/// where it was lost, where the link is new, present, past the horizon) and writes (the
/// belief).
pub struct Inbox<R, const W: usize> {
    n: usize,
    /// The step s (→ s + 1) whose packets these are: at 0 every link starts.
    step: usize,
    seen: Vec<V<R, W>>,
    lost: Vec<Mask<W>>,
    fresh: Vec<Mask<W>>,
    present: Vec<Mask<W>>,
    past_horizon: Vec<Mask<W>>,
    belief: Vec<V<R, W>>,
    /// The link memories a user scheme predicts for (`Memory::predict_all`).
    wanted: Vec<usize>,
}

impl<R: Real, const W: usize> Inbox<R, W> {
    fn new() -> Self {
        Inbox {
            n: 0,
            step: 0,
            seen: Vec::new(),
            lost: Vec::new(),
            fresh: Vec::new(),
            present: Vec::new(),
            past_horizon: Vec::new(),
            belief: Vec::new(),
            wanted: Vec::new(),
        }
    }

    fn reset(&mut self, n: usize) {
        let (zero, none) = ([Lanes::zero(); 2], Mask::splat(false));
        self.n = n;
        refill(&mut self.seen, n * n, zero);
        refill(&mut self.belief, n * n, zero);
        for m in [&mut self.lost, &mut self.fresh, &mut self.present, &mut self.past_horizon] {
            refill(m, n * n, none);
        }
    }
}

simd_fn! {
    /// A user scheme's predictions for the step (`Memory::predict_all`) on the memories of
    /// the links that lost the packet in some lane (never the diagonal). Compiled apart from
    /// `conceal_inbox`, once per precision rather than per step variant: its code is large.
    fn predict_block<R: Real, const W: usize, M: Memory<R, Lanes<R, W>>>(
        links: &mut [M],
        batch: &mut M::Batch,
        scheme: Scheme,
        inbox: &mut Inbox<R, W>,
        k: &Consts<R>,
    ) {
        let n = inbox.n;
        inbox.wanted.clear();
        for i in 0..n {
            for j in (0..n).filter(|&j| j != i && Mask::any(inbox.lost[i * n + j])) {
                inbox.wanted.extend([(i * n + j) * 2, (i * n + j) * 2 + 1]);
            }
        }
        M::predict_all(links, &inbox.wanted, batch, scheme, k);
    }
}

simd_fn! {
    /// The link memories (link l, coordinate c at 2l + c) take the step's packets of `inbox`
    /// and give the beliefs, as `LossyState::step` does per link; the diagonal is skipped. A
    /// plain step has every link present and none past a horizon, and its links are all new
    /// or all not (step 0 or later): it stores only what was seen and lost, and from step
    /// `HISTORY` on every link memory is full.
    fn conceal_inbox<R: Real, const W: usize, const PLAIN: bool, M: Memory<R, Lanes<R, W>>>(
        links: &mut [M],
        inbox: &mut Inbox<R, W>,
        horizon: bool,
        k: &Consts<R>,
    ) {
        let n = inbox.n;
        for i in 0..n {
            for j in 0..n {
                if j == i {
                    continue;
                }
                let l = i * n + j;
                let (seen, lost) = (inbox.seen[l], inbox.lost[l]);
                let (fresh, present) = (inbox.fresh[l], inbox.present[l]);
                if PLAIN {
                    // Every link is present; at step 0 every one starts, later none does.
                    for c in 0..2 {
                        let m = &mut links[l * 2 + c];
                        inbox.belief[l][c] = match inbox.step {
                            0 => {
                                *m = M::start(seen[c], k);
                                seen[c]
                            }
                            s if s < HISTORY => m.step(seen[c], !lost, k),
                            _ => m.step_full(seen[c], !lost, k),
                        };
                    }
                    continue;
                }
                for c in 0..2 {
                    let old = links[l * 2 + c];
                    let mut stepped = old;
                    let mut b = stepped.step(seen[c], !lost, k);
                    if horizon {
                        let mut held = old;
                        let h = held.hold();
                        stepped = M::select(inbox.past_horizon[l], held, stepped);
                        b = Lanes::select(inbox.past_horizon[l], h, b);
                    }
                    let mem = M::select(fresh, M::start(seen[c], k), stepped);
                    inbox.belief[l][c] = Lanes::select(fresh, seen[c], b);
                    links[l * 2 + c] = M::select(present, mem, old);
                }
            }
        }
    }
}

/// The lossy swarms of a block between steps (`engine::reference::LossyState`, per lane; the
/// link memories are the caller's, reached through `lossy_step`'s `conceal`).
struct State<'a, R, const W: usize> {
    pos: &'a mut Vec<V<R, W>>,
    next: &'a mut Vec<V<R, W>>,
    rel: &'a mut Beliefs<Lanes<R, W>, Mask<W>>,
    lost_run: &'a mut Vec<[u32; W]>,
    fresh: &'a mut Vec<Mask<W>>,
    chain: &'a mut Vec<[u32; W]>,
    words: &'a mut Vec<[u32; W]>,
    shared_words: &'a [[u32; W]],
    inbox: &'a mut Inbox<R, W>,
}

#[inline(always)]
fn refill<T: Copy>(v: &mut Vec<T>, len: usize, x: T) {
    v.clear();
    v.resize(len, x);
}

impl<R: Real, const W: usize> State<'_, R, W> {
    fn reset(&mut self, pos0: &[V<R, W>]) {
        let n = pos0.len();
        self.pos.clear();
        self.pos.extend_from_slice(pos0);
        self.next.clear();
        self.next.extend_from_slice(pos0);
        self.rel.reset(n);
        refill(self.lost_run, n * n, [0; W]);
        refill(self.fresh, n * n, Mask::splat(true));
        refill(self.chain, n * n, [0; W]);
        refill(self.words, n.div_ceil(4) * 4, [0; W]);
        self.inbox.reset(n);
    }
}

simd_fn! {
    /// Step s → s + 1 of every lane, as `LossyState::step` does it for one trial, with l_α and
    /// form_err of the new state against the twin's `later` positions: every robot receives,
    /// `conceal(inbox)` turns the packets into beliefs, every robot moves.
    #[allow(clippy::too_many_arguments)]
    fn lossy_step<R: Real, const W: usize, const PLAIN: bool>(
        st: &mut State<'_, R, W>,
        conceal: &mut dyn FnMut(&mut Inbox<R, W>),
        plan: &Plan,
        k: &Consts<R>,
        cell: &Cell,
        trials: [u32; W],
        s: usize,
        later: &[V<R, W>],
    ) -> Counts<R, W> {
        let point = plan.point(cell);
        let n = st.pos.len();
        let frame = point.swarm.frame;
        let draws = s > 0 && cell.threshold > 0;
        // A plain step has none of these: it is compiled without them.
        let range = if PLAIN { None } else { k.range };
        let (chain, thresholds) = (*point.channel.model.chain(), plan.thresholds(cell));
        let noise = if PLAIN { 0.0 } else { point.channel.noise };
        let horizon = if PLAIN { None } else { point.swarm.conceal_horizon };
        let zero = Lanes::zero();
        let none = Mask::splat(false);
        let mut err = zero;
        let (mut lost_count, mut drawn) = ([0u32; W], [0u32; W]);
        let mut finite = Mask::splat(true);
        let inbox = &mut *st.inbox;
        inbox.step = s;
        // Rows of locals, not the buffers' fields: a store through one of those could, as far
        // as the compiler knows, change another's pointer, which it then reloaded and checked
        // at every link.
        let pos: &[V<R, W>] = st.pos;
        for i in 0..n {
            // The block's words where it drew them (read in place: copying them was 2 % of the
            // step), else the receiver's own.
            let per = st.words.len();
            let words: &[[u32; W]] = match st.shared_words.get((s * n + i) * per..(s * n + i + 1) * per) {
                Some(w) if draws => w,
                _ => {
                    if draws {
                        receiver_words(plan.key, trials, s, i, st.words);
                    }
                    st.words
                }
            };
            let words = &words[..n];
            let row = i * n..(i + 1) * n;
            let (link_fresh, link_chain, lost_run) =
                (&mut st.fresh[row.clone()], &mut st.chain[row.clone()], &mut st.lost_run[row.clone()]);
            let (seen_in, lost_in, fresh_in) =
                (&mut inbox.seen[row.clone()], &mut inbox.lost[row.clone()], &mut inbox.fresh[row.clone()]);
            let (present_in, past_in) = (&mut inbox.present[row.clone()], &mut inbox.past_horizon[row]);
            for j in (0..n).filter(|&j| j != i) {
                let (truth, mut seen) = received(pos, i, j, frame);
                if noise > 0.0 {
                    for (lane, &t) in trials.iter().enumerate() {
                        let (nx, ny) = rng::noise_pair::<R>(plan.key, t, s as u32, i as u32, j as u32);
                        seen[0].0[lane] = seen[0].0[lane] + R::c(noise) * nx;
                        seen[1].0[lane] = seen[1].0[lane] + R::c(noise) * ny;
                    }
                }
                let present = in_range(truth, range);
                // A new link (step 0, or back in range) starts on an arriving packet; one out
                // of range is new when it returns.
                let start = Mask::splat(s == 0);
                let fresh = if range.is_some() { start | link_fresh[j] } else { start };
                if range.is_some() {
                    link_fresh[j] = !present;
                }
                let live = present & !fresh;
                let bits = words[j].map(bits24);
                let lost = if draws { channel_step(&chain, &thresholds, &mut link_chain[j], bits, live) } else { none };
                if chain.remembers() {
                    // A link that (re)starts starts its chain again.
                    link_chain[j] = LinkWords::select(present & fresh, [0; W], link_chain[j]);
                }
                if s > 0 && !PLAIN {
                    live.add_to(&mut drawn);
                }
                match horizon {
                    None => {}
                    Some(h) => {
                        let mut past = none;
                        for (lane, r) in lost_run[j].iter_mut().enumerate() {
                            if lost.at(lane) {
                                *r += 1;
                            } else if present.at(lane) {
                                *r = 0;
                            }
                            past.set(lane, lost.at(lane) && *r > h);
                        }
                        past_in[j] = past;
                    }
                }
                lost.add_to(&mut lost_count);
                seen_in[j] = seen;
                lost_in[j] = lost;
                if !PLAIN {
                    fresh_in[j] = fresh;
                    present_in[j] = present;
                }
            }
        }
        if PLAIN && s > 0 {
            // Every link is present and none is new after step 0: every one drew.
            drawn = [(n * (n - 1)) as u32; W];
        }
        conceal(inbox);
        let inf = Lanes::splat(R::infinity());
        for i in 0..n {
            let me = st.pos[i];
            let mut robot_err = zero;
            // The beliefs' scores summed: finite only where every present belief is (a
            // non-finite belief's root is not; an absent one scores the largest float), so
            // the beliefs are checked one by one only where the sum is not finite.
            let mut scores = zero;
            let row = i * n..(i + 1) * n;
            let (seen, lost, belief) = (&inbox.seen[row.clone()], &inbox.lost[row.clone()], &inbox.belief[row.clone()]);
            let present = &inbox.present[row];
            // Robot j's belief relative to robot i, its estimation error added to `robot_err`.
            let mut belief_of = |j: usize| {
                // Without noise, what a relative-frame robot saw is the truth.
                let truth = if PLAIN && frame == Frame::Relative { seen[j] } else { received(pos, i, j, frame).0 };
                let r = match frame {
                    Frame::Relative => belief[j],
                    Frame::Global => vsub(belief[j], me),
                };
                // The plain root here; `robot_err` turns +inf where one overflowed.
                robot_err = robot_err + Lanes::select(lost[j], root(vsub(r, truth)), zero);
                r
            };
            if PLAIN {
                scores = st.rel.set_others_in_range::<R>(i, belief_of);
            } else {
                for j in (0..n).filter(|&j| j != i) {
                    let r = belief_of(j);
                    st.rel.set::<R>(j, vselect(present[j], r, st.rel.get(j)), present[j]);
                    scores = scores + st.rel.distance::<R, false>(j);
                }
            }
            if Mask::any(!scores.lt(inf)) {
                for j in (0..n).filter(|&j| j != i) {
                    let r = st.rel.get(j);
                    let present = if PLAIN { Mask::splat(true) } else { present[j] };
                    finite = finite & (!present | (r[0].is_finite() & r[1].is_finite()));
                }
            }
            if Mask::any(robot_err.eq(inf)) {
                // Rare: a belief so far off that its error's squares overflowed. The same sum
                // again with `vnorm`, in the same order, as the reference engine computes it.
                robot_err = zero;
                for j in (0..n).filter(|&j| j != i) {
                    let truth = received(st.pos, i, j, frame).0;
                    robot_err = robot_err + Lanes::select(lost[j], vnorm(vsub(st.rel.get(j), truth)), zero);
                }
            }
            err = err + robot_err;
            let (delta, _) = robot_update(st.rel, i, k);
            st.next[i] = vadd(me, delta);
        }
        std::mem::swap(st.pos, st.next);
        let (l, form_err) = (l_alpha(st.pos, later), form_err(st.pos, k.spacing));
        Counts { err, lost: lost_count, drawn, finite, l, form_err }
    }
}
