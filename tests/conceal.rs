//! The schemes of MODEL.md §3 against their model families, the errata check values, every
//! guard, finiteness on hostile histories, and the filters against a plain nalgebra Kalman filter.

use nalgebra::{Matrix2, Matrix3, RowVector2, RowVector3, Vector2, Vector3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use swarmplc::model::conceal::*;
use swarmplc::model::params::{Consts, SwarmParams};
use swarmplc::model::scheme::{Builtin, Scheme};

const EPS: f64 = 1e-6;

fn k64() -> Consts<f64> {
    Consts::new(&SwarmParams::defaults(10))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn ee_is_exact_on_the_approaching_family() {
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..10_000 {
        let a: f64 = rng.gen_range(-10.0..10.0);
        let q: f64 = rng.gen_range(0.01..0.99);
        let s: i32 = rng.gen_range(0..20);
        let x = |t: i32| a * q.powi(t);
        if x(s + 1).abs() < EPS {
            continue;
        }
        let got = ee(x(s), x(s + 1), EPS);
        assert!(rel(got, x(s + 2)) < 1e-9, "A {a} q {q}: {got} vs {}", x(s + 2));
    }
}

#[test]
fn ee_is_exact_on_the_receding_family() {
    let mut rng = StdRng::seed_from_u64(2);
    for _ in 0..10_000 {
        let a: f64 = rng.gen_range(-10.0..10.0);
        let q: f64 = rng.gen_range(0.01..0.99);
        let x = |t: i32| a * (1.0 - q.powi(t));
        // The model's own samples x(T), x(2T) predict x(3T).
        let got = ee(x(1), x(2), EPS);
        assert!(rel(got, x(3)) < 1e-9, "A {a} q {q}: {got} vs {}", x(3));
    }
}

#[test]
fn eef_is_exact_on_exponential_plus_line() {
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..10_000 {
        let a: f64 = rng.gen_range(-5.0..5.0);
        let q: f64 = rng.gen_range(0.05..0.95);
        let c: f64 = rng.gen_range(-2.0..2.0);
        let d: f64 = rng.gen_range(-5.0..5.0);
        let t0: i32 = rng.gen_range(0..10);
        let x = |t: i32| a * q.powi(t) + c * t as f64 + d;
        let b2 = x(t0) - 2.0 * x(t0 + 1) + x(t0 + 2);
        if b2.abs() < 1e-3 {
            continue; // too close to a line for the ε guard to be irrelevant
        }
        let got = eef(x(t0), x(t0 + 1), x(t0 + 2), x(t0 + 3), EPS);
        let want = x(t0 + 4);
        assert!((got - want).abs() / want.abs().max(1.0) < 1e-9, "A {a} q {q} C {c} D {d}: {got} vs {want}");
    }
}

#[test]
fn errata_check_values() {
    // The errata of docs/model.md §3: A = 2, q = 0.6 gives 0.8, 1.28 → 1.568 (the printed (18) gives 0.608).
    assert!((ee(0.8, 1.28, EPS) - 1.568).abs() < 1e-12);
    // A = 1.5, q = 0.7, C = 0.3, D = −2 → −0.43985.
    let x = |t: i32| 1.5 * 0.7f64.powi(t) + 0.3 * t as f64 - 2.0;
    assert!((eef(x(0), x(1), x(2), x(3), EPS) - -0.43985).abs() < 1e-12);
    // EEE reflects about the last value: 2·1.28 − 1.568.
    assert!((eee(0.8, 1.28, EPS) - 0.992).abs() < 1e-12);
    // EEEF: 2·x3 − eef.
    assert!((eeef(x(0), x(1), x(2), x(3), EPS) - (2.0 * x(3) + 0.43985)).abs() < 1e-12);
}

#[test]
fn zoh_and_linear() {
    assert_eq!(zoh(3.5), 3.5);
    assert_eq!(linear(1.0, 3.0), 5.0);
}

#[test]
fn ee_guards_hold() {
    assert_eq!(ee(1e-7, 0.5, EPS), 0.5, "|x1| < ε");
    assert_eq!(ee(-1.0, 0.5, EPS), 0.5, "r ≤ 0");
    assert_eq!(ee(1.0, 0.0, EPS), 0.0, "r = 0");
    assert_eq!(ee(2.0, 2.0, EPS), 2.0, "r = 1");
    assert_eq!(ee(1.0, 2.0, EPS), 2.0, "r = 2");
    assert_eq!(ee(1.0, 3.0, EPS), 3.0, "r > 2");
    // Odd symmetry: negative coordinates choose the case by |x|.
    assert_eq!(ee(-0.8, -1.28, EPS), -ee(0.8, 1.28, EPS));
    assert_eq!(ee(-2.0, -1.0, EPS), -0.5);
    for (x1, x2) in [(1e-7, 0.5), (-1.0, 0.5), (2.0, 2.0), (1.0, 3.0)] {
        assert_eq!(eee(x1, x2, EPS), x2, "eee holds where ee does");
    }
}

#[test]
fn eef_guards_fall_back_to_linear() {
    // Exactly linear samples: b2 = 0.
    assert_eq!(eef(1.0, 2.0, 3.0, 4.0, EPS), 5.0);
    // |b2| just under ε.
    assert_eq!(eef(0.0, 0.0, 5e-7, 1.0, EPS), linear(5e-7, 1.0));
    // q ≤ 0: second differences change sign.
    assert_eq!(eef(0.0, 1.0, 0.0, 1.0, EPS), linear(0.0, 1.0));
    // q = 1: constant second difference (a parabola).
    assert_eq!(eef(0.0, 1.0, 4.0, 9.0, EPS), linear(4.0, 9.0));
    // q > 1: growing second differences.
    assert_eq!(eef(0.0, 1.0, 4.0, 11.0, EPS), linear(4.0, 11.0));
    for h in [(1.0, 2.0, 3.0, 4.0), (0.0, 1.0, 0.0, 1.0), (0.0, 1.0, 4.0, 9.0)] {
        assert_eq!(eeef(h.0, h.1, h.2, h.3, EPS), linear(h.2, h.3), "eeef falls back as eef does");
    }
}

#[test]
fn too_short_a_memory_holds() {
    let k = k64();
    fn lost<const S: u8>(h: [f64; 4], len: f64, k: &Consts<f64>) -> f64 {
        History::<f64, S> { h, len }.advance(None, k)
    }
    const LINEAR: u8 = Builtin::Linear as u8;
    const EEF: u8 = Builtin::Eef as u8;
    const EEEF: u8 = Builtin::Eeef as u8;
    const EE: u8 = Builtin::Ee as u8;
    let h = [0.0, 0.0, 1.0, 2.0];
    assert_eq!(lost::<LINEAR>(h, 1.0, &k), 2.0);
    assert_eq!(lost::<LINEAR>(h, 2.0, &k), 3.0);
    let h = [1.0, 2.0, 4.0, 8.0];
    assert_eq!(lost::<EEF>(h, 3.0, &k), 8.0);
    assert_eq!(lost::<EEEF>(h, 3.0, &k), 8.0);
    assert_eq!(lost::<EE>([0.0, 0.0, 0.0, 0.5], 1.0, &k), 0.5);
}

#[test]
fn estimates_chain_through_memory() {
    let k = k64();
    // Linear on 0, 1, then three losses: 2, 3, 4.
    let mut m = History::<f64, { Builtin::Linear as u8 }>::start(0.0, &k);
    assert_eq!(m.advance(Some(1.0), &k), 1.0);
    assert_eq!(m.advance(None, &k), 2.0);
    assert_eq!(m.advance(None, &k), 3.0);
    assert_eq!(m.advance(None, &k), 4.0);
    assert_eq!(m.h, [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(predict_after(Scheme::Linear, &[0.0, 1.0], &k), 2.0);
}

fn hostile_histories() -> Vec<[f64; 4]> {
    let sub = f64::MIN_POSITIVE / 4.0;
    let big = 1e30;
    let mut v = vec![
        [0.0; 4],
        [1.0; 4],
        [-1.0, 1.0, -1.0, 1.0],
        [big, -big, big, -big],
        [big, big, -big, big],
        [-big, 0.0, big, -big],
        [sub, -sub, sub, 0.0],
        [sub, sub * 2.0, sub * 3.0, sub],
        [0.0, 0.0, 0.0, sub],
        [f64::MAX, -f64::MAX, f64::MAX, -f64::MAX],
        [f64::MAX / 2.0, f64::MAX, f64::MAX / 2.0, f64::MAX],
        [f32::MAX as f64, -(f32::MAX as f64), f32::MAX as f64, f32::MAX as f64],
        [1e-7, 1e-7, 2e-7, -1e-7],
        [3.0, 1e-300, -1e-300, 3.0],
    ];
    let mut rng = StdRng::seed_from_u64(9);
    for _ in 0..2000 {
        let e = rng.gen_range(-40..40);
        v.push([0; 4].map(|_| rng.gen_range(-1.0..1.0) * 10f64.powi(e)));
    }
    v
}

#[test]
fn no_scheme_returns_nan_or_inf_from_a_finite_history() {
    let k64 = k64();
    let k32 = Consts::<f32>::new(&SwarmParams::defaults(10));
    for h in hostile_histories() {
        for s in Scheme::ALL {
            for len in 1..=4 {
                let xs = &h[4 - len..];
                let y = predict_after(s, xs, &k64);
                assert!(y.is_finite(), "{s} f64 on {xs:?} gave {y}");
                let xs32: Vec<f32> = xs.iter().map(|&x| (x as f32).clamp(f32::MIN, f32::MAX)).collect();
                let y = predict_after(s, &xs32, &k32);
                assert!(y.is_finite(), "{s} f32 on {xs32:?} gave {y}");
            }
            // A long run of losses after the history stays finite too.
            let mut xs = h.to_vec();
            for _ in 0..50 {
                let y = predict_after(s, &xs, &k64);
                assert!(y.is_finite(), "{s}: chained estimate after {xs:?} gave {y}");
                xs.push(y);
            }
        }
    }
}

/// The EKF of MODEL.md §3 written with nalgebra matrices, as an independent reference.
fn ekf_reference(samples: &[f64], k: &Consts<f64>) -> f64 {
    let q = Matrix3::from_diagonal(&Vector3::from(k.ekf_q));
    let mut z = Vector3::new(samples[0], samples[0], k.ekf_beta0);
    let mut p = Matrix3::from_diagonal(&Vector3::from(k.ekf_p0));
    let h = RowVector3::new(1.0, 0.0, 0.0);
    let predict = |z: &mut Vector3<f64>, p: &mut Matrix3<f64>| {
        let (x, c, b) = (z[0], z[1], z[2]);
        let f = Matrix3::new(b, 1.0 - b, x - c, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        z[0] = c + b * (x - c);
        *p = f * *p * f.transpose() + q;
    };
    for &y in &samples[1..] {
        predict(&mut z, &mut p);
        let s = (h * p * h.transpose())[0] + k.ekf_r;
        let gain = p * h.transpose() / s;
        z += gain * (y - z[0]);
        z[2] = z[2].clamp(0.0, 1.0);
        p = (Matrix3::identity() - gain * h) * p;
    }
    predict(&mut z, &mut p);
    z[0]
}

fn kfcv_reference(samples: &[f64], k: &Consts<f64>) -> f64 {
    let f = Matrix2::new(1.0, 1.0, 0.0, 1.0);
    let q = Matrix2::new(1.0 / 3.0, 0.5, 0.5, 1.0) * k.kfcv_q;
    let h = RowVector2::new(1.0, 0.0);
    let mut z = Vector2::new(samples[0], 0.0);
    let mut p = Matrix2::from_diagonal(&Vector2::from(k.kfcv_p0));
    for &y in &samples[1..] {
        z = f * z;
        p = f * p * f.transpose() + q;
        let s = (h * p * h.transpose())[0] + k.kfcv_r;
        let gain = p * h.transpose() / s;
        z += gain * (y - z[0]);
        p = (Matrix2::identity() - gain * h) * p;
    }
    (f * z)[0]
}

#[test]
fn filters_match_a_textbook_kalman_filter() {
    let k = k64();
    let mut rng = StdRng::seed_from_u64(4);
    for _ in 0..2000 {
        let len = rng.gen_range(1..40);
        let a: f64 = rng.gen_range(-3.0..3.0);
        let q: f64 = rng.gen_range(0.5..0.99);
        let c: f64 = rng.gen_range(-2.0..2.0);
        let xs: Vec<f64> = (0..len).map(|t| c + a * q.powi(t) + rng.gen_range(-0.01..0.01)).collect();
        let (got, want) = (predict_after(Scheme::Ekf, &xs, &k), ekf_reference(&xs, &k));
        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "ekf on {xs:?}: {got} vs {want}");
        let (got, want) = (predict_after(Scheme::KfCv, &xs, &k), kfcv_reference(&xs, &k));
        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "kf-cv on {xs:?}: {got} vs {want}");
    }
}

#[test]
fn kf_cv_extrapolates_a_line_and_ekf_a_converging_exponential() {
    let k = k64();
    let line: Vec<f64> = (0..60).map(|t| 0.5 + 0.02 * t as f64).collect();
    assert!((predict_after(Scheme::KfCv, &line, &k) - (0.5 + 0.02 * 60.0)).abs() < 1e-4);
    // x(s) = c + β^s·(x0 − c) with the EKF's own β0 = e^(−aT): it predicts the next sample.
    let (c, b) = (2.0, k.ekf_beta0);
    let xs: Vec<f64> = (0..80).map(|t| c - b.powi(t)).collect();
    assert!((predict_after(Scheme::Ekf, &xs, &k) - (c - b.powi(80))).abs() < 1e-3);
}

#[test]
fn scheme_names_and_codes_round_trip() {
    for (i, s) in Scheme::ALL.into_iter().enumerate() {
        assert_eq!(s.name().parse::<Scheme>().unwrap(), s);
        // History<_, CODE> finds its scheme at ALL[CODE]; the shaders know it by the code.
        assert_eq!(s.code() as usize, i);
    }
    assert!("foo".parse::<Scheme>().unwrap_err().contains("allowed: zoh, linear"));
}
