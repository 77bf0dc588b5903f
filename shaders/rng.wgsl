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

fn philox4x32_10(counter: vec4<u32>, key: vec2<u32>) -> vec4<u32> {
    var c = counter;
    var k = key;
    for (var round = 0u; round < 10u; round++) {
        if (round > 0u) {
            k = k + vec2<u32>(PHILOX_W0, PHILOX_W1);
        }
        c = philox_round(c, k);
    }
    return c;
}

fn bits24(w: u32) -> u32 {
    return w >> 8u;
}

fn uniform24(w: u32) -> f32 {
    return f32(bits24(w)) * (1.0 / 16777216.0);
}

fn run_key() -> vec2<u32> {
    return vec2<u32>(P.key0, P.key1);
}

fn loss_words(trial: u32, step: u32, receiver: u32, group: u32) -> vec4<u32> {
    return philox4x32_10(vec4<u32>(trial, step, receiver, group), run_key());
}

fn placement_words(trial: u32, robot: u32, attempt: u32) -> vec2<u32> {
    let w = philox4x32_10(vec4<u32>(trial, INIT_STREAM_C1, robot, INIT_STREAM_C3 + attempt), run_key());
    return w.xy;
}
