// The geometry of one step; mirrors src/model/step.rs function for function, in the same
// order. Vector helpers spell out their arithmetic in the order the CPU uses rather than
// calling the builtins (`dot` may fuse). A robot's beliefs are the private arrays `bel` and
// `dist` of shaders/swarm.wgsl (model::step::Beliefs).

fn vdot(a: vec2<f32>, b: vec2<f32>) -> f32 {
    return a.x * b.x + a.y * b.y;
}

// |a| without overflow for finite a: scaled by 2⁻⁷⁰ before squaring and 2⁷⁰ after where the
// squares overflow, by 1 elsewhere (model::step::vnorm).
fn vnorm(a: vec2<f32>) -> f32 {
    let big = !is_finite(a.x * a.x + a.y * a.y);
    let s = select(1.0, 0x1p-70f, big);
    let x = a.x * s;
    let y = a.y * s;
    return sqrt(x * x + y * y) * select(1.0, 0x1p70f, big);
}

// Beliefs::distance: |r_j|, the largest float for a robot out of range; computed once per
// step where the belief is set (`dist` of shaders/swarm.wgsl), not in every scan.
fn distance(j: u32) -> f32 {
    return dist[j];
}

struct Selection {
    n1: u32,
    n2: u32,
    found: bool,
}

// The result of an argmin scan: the index (found false when every robot was skipped).
struct Argmin {
    at: u32,
    found: bool,
}

// Beliefs::distance, plus with `perimeter` the distance to r1: the scores of the two scans.
fn score(j: u32, r1: vec2<f32>, perimeter: bool) -> f32 {
    var v = distance(j);
    if (perimeter) {
        v = v + vnorm(bel[j] - r1);
    }
    return v;
}

// The smallest score of robots 0..n, skipping `skip0` and `skip1` (strict <, so ties go to the
// lower index). The scan starts from the largest float. (The CPU's scan also keeps the gap to
// the runner-up, for `validate`'s near-tie diagnosis; the GPU needs only the winner.)
fn argmin_except(skip0: u32, skip1: u32, r1: vec2<f32>, perimeter: bool) -> Argmin {
    var best = BIG;
    var r = Argmin(0u, false);
    for (var j = 0u; j < N; j++) {
        if (j == skip0 || j == skip1) {
            continue;
        }
        let v = score(j, r1, perimeter);
        if (v < best) {
            best = v;
            r.at = j;
            r.found = true;
        }
    }
    return r;
}

// n1: the nearest robot.
fn nearest(me: u32) -> Argmin {
    return argmin_except(me, me, vec2<f32>(0.0, 0.0), false);
}

// n2: the robot that closes the smallest perimeter |r_j| + |r_j − r_n1| with n1.
fn smallest_perimeter(me: u32, n1: u32) -> Argmin {
    return argmin_except(me, n1, bel[n1], true);
}

fn select_neighbors(me: u32) -> Selection {
    let a = nearest(me);
    if (!a.found) {
        return Selection(0u, 0u, false);
    }
    let b = smallest_perimeter(me, a.at);
    return Selection(a.at, b.at, b.found);
}

// Zero when |t| = 0 (Rust: None).
fn move_delta(r1: vec2<f32>, r2: vec2<f32>) -> vec2<f32> {
    let m = vec2<f32>((r1.x + r2.x) * 0.5, (r1.y + r2.y) * 0.5);
    let t = r2 - r1;
    let tn = vnorm(t);
    if (tn == 0.0) {
        return vec2<f32>(0.0, 0.0);
    }
    var nu = vec2<f32>(-t.y / tn, t.x / tn);
    if (-vdot(m, nu) < 0.0) {
        nu = -nu;
    }
    let target_pt = vec2<f32>(m.x + P.apex * nu.x, m.y + P.apex * nu.y);
    let third = 1.0 / 3.0;
    let c = vec2<f32>((r1.x + r2.x) * third, (r1.y + r2.y) * third);
    let cn = vnorm(c);
    var u = nu;
    if (cn != 0.0) {
        u = vec2<f32>(-c.x / cn, -c.y / cn);
    }
    let e = target_pt;
    let er_len = vdot(e, u);
    let er = vec2<f32>(er_len * u.x, er_len * u.y);
    let et = e - er;
    return vec2<f32>(
        P.gain_radial * er.x + P.gain_tangential * et.x,
        P.gain_radial * er.y + P.gain_tangential * et.y,
    );
}

fn robot_update(i: u32) -> vec2<f32> {
    let sel = select_neighbors(i);
    if (!sel.found) {
        return vec2<f32>(0.0, 0.0);
    }
    return move_delta(bel[sel.n1], bel[sel.n2]);
}
