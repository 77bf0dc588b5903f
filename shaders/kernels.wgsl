// The engine's kernel. Layout: one invocation per (run, robot, trial) and one dispatch per
// step, the ideal twin being run 0 of the same dispatch. Chosen over one invocation per run
// looping over steps: that keeps only trials × runs lanes busy, and llvmpipe (the CI adapter)
// caps the loop iterations of one invocation at 65535 in all, which a multi-step loop exceeds;
// per robot and step, an invocation loops O(n) times. Invocations of one run and robot are
// neighbors across trials: same scheme, same branches, coalesced words.
//
// The three phases of a step are one entry point, `advance`, switched by P.phase: llvmpipe
// recompiles a shader whenever the pipeline changes, which costs ~15 ms a switch; with one
// pipeline a step costs three dispatches and no recompilation.

fn invocation(gid: vec3<u32>) -> u32 {
    return gid.y * P.dispatch_width + gid.x;
}

fn pos_at(b: u32, run: u32, i: u32, t: u32) -> u32 {
    return ((b * P.runs + run) * P.n + i) * P.trials + t;
}

fn rel_base(run: u32, i: u32, t: u32) -> u32 {
    return (run * P.n + i) * P.n * P.trials + t;
}

fn link_at(cell: u32, i: u32, j: u32, c: u32, t: u32) -> u32 {
    return (((cell * P.n + i) * P.n + j) * 2u + c) * P.link_words * P.trials + t;
}

fn series_at(cell: u32, s: u32, t: u32) -> u32 {
    return (cell * (P.steps + 1u) + s) * P.trials + t;
}

// The top bit of a robot's lost count: one of its beliefs was not finite.
const NOT_FINITE: u32 = 0x80000000u;

fn state_at(cell: u32, t: u32) -> u32 {
    return cell * P.trials + t;
}

fn robot_at(cell: u32, i: u32, t: u32) -> u32 {
    return (cell * P.n + i) * P.trials + t;
}

@compute @workgroup_size(64)
fn advance(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = invocation(gid);
    switch P.phase {
        case PHASE_STEP: { robot_step(g); }
        case PHASE_METRICS: { robot_metrics(g); }
        default: { reduce_metrics(g); }
    }
}

// engine::cpu::LossyState::step (and ideal_twin for run 0) for robot i at step P.step. Link
// memories live at link_at(..) + f·T, word f (load_mem and store_mem are generated).
fn robot_step(g: u32) {
    let T = P.trials;
    if (g >= P.runs * P.n * T) {
        return;
    }
    let t = g % T;
    let i = (g / T) % P.n;
    let run = g / (T * P.n);
    let s = P.step;
    let cur = s % 2u;
    var cell = 0u;
    var threshold = 0u;
    var scheme = 0u;
    if (run > 0u) {
        cell = run - 1u;
        threshold = cells[cell].x;
        scheme = cells[cell].y;
    }
    // A run that never loses a packet believes what it receives: its memories cannot matter.
    let remembers = threshold > 0u;
    let draws = s > 0u && remembers;
    let len = min(s, 4u);
    let words = memory_words(scheme);
    let trial = P.trial_base + t;
    let me = pos[pos_at(cur, run, i, t)];
    // A frozen cell (MODEL.md §6) keeps its positions and sends no packets.
    if (run > 0u && state[state_at(cell, t)].x != 0u) {
        pos[pos_at(1u - cur, run, i, t)] = me;
        robot[robot_at(cell, i, t)] = vec4<f32>(0.0);
        return;
    }
    let base = rel_base(run, i, t);
    var group = 0xffffffffu;
    var w = vec4<u32>(0u);
    var err = 0.0;
    var lost_count = 0u;
    var finite = true;
    for (var j = 0u; j < P.n; j++) {
        if (j == i) {
            continue;
        }
        if (draws && (j >> 2u) != group) {
            group = j >> 2u;
            w = loss_words(trial, s, i, group);
        }
        let pj = pos[pos_at(cur, run, j, t)];
        let truth = pj - me;
        var seen = truth;
        if (P.frame == FRAME_GLOBAL) {
            seen = pj;
        }
        let lost = draws && bits24(w[j & 3u]) < threshold;
        var b = seen;
        if (remembers) {
            let ax = link_at(cell, i, j, 0u, t);
            let ay = link_at(cell, i, j, 1u, t);
            var mx: Mem;
            var my: Mem;
            if (s == 0u) {
                mx = memory_start(scheme, seen.x);
                my = memory_start(scheme, seen.y);
            } else {
                mx = load_mem(ax, words);
                my = load_mem(ay, words);
                b.x = memory_advance(scheme, &mx, !lost, seen.x, len);
                b.y = memory_advance(scheme, &my, !lost, seen.y, len);
            }
            store_mem(&mx, ax, words);
            store_mem(&my, ay, words);
        }
        var r = b;
        if (P.frame == FRAME_GLOBAL) {
            r = b - me;
        }
        rel[base + j * T] = r;
        finite = finite && is_finite(r.x) && is_finite(r.y);
        if (lost) {
            err = err + vnorm(r - truth);
            lost_count = lost_count + 1u;
        }
    }
    pos[pos_at(1u - cur, run, i, t)] = me + robot_update(base, i);
    if (run > 0u) {
        // A belief that is not finite sets the top bit of the count: reduce_metrics discards
        // the step.
        if (!finite) {
            lost_count = lost_count | NOT_FINITE;
        }
        robot[robot_at(cell, i, t)].x = err;
        robot[robot_at(cell, i, t)].y = bitcast<f32>(lost_count);
    }
}

// Robot i's share of l_α and form_err at step P.step (model::step::l_alpha, form_err).
fn robot_metrics(g: u32) {
    let T = P.trials;
    if (g >= P.cells * P.n * T) {
        return;
    }
    let t = g % T;
    let i = (g / T) % P.n;
    let cell = g / (T * P.n);
    let b = P.step % 2u;
    robot[robot_at(cell, i, t)].z = l_alpha_term(b, cell + 1u, i, t);
    robot[robot_at(cell, i, t)].w = form_err_term(b, cell + 1u, i, t);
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

// Sums the robots' terms in robot order into series[step P.step], and the estimation errors
// of the step before into series[step − 1]; then MODEL.md §6, as engine::cpu::lossy_run_with:
// a step with a value that is not finite is discarded and the cell frozen at the step before;
// a cell whose l_α exceeds the limit is frozen where it is.
fn reduce_metrics(g: u32) {
    let T = P.trials;
    if (g >= P.cells * T) {
        return;
    }
    let t = g % T;
    let cell = g / T;
    let m = P.step;
    let at = state_at(cell, t);
    if (m > 0u && state[at].x != 0u) {
        series[series_at(cell, m, t)] = vec4<f32>(bitcast<f32>(state[at].y), 0.0, 0.0, bitcast<f32>(state[at].z));
        return;
    }
    var l = 0.0;
    var f = 0.0;
    var e = 0.0;
    var lost = 0u;
    var finite = true;
    for (var i = 0u; i < P.n; i++) {
        let r = robot[robot_at(cell, i, t)];
        l = l + r.z;
        f = f + r.w;
        e = e + r.x;
        let count = bitcast<u32>(r.y);
        finite = finite && (count & NOT_FINITE) == 0u;
        lost = lost + (count & ~NOT_FINITE);
    }
    l = l / f32(P.n);
    f = f / f32(P.n);
    if (m == 0u) {
        series[series_at(cell, 0u, t)] = vec4<f32>(l, 0.0, 0.0, f);
        state[at] = vec4<u32>(0u);
        return;
    }
    let verdict = judge(finite, e, l, f);
    if (verdict == TRANSITION_DISCARDED) {
        let last = series[series_at(cell, m - 1u, t)];
        series[series_at(cell, m, t)] = vec4<f32>(last.x, 0.0, 0.0, last.w);
        state[at] = vec4<u32>(m + 1u, bitcast<u32>(last.x), bitcast<u32>(last.w), state[at].w);
        for (var i = 0u; i < P.n; i++) {
            pos[pos_at(m % 2u, cell + 1u, i, t)] = pos[pos_at((m - 1u) % 2u, cell + 1u, i, t)];
        }
        return;
    }
    series[series_at(cell, m, t)] = vec4<f32>(l, 0.0, 0.0, f);
    series[series_at(cell, m - 1u, t)].y = e;
    series[series_at(cell, m - 1u, t)].z = bitcast<f32>(lost);
    // Packets are drawn at steps 1 … S − 1: the step just taken was m − 1.
    var drawn = state[at].w;
    if (m >= 2u) {
        drawn = drawn + P.n * (P.n - 1u);
    }
    var diverged = 0u;
    if (verdict == TRANSITION_DIVERGED) {
        diverged = m + 1u;
    }
    state[at] = vec4<u32>(diverged, bitcast<u32>(l), bitcast<u32>(f), drawn);
}
