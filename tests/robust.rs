//! No scheme and no step ever produces NaN or ±Inf: property tests over arbitrary finite
//! histories and configurations, and the extreme swarms by name.

use proptest::prelude::*;
use swarmplc::engine::reference::{ideal_twin, lossy_run, run_trial};
use swarmplc::model::conceal::predict_after;
use swarmplc::model::outcome::CellRun;
use swarmplc::model::params::{Consts, Frame, SwarmParams};
use swarmplc::model::plan::{Cell, Plan};
use swarmplc::model::rng::key_of;
use swarmplc::model::scheme::Scheme;
use swarmplc::model::step::V2;

fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
        -10.0f64..10.0,
        Just(1e30),
        Just(-1e30),
    ]
}

fn scheme() -> impl Strategy<Value = Scheme> {
    (0..Scheme::ALL.len()).prop_map(|i| Scheme::ALL[i])
}

fn assert_finite(run: &CellRun, what: &str) {
    let all = run.l.iter().chain(&run.form_err).chain(&run.est_err_sum);
    for v in all {
        assert!(v.is_finite(), "{what}: {v}");
    }
}

fn plan(swarm: SwarmParams, alpha: f64, scheme: Scheme) -> Plan {
    Plan::single(swarm, Default::default(), vec![Cell::new(alpha, scheme)], key_of(11), 0..1)
}

/// One lossy run from given positions.
fn run_from(p: &Plan, pos0: &[V2<f64>]) -> CellRun {
    let k = &p.consts::<f64>()[0];
    let ideal = ideal_twin(&p.points[0], k, pos0);
    lossy_run(p, k, &p.cells[0], 0, pos0, &ideal, &mut ())
}

proptest! {
    #[test]
    fn schemes_stay_finite_on_any_finite_history(s in scheme(), xs in prop::collection::vec(finite_f64(), 1..12)) {
        let k64 = Consts::<f64>::new(&SwarmParams::defaults(10));
        prop_assert!(predict_after(s, &xs, &k64).is_finite());
        let k32 = Consts::<f32>::new(&SwarmParams::defaults(10));
        let xs32: Vec<f32> = xs.iter().map(|&x| (x as f32).clamp(f32::MIN, f32::MAX)).collect();
        prop_assert!(predict_after(s, &xs32, &k32).is_finite());
    }

    #[test]
    fn runs_stay_finite_in_any_configuration(
        n in 3usize..24,
        log_side in -1.0f64..4.0,
        alpha in 0.0f64..=1.0,
        s in scheme(),
        global in any::<bool>(),
        steps in 1usize..30,
        gain_distance in 0.0f64..5.0,
        gain_angle in 0.0f64..5.0,
        dt in 0.01f64..1.0,
        trial in 0u64..1000,
    ) {
        let swarm = SwarmParams {
            steps, gain_distance, gain_angle, dt,
            init_side: 10f64.powf(log_side),
            min_separation: 0.0,
            frame: if global { Frame::Global } else { Frame::Relative },
            ..SwarmParams::defaults(n)
        };
        let p = plan(swarm, alpha, s);
        let t32 = run_trial(&p, &p.consts::<f32>(), trial).unwrap();
        assert_finite(&t32.cells[0], "f32");
        let t64 = run_trial(&p, &p.consts::<f64>(), trial).unwrap();
        assert_finite(&t64.cells[0], "f64");
    }
}

#[test]
fn collinear_swarms_run_to_the_end() {
    for s in Scheme::ALL {
        let p = plan(SwarmParams { steps: 60, ..SwarmParams::defaults(8) }, 0.5, s);
        let pos0: Vec<V2<f64>> = (0..8).map(|i| [i as f64 * 0.7, 0.0]).collect();
        let run = run_from(&p, &pos0);
        assert_finite(&run, &format!("collinear {s}"));
        // Robots on one line see (p_i − m)·ν = 0 at first and still leave the line.
        assert!(run.form_err[60] < run.form_err[0], "{s}");
    }
}

#[test]
fn coincident_robots_stay_finite() {
    // Every belief coincides: |t| = 0, no robot moves; nothing divides by zero.
    let p = plan(SwarmParams { steps: 20, ..SwarmParams::defaults(5) }, 0.3, Scheme::Eeef);
    let run = run_from(&p, &[[2.0, 2.0]; 5]);
    assert_finite(&run, "coincident");
    assert!(run.l.iter().all(|&l| l == 0.0));
}

#[test]
fn three_robots_and_a_huge_square_run_to_the_end() {
    for (n, side) in [(3usize, 2.0 * 3f64.sqrt()), (10, 1e4)] {
        let p = plan(SwarmParams { init_side: side, ..SwarmParams::defaults(n) }, 0.5, Scheme::Eef);
        let t = run_trial(&p, &p.consts::<f32>(), 3).unwrap();
        assert_finite(&t.cells[0], &format!("n {n} side {side}"));
    }
}

#[test]
fn a_thousand_and_twenty_four_robots_run_to_the_end() {
    let p = plan(SwarmParams { steps: 3, ..SwarmParams::defaults(1024) }, 0.2, Scheme::Ekf);
    let t = run_trial(&p, &p.consts::<f32>(), 0).unwrap();
    assert_finite(&t.cells[0], "n 1024");
    assert_eq!(t.cells[0].l.len(), 4);
}
