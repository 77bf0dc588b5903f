// The geometry of one step; mirrors src/model.rs. Vector helpers spell out their arithmetic
// (vdot, vnorm) in the order the CPU uses rather than calling the builtins.

fn vdot(a: vec2<f32>, b: vec2<f32>) -> f32 {
    return a.x * b.x + a.y * b.y;
}

fn vnorm(a: vec2<f32>) -> f32 {
    return sqrt(a.x * a.x + a.y * a.y);
}

struct Selection {
    n1: u32,
    n2: u32,
    found: bool,
}

// Beliefs of the robot being updated sit at rel[base + j·T].
fn belief(base: u32, j: u32) -> vec2<f32> {
    return rel[base + j * P.trials];
}

fn select_neighbors(base: u32, me: u32) -> Selection {
    var sel = Selection(0u, 0u, false);
    var best = BIG;
    var found = false;
    for (var j = 0u; j < P.n; j++) {
        let d = vnorm(belief(base, j));
        if (j != me && d < best) {
            best = d;
            sel.n1 = j;
            found = true;
        }
    }
    if (!found) {
        return sel;
    }
    let c1 = belief(base, sel.n1);
    best = BIG;
    found = false;
    for (var j = 0u; j < P.n; j++) {
        let r = belief(base, j);
        let score = vnorm(r) + vnorm(r - c1);
        if (j != me && j != sel.n1 && score < best) {
            best = score;
            sel.n2 = j;
            found = true;
        }
    }
    sel.found = found;
    return sel;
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

// engine::cpu::robot_update.
fn robot_update(base: u32, i: u32) -> vec2<f32> {
    let sel = select_neighbors(base, i);
    if (!sel.found) {
        return vec2<f32>(0.0, 0.0);
    }
    return move_delta(belief(base, sel.n1), belief(base, sel.n2));
}
