// Philox4x32-10 with 32-bit arithmetic only; mirrors src/model/rng.rs.

// The 32×32 → 64-bit product as (hi, lo), the high half built from 16-bit halves.
fn mulhilo(a: u32, b: u32) -> vec2<u32> {
    let a_lo = a & 0xffffu;
    let a_hi = a >> 16u;
    let b_lo = b & 0xffffu;
    let b_hi = b >> 16u;
    let lo_lo = a_lo * b_lo;
    let hi_lo = a_hi * b_lo;
    let lo_hi = a_lo * b_hi;
    let cross = (lo_lo >> 16u) + (hi_lo & 0xffffu) + (lo_hi & 0xffffu);
    let hi = a_hi * b_hi + (hi_lo >> 16u) + (lo_hi >> 16u) + (cross >> 16u);
    return vec2<u32>(hi, a * b);
}

fn philox_round(c: vec4<u32>, k: vec2<u32>) -> vec4<u32> {
    let p0 = mulhilo(PHILOX_M0, c.x);
    let p1 = mulhilo(PHILOX_M1, c.z);
    return vec4<u32>(p1.x ^ c.y ^ k.x, p1.y, p0.x ^ c.w ^ k.y, p0.y);
}

// The ten rounds written out: llvmpipe counts every loop iteration of an invocation against
// one limit, and the swarm kernel draws ~1.25 Philox blocks per link and step.
fn philox4x32_10(counter: vec4<u32>, key: vec2<u32>) -> vec4<u32> {
    let w = vec2<u32>(PHILOX_W0, PHILOX_W1);
    var c = philox_round(counter, key);
    c = philox_round(c, key + w);
    c = philox_round(c, key + 2u * w);
    c = philox_round(c, key + 3u * w);
    c = philox_round(c, key + 4u * w);
    c = philox_round(c, key + 5u * w);
    c = philox_round(c, key + 6u * w);
    c = philox_round(c, key + 7u * w);
    c = philox_round(c, key + 8u * w);
    return philox_round(c, key + 9u * w);
}

fn bits24(w: u32) -> u32 {
    return w >> 8u;
}

fn run_key() -> vec2<u32> {
    return vec2<u32>(P.key0, P.key1);
}

fn loss_words(trial: u32, step: u32, receiver: u32, group: u32) -> vec4<u32> {
    return philox4x32_10(vec4<u32>(trial, step, receiver, group), run_key());
}

// model::rng::ln_u24: ln(a·2⁻²⁴) for 1 ≤ a ≤ 2²⁴, a = m·2ᵉ with m in [√½, √2).
fn ln_u24(a: u32) -> f32 {
    var e = firstLeadingBit(a);
    var m = f32(a) * bitcast<f32>((127u - e) << 23u);
    if (m >= SQRT_2) {
        m = m * 0.5;
        e = e + 1u;
    }
    let z = (m - 1.0) / (m + 1.0);
    return 2.0 * z * ln_series(z * z) + f32(i32(e) - 24) * LN_2;
}

// model::rng::turn: (cos, sin) of 2π·b·2⁻²⁴, by quarter turns and series on [0, π/2).
fn turn(b: u32) -> vec2<f32> {
    let x = f32(b & 0x3fffffu) * TURN_STEP;
    let x2 = x * x;
    let c = cos_series(x2);
    let s = x * sin_series(x2);
    switch b >> 22u {
        case 0u: { return vec2<f32>(c, s); }
        case 1u: { return vec2<f32>(-s, c); }
        case 2u: { return vec2<f32>(-c, -s); }
        default: { return vec2<f32>(s, -c); }
    }
}

// model::rng::noise_pair: two standard normals for packet j → i at step s of trial t.
fn noise_pair(trial: u32, step: u32, receiver: u32, sender: u32) -> vec2<f32> {
    let w = philox4x32_10(vec4<u32>(trial, step, receiver, NOISE_STREAM_C3 + sender), run_key());
    let r = sqrt(-2.0 * ln_u24(bits24(w.x) + 1u));
    return r * turn(bits24(w.y));
}
