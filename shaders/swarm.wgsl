// The engine's kernel: the swarm on chip. One workgroup holds G trials of one run (run 0 the
// ideal twin, run 1 + k the lossy run of entry k of `cells`), one invocation per robot and trial, the trial
// fastest: neighboring invocations are the same robot of neighboring trials, so they take the
// same branches (the CPU engine's trial-per-lane layout, and a GPU's warp). It steps
// its swarms from P.step to P.step_end in one dispatch (every step on a hardware GPU; windows
// of steps on llvmpipe, which caps the loop iterations of an invocation at 65 535 in all).
//
// Positions live in workgroup memory, double-buffered by step parity, so one barrier per step
// separates a step's reads from the next step's writes. A robot's beliefs, link memories and
// link flags live in private arrays sized by the constant N (the header's), so loops over
// robots unroll. Global traffic per robot-step: the ideal position the lossy robots compare
// with (8 bytes) and 16 bytes of series per swarm-step.
//
// Metrics are reduced in robot order by robot 0 of each swarm, one step behind: the terms of
// step s are written before the barrier that ends iteration s and summed in iteration s + 1,
// while the robots already compute step s + 1. A cell that diverges (MODEL.md §6) is frozen by
// that reduction: its later series are its frozen values; the robots' later steps, which no
// longer reach any table, are computed and ignored.

// Per cell of this program's scheme SCHEME, in the host's order: (the cell's index in the
// plan, its channel chain's three thresholds: `Cell`).
@group(0) @binding(1) var<storage, read> cells: array<vec4<u32>>;
// Per cell and trial, cell·T + t: (diverge step + 1, or 0 while live; l_α and form_err of the
// last state that stands, as bits; packets drawn while live).
@group(0) @binding(2) var<storage, read_write> state: array<vec4<u32>>;
// Initial positions, t·N + i (model::start, placed on the host).
@group(0) @binding(3) var<storage, read> start: array<vec2<f32>>;
// The ideal twin's positions, (s·T + t)·N + i: written by run 0, read by the cells.
@group(0) @binding(4) var<storage, read_write> ideal: array<vec2<f32>>;
// Per cell, step, trial, (cell·(S + 1) + s)·T + t: (l_α, est_err sum, lost count as bits,
// form_err).
@group(0) @binding(5) var<storage, read_write> series: array<vec4<f32>>;
// Between windows of steps: word w of invocation g at w·P.save_stride + g (`load_robot`,
// `save_robot`, generated).
@group(0) @binding(6) var<storage, read_write> save: array<u32>;

const WG: u32 = G * N;
// Robot j of slot t at parity·WG + j·G + t.
var<workgroup> wpos: array<vec2<f32>, 2 * WG>;
// Per robot and parity: (l_α term, form_err term, est_err sum of the step into this state,
// counts: lost | drawn << 16 | NOT_FINITE).
var<workgroup> wterm: array<vec4<f32>, 2 * WG>;

var<private> bel: array<vec2<f32>, N>;
// |bel[j]|, or BIG for a robot out of range (model::step::Beliefs::distance).
var<private> dist: array<f32, N>;
// Link j, coordinate c at 2j + c.
var<private> mem: array<Mem, 2 * N>;
// Per link: history length (LEN_MASK), FRESH (out of range since its last packet), the
// channel chain's state (STATE_MASK from STATE_SHIFT; 0 not started) and consecutive losses
// (from RUN_SHIFT): model::channel::flags, generated into the header.
var<private> flags: array<u32, N>;
const NOT_FINITE: u32 = 0x80000000u;

// What the step into a state reported, kept for that state's terms.
struct Counts {
    err: f32,
    lost: u32,
    drawn: u32,
    finite: bool,
}

fn pack_counts(c: Counts) -> f32 {
    var bits = c.lost | (c.drawn << 16u);
    if (!c.finite) {
        bits = bits | NOT_FINITE;
    }
    return bitcast<f32>(bits);
}

// A cell: its index in the plan and its channel chain's thresholds (model::channel; t[0] is
// the loss threshold of α, 0 when the cell loses nothing).
struct Cell {
    index: u32,
    t: array<u32, 3>,
}

// The lossless step of the ideal twin (engine::reference::ideal_twin_into) for robot i.
fn ideal_step(base: u32, i: u32, me: vec2<f32>) -> vec2<f32> {
    for (var j = 0u; j < N; j++) {
        if (j == i) {
            continue;
        }
        let truth = wpos[base + j * G] - me;
        bel[j] = truth;
        dist[j] = select(BIG, vnorm(truth), in_range(truth));
    }
    return me + robot_update(i);
}

fn in_range(truth: vec2<f32>) -> bool {
    return P.has_range == 0u || vnorm(truth) <= P.range;
}

// Whether packet j → i is lost under the cell's channel; moves the link's chain
// (model::channel::channel_step; `channel_next` is generated from the chains).
fn channel_loses(cell: Cell, bits: u32, fl: ptr<function, u32>) -> bool {
    let next = channel_next(cell, (*fl >> STATE_SHIFT) & STATE_MASK, bits);
    if (chain_remembers()) {
        *fl = (*fl & ~(STATE_MASK << STATE_SHIFT)) | (next << STATE_SHIFT);
    }
    return chain_loses(next);
}

// One coordinate of an estimate: the scheme's prediction, or hold past the conceal horizon. A
// history is shifted in place (copying the whole memory cost 9 % on llvmpipe).
fn conceal(k: u32, received: bool, x: f32, len: u32, hold: bool) -> f32 {
    if (is_filter(SCHEME)) {
        // Past the horizon a filter returns its estimate without predicting (Memory::hold).
        if (hold) {
            return mem[k].w[0];
        }
        var m = mem[k];
        let v = memory_advance(SCHEME, &m, received, x, len);
        mem[k] = m;
        return v;
    }
    let h = array<f32, 4>(mem[k].w[0], mem[k].w[1], mem[k].w[2], mem[k].w[3]);
    var v = x;
    if (hold) {
        v = h[3];
    } else if (!received) {
        v = predict_history(SCHEME, h, len, P.eps);
    }
    mem[k].w[0] = h[1];
    mem[k].w[1] = h[2];
    mem[k].w[2] = h[3];
    mem[k].w[3] = v;
    return v;
}

// engine::reference::LossyState::step for robot i of trial `trial` at step s: its beliefs,
// link memories and flags, and its new position; `counts` gets what the step reports, `near`
// the scan of form_err at step s (the step sees every p_j − p_i anyway: one loop less).
fn lossy_step(cell: Cell, base: u32, i: u32, me: vec2<f32>, trial: u32, s: u32, counts: ptr<function, Counts>, near: ptr<function, Nearest>) -> vec2<f32> {
    let draws = s > 0u && cell.t[0] > 0u;
    // A run that never loses a packet believes what it receives: its memories cannot matter.
    let remembers = cell.t[0] > 0u;
    var group = 0xffffffffu;
    var w = vec4<u32>(0u);
    var c = Counts(0.0, 0u, 0u, true);
    for (var j = 0u; j < N; j++) {
        if (j == i) {
            continue;
        }
        if (draws && (j >> 2u) != group) {
            group = j >> 2u;
            w = loss_words(trial, s, i, group);
        }
        let pj = wpos[base + j * G];
        let truth = pj - me;
        nearer(near, vdot(truth, truth));
        var seen = truth;
        if (P.frame == FRAME_GLOBAL) {
            seen = pj;
        }
        if (P.noise > 0.0) {
            let z = noise_pair(trial, s, i, j);
            seen = vec2<f32>(seen.x + P.noise * z.x, seen.y + P.noise * z.y);
        }
        var fl = flags[j];
        dist[j] = BIG;
        if (!in_range(truth)) {
            flags[j] = fl | FRESH;
            continue;
        }
        // A new link (step 0, or back in range) starts on an arriving packet.
        let fresh = s == 0u || (P.has_range != 0u && (fl & FRESH) != 0u);
        var lost = false;
        if (!fresh && draws) {
            lost = channel_loses(cell, bits24(w[j & 3u]), &fl);
        }
        if (!fresh && s > 0u) {
            c.drawn = c.drawn + 1u;
        }
        var b = seen;
        if (fresh) {
            if (remembers) {
                mem[2u * j] = memory_start(SCHEME, seen.x);
                mem[2u * j + 1u] = memory_start(SCHEME, seen.y);
            }
            fl = 1u;
        } else if (remembers) {
            let len = fl & LEN_MASK;
            var run = 0u;
            if (lost) {
                run = (fl >> RUN_SHIFT) + 1u;
            }
            let hold = lost && run > P.horizon;
            b.x = conceal(2u * j, !lost, seen.x, len, hold);
            b.y = conceal(2u * j + 1u, !lost, seen.y, len, hold);
            fl = (fl & (STATE_MASK << STATE_SHIFT)) | (run << RUN_SHIFT) | min(len + 1u, 4u);
        }
        flags[j] = fl;
        var r = b;
        if (P.frame == FRAME_GLOBAL) {
            r = b - me;
        }
        bel[j] = r;
        dist[j] = vnorm(r);
        c.finite = c.finite && is_finite(r.x) && is_finite(r.y);
        if (lost) {
            c.err = c.err + vnorm(r - truth);
            c.lost = c.lost + 1u;
        }
    }
    *counts = c;
    return me + robot_update(i);
}

// The two smallest squared distances of a scan (model::step::form_err_term's).
struct Nearest {
    a: f32,
    c: f32,
}

fn nearer(n: ptr<function, Nearest>, d2: f32) {
    if (d2 < (*n).a) {
        (*n).c = (*n).a;
        (*n).a = d2;
    } else if (d2 < (*n).c) {
        (*n).c = d2;
    }
}

// Robot i's share of form_err from its two nearest squared distances: their roots only.
fn form_term(n: Nearest) -> f32 {
    return (abs(sqrt(n.a) - P.spacing) + abs(sqrt(n.c) - P.spacing)) * 0.5;
}

// Robot i's share of form_err on the positions at wpos[base..] (model::step::form_err_term),
// for the last state, which no step follows; `lossy_step` finds it during the step.
fn form_err_term(base: u32, i: u32, me: vec2<f32>) -> f32 {
    var near = Nearest(BIG, BIG);
    for (var j = 0u; j < N; j++) {
        if (j == i) {
            continue;
        }
        let d = wpos[base + j * G] - me;
        nearer(&near, vdot(d, d));
    }
    return form_term(near);
}

const TRANSITION_LIVE: u32 = 0u;
const TRANSITION_DIVERGED: u32 = 1u;
const TRANSITION_DISCARDED: u32 = 2u;

// model::diverge::judge: what a transition of a live cell means.
fn judge(beliefs_finite: bool, err: f32, l: f32, form: f32) -> u32 {
    if (!(beliefs_finite && is_finite(err) && is_finite(l) && is_finite(form))) {
        return TRANSITION_DISCARDED;
    } else if (l > P.diverge_limit) {
        return TRANSITION_DIVERGED;
    }
    return TRANSITION_LIVE;
}

fn series_at(cell: u32, s: u32, t: u32) -> u32 {
    return (cell * (P.steps + 1u) + s) * P.trials + t;
}

// State m of a swarm from its robots' terms at wterm[at + i·G], summed in robot order, then
// MODEL.md §6 as engine::reference::lossy_run_from: a transition with a value that is not
// finite is discarded and the cell frozen at the state before; one whose l_α exceeds the limit
// stands and freezes the cell. `st` is the cell's `state` entry.
fn settle(m: u32, at: u32, cell: u32, t: u32, st: ptr<function, vec4<u32>>) {
    let here = series_at(cell, m, t);
    if (m > 0u && (*st).x != 0u) {
        series[here] = vec4<f32>(bitcast<f32>((*st).y), 0.0, 0.0, bitcast<f32>((*st).z));
        return;
    }
    var l = 0.0;
    var f = 0.0;
    var e = 0.0;
    var lost = 0u;
    var drawn = 0u;
    var finite = true;
    for (var i = 0u; i < N; i++) {
        let r = wterm[at + i * G];
        l = l + r.x;
        f = f + r.y;
        e = e + r.z;
        let bits = bitcast<u32>(r.w);
        finite = finite && (bits & NOT_FINITE) == 0u;
        lost = lost + (bits & 0xffffu);
        drawn = drawn + ((bits >> 16u) & 0x7fffu);
    }
    l = l / f32(N);
    f = f / f32(N);
    if (m == 0u) {
        series[here] = vec4<f32>(l, 0.0, 0.0, f);
        *st = vec4<u32>(0u, bitcast<u32>(l), bitcast<u32>(f), 0u);
        return;
    }
    let verdict = judge(finite, e, l, f);
    if (verdict == TRANSITION_DISCARDED) {
        series[here] = vec4<f32>(bitcast<f32>((*st).y), 0.0, 0.0, bitcast<f32>((*st).z));
        (*st).x = m + 1u;
        return;
    }
    series[here] = vec4<f32>(l, 0.0, 0.0, f);
    series[here - P.trials].y = e;
    series[here - P.trials].z = bitcast<f32>(lost);
    var diverged = 0u;
    if (verdict == TRANSITION_DIVERGED) {
        diverged = m + 1u;
    }
    *st = vec4<u32>(diverged, bitcast<u32>(l), bitcast<u32>(f), (*st).w + drawn);
}

@compute @workgroup_size(WG)
fn swarm(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let w = wid.y * P.dispatch_width + wid.x;
    if (w >= P.workgroups) {
        return;
    }
    let run = P.run_base + w / P.groups;
    let slot = lid % G;
    let i = lid / G;
    let t = (w % P.groups) * G + slot;
    // A padding invocation (t beyond the chunk) steps with the others and writes nothing.
    let live = t < P.trials;
    let trial = P.trial_base + t;
    let g = run * P.groups * WG + (w % P.groups) * WG + lid;
    var cell = Cell(0u, array<u32, 3>(0u, 0u, 0u));
    if (run > 0u) {
        let c = cells[run - 1u];
        cell = Cell(c.x, array<u32, 3>(c.y, c.z, c.w));
    }
    var me = vec2<f32>(0.0, 0.0);
    var counts = Counts(0.0, 0u, 0u, true);
    var st = vec4<u32>(0u);
    if (P.step == 0u) {
        if (live) {
            me = start[t * N + i];
        }
    } else {
        me = load_robot(g, &counts);
        if (run > 0u && i == 0u && live) {
            st = state[cell.index * P.trials + t];
        }
    }
    wpos[(P.step % 2u) * WG + lid] = me;
    workgroupBarrier();
    for (var s = P.step; s < P.step_end; s++) {
        let cur = s % 2u;
        let base = cur * WG + slot;
        var next = me;
        if (run == 0u) {
            if (live) {
                ideal[(s * P.trials + t) * N + i] = me;
            }
            if (s < P.steps) {
                next = ideal_step(base, i, me);
            }
        } else {
            var q = me;
            if (live) {
                q = ideal[(s * P.trials + t) * N + i];
            }
            // The terms of state s: its l_α and form_err shares, and what the step into it
            // reported.
            let into = counts;
            var form: f32;
            if (s < P.steps) {
                var near = Nearest(BIG, BIG);
                next = lossy_step(cell, base, i, me, trial, s, &counts, &near);
                form = form_term(near);
            } else {
                form = form_err_term(base, i, me);
            }
            wterm[cur * WG + lid] = vec4<f32>(vnorm(me - q), form, into.err, pack_counts(into));
            if (s > P.step && i == 0u && live) {
                settle(s - 1u, (1u - cur) * WG + slot, cell.index, t, &st);
            }
        }
        if (s < P.steps) {
            me = next;
            wpos[(1u - cur) * WG + lid] = me;
        }
        workgroupBarrier();
    }
    if (run > 0u && i == 0u && live) {
        settle(P.step_end - 1u, ((P.step_end - 1u) % 2u) * WG + slot, cell.index, t, &st);
        state[cell.index * P.trials + t] = st;
    }
    if (P.step_end <= P.steps) {
        save_robot(g, me, counts);
    }
}
