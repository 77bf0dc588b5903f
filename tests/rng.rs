//! Philox4x32-10 against Random123's known answers, and the counter layout of MODEL.md §4.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use swarmplc::model::params::{Consts, SwarmParams};
use swarmplc::model::rng::{self, is_lost, key_of, loss_threshold, philox4x32_10};
use swarmplc::model::start::initial_positions;

#[test]
fn philox_reproduces_the_known_answer_vectors() {
    // tests/data/philox_kat.txt, Random123's file, parsed by rng::kat_vectors.
    let kats = rng::kat_vectors();
    assert_eq!(kats.len(), 3);
    assert_eq!(kats[0].2, [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]);
    for (ctr, key, want) in kats {
        assert_eq!(philox4x32_10(ctr, key), want, "counter {ctr:08x?} key {key:08x?}");
    }
}

#[test]
fn key_splits_the_seed_into_low_and_high_words() {
    assert_eq!(key_of(0x1234_5678_9abc_def0), [0x9abc_def0, 0x1234_5678]);
}

#[test]
fn loss_threshold_is_the_rounded_24_bit_fraction() {
    assert_eq!(loss_threshold(0.0), 0);
    assert_eq!(loss_threshold(1.0), 1 << 24);
    assert_eq!(loss_threshold(0.5), 1 << 23);
    assert_eq!(loss_threshold(0.2), 3_355_443); // 0.2·2²⁴ = 3355443.2
}

#[test]
fn loss_fraction_is_within_four_sigma_of_alpha_over_a_million_draws() {
    let key = key_of(2015);
    for alpha in [0.05, 0.2, 0.5, 0.9] {
        let thr = loss_threshold(alpha);
        let mut lost = 0u64;
        let mut draws = 0u64;
        // 1000 (trial, step) pairs × 10 receivers × 100 senders = 10⁶ packets.
        for t in 0..100u32 {
            for s in 1..11u32 {
                for i in 0..10u32 {
                    for j in 0..100u32 {
                        lost += is_lost(key, t, s, i, j, thr) as u64;
                        draws += 1;
                    }
                }
            }
        }
        assert_eq!(draws, 1_000_000);
        let p = lost as f64 / draws as f64;
        let sigma = (alpha * (1.0 - alpha) / draws as f64).sqrt();
        assert!((p - alpha).abs() < 4.0 * sigma, "alpha {alpha}: realised {p}, 4σ = {}", 4.0 * sigma);
    }
}

#[test]
fn loss_patterns_are_nested_across_alpha() {
    let key = key_of(7);
    let alphas = [0.0, 0.1, 0.2, 0.5, 0.9, 1.0];
    let mut counts = [0u32; 6];
    for t in 0..20u32 {
        for s in 1..30u32 {
            for i in 0..10u32 {
                for j in (0..10u32).filter(|&j| j != i) {
                    let lost: Vec<bool> = alphas.iter().map(|&a| is_lost(key, t, s, i, j, loss_threshold(a))).collect();
                    for w in lost.windows(2) {
                        assert!(!w[0] || w[1], "lost at a lower α but kept at a higher one: t {t} s {s} {j}->{i}");
                    }
                    for (c, l) in counts.iter_mut().zip(&lost) {
                        *c += *l as u32;
                    }
                }
            }
        }
    }
    assert_eq!(counts[0], 0, "α = 0 loses nothing");
    assert_eq!(counts[5], 20 * 29 * 90, "α = 1 loses everything");
    assert!(counts.windows(2).all(|w| w[0] < w[1]), "{counts:?}");
}

#[test]
fn loss_word_uses_the_documented_counter() {
    let key = key_of(99);
    // Sender 6 is word 2 of group 1: counter [t, s, i, 1].
    let w = philox4x32_10([3, 17, 4, 1], key)[2];
    let thr = (w >> 8) + 1;
    assert!(is_lost(key, 3, 17, 4, 6, thr));
    assert!(!is_lost(key, 3, 17, 4, 6, thr - 1));
}

fn params(n: usize, side: f64, sep: f64) -> SwarmParams {
    SwarmParams { init_side: side, min_separation: sep, ..SwarmParams::defaults(n) }
}

#[test]
fn initial_positions_honour_min_separation_and_the_square() {
    for (n, side, sep) in [(10, 2.0 * 10f64.sqrt(), 0.1), (50, 3.0, 0.3), (200, 10.0, 0.5)] {
        let p = params(n, side, sep);
        let k = Consts::<f64>::new(&p);
        for t in 0..20 {
            let pos = initial_positions(key_of(1), t, n, &k).unwrap();
            assert_eq!(pos.len(), n);
            for (i, a) in pos.iter().enumerate() {
                assert!(a.iter().all(|&c| (0.0..side).contains(&c)));
                for b in &pos[..i] {
                    assert!(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() >= sep);
                }
            }
        }
    }
}

#[test]
fn first_robot_takes_the_first_draw() {
    let p = params(10, 5.0, 0.1);
    let k = Consts::<f64>::new(&p);
    let pos = initial_positions(key_of(42), 8, 10, &k).unwrap();
    let w = philox4x32_10([8, 0xFFFF_FFFF, 0, 0x0100_0000], key_of(42));
    assert_eq!(pos[0], [5.0 * rng::uniform24(w[0]), 5.0 * rng::uniform24(w[1])]);
}

#[test]
fn a_too_dense_swarm_is_refused_with_a_clear_error() {
    // 30 robots 1 apart cannot fit in a 2 × 2 square.
    let p = params(30, 2.0, 1.0);
    let err = initial_positions(key_of(1), 0, 30, &Consts::<f64>::new(&p)).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("too dense") && msg.contains("init_side") && msg.contains("min_separation"), "{msg}");
}

#[test]
fn lane_loss_words_equal_the_per_trial_words() {
    // The SIMD engine draws a block of trials at once (their words in lanes, the products
    // paired into 64-bit lanes); every word must be the per-trial Philox of MODEL.md §4.
    let mut rng = StdRng::seed_from_u64(22);
    for _ in 0..200 {
        let key = [rng.gen(), rng.gen()];
        let trials: [u32; 16] = rng.gen();
        let (step, receiver, group) = (rng.gen(), rng.gen(), rng.gen());
        let lanes = rng::loss_words_lanes(key, trials, step, receiver, group);
        for (l, &t) in trials.iter().enumerate() {
            let one = rng::loss_words(key, t, step, receiver, group);
            assert_eq!(one, [lanes[0][l], lanes[1][l], lanes[2][l], lanes[3][l]], "lane {l}");
        }
        let odd = rng::loss_words_lanes(key, [trials[0], trials[1], trials[2]], step, receiver, group);
        assert_eq!(odd[3][2], rng::loss_words(key, trials[2], step, receiver, group)[3]);
    }
}
