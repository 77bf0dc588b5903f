// The concealment schemes and link memories; mirrors src/model/conceal.rs name for name.
// `scheme_needs`, `memory_words`, `predict_history`, MEM_WORDS and `mem_is_finite` (every word
// of a memory, unused ones zero) are generated from the scheme registry (src/model/scheme.rs)
// into the header.

fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn finite_or_hold(pred: f32, x2: f32) -> f32 {
    if (is_finite(pred)) {
        return pred;
    }
    return x2;
}

fn zoh(x2: f32) -> f32 {
    return x2;
}

fn linear(x1: f32, x2: f32) -> f32 {
    return finite_or_hold(x2 + x2 - x1, x2);
}

fn ee(x1: f32, x2: f32, eps: f32) -> f32 {
    if (abs(x1) < eps) {
        return x2;
    }
    let r = x2 / x1;
    var pred = x2;
    if (r > 0.0 && r < 1.0) {
        pred = x2 * r;
    } else if (r > 1.0 && r < 2.0) {
        let d = x2 - x1;
        pred = x2 + d * (d / x1);
    }
    return finite_or_hold(pred, x2);
}

fn eee(x1: f32, x2: f32, eps: f32) -> f32 {
    return finite_or_hold(x2 + x2 - ee(x1, x2, eps), x2);
}

// (in domain, b1·q), as conceal.rs's (mask, b1·q). The |b2| test stays here: conceal.rs
// leaves it out since a correctly rounded b1/b2 in (0, 1) implies it, and WGSL's division
// may be off by 2.5 ulp.
fn eef_correction(x0: f32, x1: f32, x2: f32, x3: f32, eps: f32) -> vec2<f32> {
    let b2 = x0 - x1 - x1 + x2;
    if (abs(b2) < eps) {
        return vec2<f32>(0.0, 0.0);
    }
    let b1 = x1 - x2 - x2 + x3;
    if (abs(b1) < eps) {
        return vec2<f32>(0.0, 0.0);
    }
    let q = b1 / b2;
    if (q > 0.0 && q < 1.0) {
        return vec2<f32>(1.0, b1 * q);
    }
    return vec2<f32>(0.0, 0.0);
}

fn eef(x0: f32, x1: f32, x2: f32, x3: f32, eps: f32) -> f32 {
    let lin = linear(x2, x3);
    let corr = eef_correction(x0, x1, x2, x3, eps);
    if (corr.x > 0.0) {
        return finite_or_hold(lin + corr.y, x3);
    }
    return lin;
}

fn eeef(x0: f32, x1: f32, x2: f32, x3: f32, eps: f32) -> f32 {
    let lin = linear(x2, x3);
    let corr = eef_correction(x0, x1, x2, x3, eps);
    if (corr.x > 0.0) {
        return finite_or_hold(x3 + x3 - finite_or_hold(lin + corr.y, x3), x3);
    }
    return lin;
}

// One link coordinate's memory, in the words of LinkMemory::to_words: a history
// [x(s−4) .. x(s−1)], or the EKF's z[3] then P's upper triangle[6], or kf-cv's z[2], p[3].
struct Mem {
    w: array<f32, MEM_WORDS>,
}

fn ekf_first(x: f32) -> Mem {
    var m: Mem;
    m.w[0] = x;
    m.w[1] = x;
    m.w[2] = P.ekf_beta0;
    m.w[3] = P.ekf_p0[0];
    m.w[6] = P.ekf_p0[1];
    m.w[8] = P.ekf_p0[2];
    return m;
}

fn ekf_predict(m: ptr<function, Mem>) {
    let x = (*m).w[0];
    let c = (*m).w[1];
    let b = (*m).w[2];
    let p00 = (*m).w[3];
    let p01 = (*m).w[4];
    let p02 = (*m).w[5];
    let p11 = (*m).w[6];
    let p12 = (*m).w[7];
    let p22 = (*m).w[8];
    let g = x - c;
    let f0 = b;
    let f1 = 1.0 - b;
    let f2 = g;
    let v0 = p00 * f0 + p01 * f1 + p02 * f2;
    let v1 = p01 * f0 + p11 * f1 + p12 * f2;
    let v2 = p02 * f0 + p12 * f1 + p22 * f2;
    (*m).w[0] = c + b * g;
    (*m).w[3] = f0 * v0 + f1 * v1 + f2 * v2 + P.ekf_q[0];
    (*m).w[4] = v1;
    (*m).w[5] = v2;
    (*m).w[6] = p11 + P.ekf_q[1];
    (*m).w[7] = p12;
    (*m).w[8] = p22 + P.ekf_q[2];
}

fn ekf_update(m: ptr<function, Mem>, y: f32) {
    let p00 = (*m).w[3];
    let p01 = (*m).w[4];
    let p02 = (*m).w[5];
    let p11 = (*m).w[6];
    let p12 = (*m).w[7];
    let p22 = (*m).w[8];
    let s = p00 + P.ekf_r;
    let k0 = p00 / s;
    let k1 = p01 / s;
    let k2 = p02 / s;
    let innov = y - (*m).w[0];
    (*m).w[0] = (*m).w[0] + k0 * innov;
    (*m).w[1] = (*m).w[1] + k1 * innov;
    (*m).w[2] = min(max((*m).w[2] + k2 * innov, 0.0), 1.0);
    (*m).w[3] = p00 - k0 * p00;
    (*m).w[4] = p01 - k0 * p01;
    (*m).w[5] = p02 - k0 * p02;
    (*m).w[6] = p11 - k1 * p01;
    (*m).w[7] = p12 - k1 * p02;
    (*m).w[8] = p22 - k2 * p02;
}

fn kfcv_first(x: f32) -> Mem {
    var m: Mem;
    m.w[0] = x;
    m.w[2] = P.kfcv_p0[0];
    m.w[4] = P.kfcv_p0[1];
    return m;
}

fn kfcv_predict(m: ptr<function, Mem>) {
    let p00 = (*m).w[2];
    let p01 = (*m).w[3];
    let p11 = (*m).w[4];
    let q = P.kfcv_q;
    (*m).w[0] = (*m).w[0] + (*m).w[1];
    (*m).w[2] = p00 + p01 + p01 + p11 + q * (1.0 / 3.0);
    (*m).w[3] = p01 + p11 + q * 0.5;
    (*m).w[4] = p11 + q;
}

fn kfcv_update(m: ptr<function, Mem>, y: f32) {
    let p00 = (*m).w[2];
    let p01 = (*m).w[3];
    let p11 = (*m).w[4];
    let s = p00 + P.kfcv_r;
    let k0 = p00 / s;
    let k1 = p01 / s;
    let innov = y - (*m).w[0];
    (*m).w[0] = (*m).w[0] + k0 * innov;
    (*m).w[1] = (*m).w[1] + k1 * innov;
    (*m).w[2] = p00 - k0 * p00;
    (*m).w[3] = p01 - k0 * p01;
    (*m).w[4] = p11 - k1 * p01;
}

// A filter predicts every step and updates on arrival, restarting rather than going NaN
// (conceal::filter_step).
fn filter_advance(scheme: u32, m: ptr<function, Mem>, received: bool, x: f32) -> f32 {
    let last = (*m).w[0];
    filter_predict(scheme, m);
    if (!mem_is_finite(m)) {
        *m = memory_start(scheme, last);
    }
    let prior = (*m).w[0];
    if (!received) {
        return prior;
    }
    filter_update(scheme, m, x);
    if (!mem_is_finite(m)) {
        *m = memory_start(scheme, x);
    }
    return x;
}

// LinkMemory::advance: `len` is the history's valid length (samples since the link started, at most 4).
fn memory_advance(scheme: u32, m: ptr<function, Mem>, received: bool, x: f32, len: u32) -> f32 {
    if (is_filter(scheme)) {
        return filter_advance(scheme, m, received, x);
    }
    let h = array<f32, 4>((*m).w[0], (*m).w[1], (*m).w[2], (*m).w[3]);
    var v = x;
    if (!received) {
        v = predict_history(scheme, h, len, P.eps);
    }
    (*m).w[0] = h[1];
    (*m).w[1] = h[2];
    (*m).w[2] = h[3];
    (*m).w[3] = v;
    return v;
}

