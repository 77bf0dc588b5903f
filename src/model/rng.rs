//! Philox4x32-10 (Salmon et al., SC 2011) and the counter layout of MODEL.md §4.
//!
//! Every random number of a trial is a pure function of (seed, counter), so any trial can be
//! recomputed alone, on any backend, in any order. `shaders/rng.wgsl` mirrors this file.

use crate::model::real::Real;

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

/// One Philox round on W counters at once: word w of lane l is `c[w][l]` (the layout that
/// lets the SIMD engine draw for a block of trials in vector instructions).
#[inline(always)]
fn philox_round<const W: usize>(c: [[u32; W]; 4], k: [u32; 2]) -> [[u32; W]; 4] {
    let (hi0, lo0) = mulhilo(PHILOX_M0, c[0]);
    let (hi1, lo1) = mulhilo(PHILOX_M1, c[2]);
    let mut out = [[0u32; W]; 4];
    for l in 0..W {
        out[0][l] = hi1[l] ^ c[1][l] ^ k[0];
        out[1][l] = lo1[l];
        out[2][l] = hi0[l] ^ c[3][l] ^ k[1];
        out[3][l] = lo0[l];
    }
    out
}

/// The high and low words of m·x in every lane (`mulhilo` of shaders/rng.wgsl, lane by lane).
/// Lanes are taken in pairs as one u64 (lane 2p low), each multiplied as `(x & 0xFFFFFFFF)·m`
/// and `(x >> 32)·m`: the form x86's 32×32→64 vector multiply (`pmuludq`) computes directly,
/// where a product of widened u32 lanes costs two widenings and the shuffles back (Philox was
/// 43 % of a lossy step that way).
#[inline(always)]
fn mulhilo<const W: usize>(m: u32, x: [u32; W]) -> ([u32; W], [u32; W]) {
    let (mut hi, mut lo) = ([0u32; W], [0u32; W]);
    let m = m as u64;
    for p in 0..W / 2 {
        let pair = x[2 * p] as u64 | (x[2 * p + 1] as u64) << 32;
        let (even, odd) = ((pair & 0xFFFF_FFFF) * m, (pair >> 32) * m);
        let l = (even & 0xFFFF_FFFF) | odd << 32;
        let h = even >> 32 | (odd & !0xFFFF_FFFF);
        [lo[2 * p], lo[2 * p + 1]] = [l as u32, (l >> 32) as u32];
        [hi[2 * p], hi[2 * p + 1]] = [h as u32, (h >> 32) as u32];
    }
    if W % 2 == 1 {
        let p = m * x[W - 1] as u64;
        (hi[W - 1], lo[W - 1]) = ((p >> 32) as u32, p as u32);
    }
    (hi, lo)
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
/// Box–Muller on words 0 and 1 of counter [t, s, i, 0x02000000 + j], u₁ = (bits + 1)·2⁻²⁴ in
/// (0, 1], computed in R from + − × ÷ √ alone (`ln` and the turn by fixed polynomials), so the
/// GPU computes the same bits in f32 (`noise_pair` in shaders/rng.wgsl, generated from these
/// coefficients).
#[inline(always)]
pub fn noise_pair<R: Real>(key: [u32; 2], trial: u32, step: u32, receiver: u32, sender: u32) -> (R, R) {
    let w = philox4x32_10([trial, step, receiver, NOISE_STREAM_C3 + sender], key);
    let r = (R::c(-2.0) * ln_u24::<R>(bits24(w[0]) + 1)).sqrt();
    let (c, s) = turn::<R>(bits24(w[1]));
    (r * c, r * s)
}

/// Coefficients of ln m = 2z·Σ z²ᵏ/(2k + 1), z = (m − 1)/(m + 1), to z¹¹: for m in
/// [√½, √2), |z| < 0.172 and the first term left out is below 1e−10 of ln m.
pub const LN_SERIES: [f64; 6] = [1.0, 1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0, 1.0 / 9.0, 1.0 / 11.0];
/// sin x = x·Σ (−1)ᵏ x²ᵏ/(2k + 1)! to x¹³ and cos x = Σ (−1)ᵏ x²ᵏ/(2k)! to x¹⁴, for x in
/// [0, π/2): the first terms left out are below 7e−10.
pub const SIN_SERIES: [f64; 7] =
    [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0, 1.0 / 6227020800.0];
pub const COS_SERIES: [f64; 8] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40320.0,
    -1.0 / 3628800.0,
    1.0 / 479001600.0,
    -1.0 / 87178291200.0,
];

/// c₀ + x(c₁ + x(c₂ + …)), from the last coefficient down (the order the WGSL spells out).
#[inline(always)]
fn horner<R: Real>(c: &[f64], x: R) -> R {
    let (last, rest) = c.split_last().expect("coefficients");
    rest.iter().rev().fold(R::c(*last), |acc, &k| acc * x + R::c(k))
}

/// ln(a·2⁻²⁴) for 1 ≤ a ≤ 2²⁴: a = m·2ᵉ with m in [√½, √2) exact (so ln u stays accurate
/// relative to itself as u → 1), ln m by `LN_SERIES`.
#[inline(always)]
fn ln_u24<R: Real>(a: u32) -> R {
    let mut e = 31 - a.leading_zeros();
    let mut m = R::c(a as f64) * R::c(f64::from(2u32.pow(e)).recip());
    if m >= R::c(std::f64::consts::SQRT_2) {
        m = m * R::c(0.5);
        e += 1;
    }
    let z = (m - R::c(1.0)) / (m + R::c(1.0));
    R::c(2.0) * z * horner(&LN_SERIES, z * z) + R::c(e as f64 - 24.0) * R::c(std::f64::consts::LN_2)
}

/// (cos, sin) of 2π·b·2⁻²⁴ for a 24-bit b: the quarter turn from the top two bits, the rest
/// x in [0, π/2) by `SIN_SERIES` and `COS_SERIES`.
#[inline(always)]
fn turn<R: Real>(b: u32) -> (R, R) {
    let x = R::c((b & 0x3F_FFFF) as f64) * R::c(std::f64::consts::TAU / 16_777_216.0);
    let x2 = x * x;
    let (c, s) = (horner(&COS_SERIES, x2), x * horner(&SIN_SERIES, x2));
    match b >> 22 {
        0 => (c, s),
        1 => (-s, c),
        2 => (-c, -s),
        _ => (s, -c),
    }
}
