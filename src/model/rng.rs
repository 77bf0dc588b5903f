//! Philox4x32-10 (Salmon et al., SC 2011) and the counter layout of MODEL.md §4.
//!
//! Every random number of a trial is a pure function of (seed, counter), so any trial can be
//! recomputed alone, on any backend, in any order. `shaders/rng.wgsl` mirrors this file.

pub const PHILOX_M0: u32 = 0xD251_1F53;
pub const PHILOX_M1: u32 = 0xCD9E_8D57;
pub const PHILOX_W0: u32 = 0x9E37_79B9;
pub const PHILOX_W1: u32 = 0xBB67_AE85;

/// Counter word c1 that marks the initial-position stream.
pub const INIT_STREAM_C1: u32 = 0xFFFF_FFFF;
/// Counter word c3 base of the initial-position stream (plus the attempt number).
pub const INIT_STREAM_C3: u32 = 0x0100_0000;
/// Counter word c3 base of the sensor-noise stream (plus the sender j).
pub const NOISE_STREAM_C3: u32 = 0x0200_0000;
/// Attempts per robot before an initial configuration is refused as too dense.
pub const MAX_PLACEMENT_ATTEMPTS: u32 = 1000;

/// One Philox round on W counters at once: word w of lane l is c[w][l] (the layout that
/// lets the SIMD engine draw for a block of trials in vector instructions).
#[inline(always)]
fn philox_round<const W: usize>(c: [[u32; W]; 4], k: [u32; 2]) -> [[u32; W]; 4] {
    let mut out = [[0u32; W]; 4];
    for l in 0..W {
        let p0 = PHILOX_M0 as u64 * c[0][l] as u64;
        let p1 = PHILOX_M1 as u64 * c[2][l] as u64;
        out[0][l] = (p1 >> 32) as u32 ^ c[1][l] ^ k[0];
        out[1][l] = p1 as u32;
        out[2][l] = (p0 >> 32) as u32 ^ c[3][l] ^ k[1];
        out[3][l] = p0 as u32;
    }
    out
}

/// Philox4x32 with 10 rounds on W counters (lanes) under one key.
#[inline(always)]
pub fn philox4x32_10_lanes<const W: usize>(counter: [[u32; W]; 4], key: [u32; 2]) -> [[u32; W]; 4] {
    let mut c = counter;
    let mut k = key;
    for round in 0..10 {
        if round > 0 {
            k = [k[0].wrapping_add(PHILOX_W0), k[1].wrapping_add(PHILOX_W1)];
        }
        c = philox_round(c, k);
    }
    c
}

/// Philox4x32 with 10 rounds.
#[inline]
pub fn philox4x32_10(counter: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    philox4x32_10_lanes(counter.map(|w| [w]), key).map(|[w]| w)
}

/// key = [seed mod 2³², seed div 2³²].
pub fn key_of(seed: u64) -> [u32; 2] {
    [seed as u32, (seed >> 32) as u32]
}

/// The 24-bit integer behind a uniform: u = (w >> 8)·2⁻²⁴.
#[inline(always)]
pub fn bits24(w: u32) -> u32 {
    w >> 8
}

/// Uniform in [0, 1) with 24 bits, exact in f32 and f64.
#[inline(always)]
pub fn uniform24(w: u32) -> f64 {
    bits24(w) as f64 * (1.0 / 16_777_216.0)
}

/// Integer loss threshold round(α·2²⁴): a packet is lost iff bits24(w) < threshold.
/// α must lie in [0, 1]; α = 1 gives 2²⁴, so every packet is lost.
pub fn loss_threshold(alpha: f64) -> u32 {
    (alpha * 16_777_216.0).round() as u32
}

/// The four loss words for packets j = 4g..4g+3 → i at step s of trial t.
#[inline(always)]
pub fn loss_words(key: [u32; 2], trial: u32, step: u32, receiver: u32, group: u32) -> [u32; 4] {
    philox4x32_10([trial, step, receiver, group], key)
}

/// `loss_words` for a block of trials, one per lane.
#[inline(always)]
pub fn loss_words_lanes<const W: usize>(
    key: [u32; 2],
    trials: [u32; W],
    step: u32,
    receiver: u32,
    group: u32,
) -> [[u32; W]; 4] {
    philox4x32_10_lanes([trials, [step; W], [receiver; W], [group; W]], key)
}

/// Whether packet j → i at step s of trial t is lost at the given threshold.
pub fn is_lost(key: [u32; 2], trial: u32, step: u32, receiver: u32, sender: u32, threshold: u32) -> bool {
    let w = loss_words(key, trial, step, receiver, sender >> 2)[(sender & 3) as usize];
    bits24(w) < threshold
}

/// Words 0 and 1 of the initial-position draw of robot i, attempt m.
#[inline]
pub fn placement_words(key: [u32; 2], trial: u32, robot: u32, attempt: u32) -> (u32, u32) {
    let w = philox4x32_10([trial, INIT_STREAM_C1, robot, INIT_STREAM_C3 + attempt], key);
    (w[0], w[1])
}

/// Random123's known-answer vectors (tests/data/philox_kat.txt): (counter, key, expected).
pub fn kat_vectors() -> Vec<([u32; 4], [u32; 2], [u32; 4])> {
    let hex = |s: &str| u32::from_str_radix(s, 16).expect("hex word");
    include_str!("../../tests/data/philox_kat.txt")
        .lines()
        .filter(|l| l.starts_with("philox4x32 10 "))
        .map(|l| {
            let v: Vec<u32> = l.split_whitespace().skip(2).map(hex).collect();
            ([v[0], v[1], v[2], v[3]], [v[4], v[5]], [v[6], v[7], v[8], v[9]])
        })
        .collect()
}

/// Gaussian noise (σ = 1) on the two coordinates of packet j → i at step s of trial t:
/// Box–Muller on words 0 and 1 of counter [t, s, i, 0x02000000 + j], u₁ in (0, 1].
pub fn noise_pair(key: [u32; 2], trial: u32, step: u32, receiver: u32, sender: u32) -> (f64, f64) {
    let w = philox4x32_10([trial, step, receiver, NOISE_STREAM_C3 + sender], key);
    let u1 = (bits24(w[0]) as f64 + 1.0) * (1.0 / 16_777_216.0);
    let (r, theta) = ((-2.0 * u1.ln()).sqrt(), std::f64::consts::TAU * uniform24(w[1]));
    (r * theta.cos(), r * theta.sin())
}
