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
    let base = rel_base(run, i, t);
    var group = 0xffffffffu;
    var w = vec4<u32>(0u);
    var err = 0.0;
    var lost_count = 0u;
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
        if (lost) {
            err = err + vnorm(r - truth);
            lost_count = lost_count + 1u;
        }
    }
    pos[pos_at(1u - cur, run, i, t)] = me + robot_update(base, i);
    if (run > 0u) {
        robot_err[robot_at(cell, i, t)] = vec2<f32>(err, bitcast<f32>(lost_count));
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
    robot_terms[robot_at(cell, i, t)] = vec2<f32>(l_alpha_term(b, cell + 1u, i, t), form_err_term(b, cell + 1u, i, t));
}

// Sums the robots' terms in robot order into series[step P.step], and the estimation errors
// of the step before into series[step − 1].
fn reduce_metrics(g: u32) {
    let T = P.trials;
    if (g >= P.cells * T) {
        return;
    }
    let t = g % T;
    let cell = g / T;
    let m = P.step;
    var l = 0.0;
    var f = 0.0;
    var e = 0.0;
    var lost = 0u;
    for (var i = 0u; i < P.n; i++) {
        let terms = robot_terms[robot_at(cell, i, t)];
        l = l + terms.x;
        f = f + terms.y;
        let re = robot_err[robot_at(cell, i, t)];
        e = e + re.x;
        lost = lost + bitcast<u32>(re.y);
    }
    series[series_at(cell, m, t)] = vec4<f32>(l / f32(P.n), 0.0, 0.0, f / f32(P.n));
    if (m > 0u) {
        series[series_at(cell, m - 1u, t)].y = e;
        series[series_at(cell, m - 1u, t)].z = bitcast<f32>(lost);
    }
}
