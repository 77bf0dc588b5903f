//! The engines against closed forms and the model's invariants (MODEL.md §2, §5). Every test
//! that runs trials runs on both engines (`cpu::…`, `gpu::…`); the geometry's own closed forms
//! are tested once.

mod common;

use swarmplc::engine::reference::{ideal_twin, run_chunk};
use swarmplc::engine::{CpuEngine, Engine};
use swarmplc::model::outcome::TrialResult;
use swarmplc::model::params::{Consts, Frame, SwarmParams};
use swarmplc::model::plan::{Cell, Plan};
use swarmplc::model::real::Precision;
use swarmplc::model::rng::{self, key_of};
use swarmplc::model::scheme::{Builtin, Scheme};
use swarmplc::model::start::initial_positions;
use swarmplc::model::step::{form_err, move_delta, vnorm, vsub, V2};
use swarmplc::report::curves::Curves;
use swarmplc::report::tables::{write_header, write_rows, Layout, TrialRow};
use swarmplc::run::runner::{run_chunks, RunOptions};
use swarmplc::spec::Experiment;

fn experiment(extra: &str) -> Experiment {
    Experiment::parse(extra, "test", "test").unwrap()
}

fn run(engine: &Engine, plan: &Plan, trials: std::ops::Range<u64>) -> Vec<TrialResult> {
    engine.run_chunk(plan, Precision::F32, trials).unwrap().0
}

#[test]
fn an_equilateral_triangle_is_a_fixed_point() {
    let p = SwarmParams::defaults(3);
    let k = Consts::<f64>::new(&p);
    let h = 0.75f64.sqrt();
    let tri: Vec<V2<f64>> = vec![[0.3, 0.2], [1.3, 0.2], [0.8, 0.2 + h]];
    assert!(form_err(&tri, 1.0) < 1e-15);
    let plan = Plan::single(p, Default::default(), vec![Cell::new(0.0, Scheme::Zoh)], key_of(1), 0..1);
    let traj = ideal_twin(&plan.points[0], &k, &tri);
    for (s, step) in traj.chunks(3).enumerate() {
        for (a, b) in step.iter().zip(&tri) {
            assert!(vnorm(vsub(*a, *b)) < 1e-12, "step {s}: {a:?} moved from {b:?}");
        }
    }
}

#[test]
fn with_infinite_gains_a_robot_jumps_to_the_target() {
    // 1 − e^(−aT) = 1: the move is exactly p_t: on the pair's perpendicular bisector, (√3/2)·d_u
    // from its midpoint, on the robot's side. For a pair d_u apart that is the equilateral
    // apex, the pair rotated by ±60°.
    let p = SwarmParams { gain_distance: 1e6, gain_angle: 1e6, ..SwarmParams::defaults(3) };
    let k = Consts::<f64>::new(&p);
    let h = 0.75f64.sqrt();
    let moved = |r1: V2<f64>, r2: V2<f64>| {
        let (delta, moves) = move_delta(r1, r2, &k);
        assert!(moves, "a pair apart moves the robot");
        delta
    };
    let side = |r1: V2<f64>, t: V2<f64>, q: V2<f64>| t[0] * (q[1] - r1[1]) - t[1] * (q[0] - r1[0]);
    for (r1, r2) in [([1.0, -0.2], [0.4, 0.9]), ([-2.0, 0.5], [-1.0, -0.7]), ([3.0, 3.0], [4.0, 3.0])] {
        let t = vsub(r2, r1);
        let m = [(r1[0] + r2[0]) / 2.0, (r1[1] + r2[1]) / 2.0];
        let got = moved(r1, r2);
        assert!((vnorm(vsub(got, r1)) - vnorm(vsub(got, r2))).abs() < 1e-12, "on the bisector");
        assert!((vnorm(vsub(got, m)) - h).abs() < 1e-12, "height √3/2");
        assert!(side(r1, t, got) * side(r1, t, [0.0, 0.0]) > 0.0, "on the robot's side");
    }
    // A pair one spacing apart: the rotation by −60° about r1 (the side of the origin).
    let (r1, r2) = ([3.0, 3.0], [4.0, 3.0]);
    let got = moved(r1, r2);
    assert!(vnorm(vsub(got, [3.5, 3.0 - h])) < 1e-12, "{got:?}");
    // The robot on the line through the pair: (p_i − m)·ν = 0 keeps ν = (−t_y, t_x)/|t|.
    let got = moved([0.0, 1.0], [0.0, -1.0]);
    assert!(vnorm(vsub(got, [h, 0.0])) < 1e-12, "{got:?}");
    assert_eq!(move_delta([1.0, 1.0], [1.0, 1.0], &k), ([0.0; 2], false), "|t| = 0: no move");
}

#[test]
fn f32_and_f64_agree_early_in_a_lossy_run() {
    // The GPU engine computes in f32 only, so this is a CPU engine test.
    let exp = experiment("trials = 16\n[channel]\nalpha = [0.2]\n");
    let plan = exp.plan();
    let a = run_chunk(&plan, Precision::F32, 0..16).unwrap();
    let b = run_chunk(&plan, Precision::F64, 0..16).unwrap();
    for (ta, tb) in a.iter().zip(&b) {
        for (ca, cb) in ta.cells.iter().zip(&tb.cells) {
            assert_eq!(ca.lost, cb.lost, "loss patterns are integer draws: identical");
            for s in 0..=20 {
                assert!((ca.l[s] - cb.l[s]).abs() < 1e-3, "step {s}: {} vs {}", ca.l[s], cb.l[s]);
            }
        }
    }
}

/// `trials.csv` and `curves.csv` of the plan's trials as one run writes them.
/// `trials.csv` and `curves.csv` of a run, as the run writes them.
fn run_bytes(engine: &Engine, exp: &Experiment, opts: RunOptions) -> Vec<u8> {
    let (plan, layout) = (exp.plan(), Layout::of(exp));
    let mut bytes = Vec::new();
    write_header::<TrialRow, _>(&mut bytes, &layout.sweep).unwrap();
    let mut curves = Curves::new(&plan);
    run_chunks(engine, &plan, 0, exp.precision, &opts, |ts| {
        let rows: Vec<TrialRow> = ts
            .iter()
            .flat_map(|t| layout.cells.iter().zip(&t.cells).map(|(c, r)| TrialRow::new(t.trial, c, r, 0.05)))
            .collect();
        write_rows(&mut bytes, &rows)?;
        curves.add(ts);
        Ok(())
    })
    .unwrap();
    curves.write(&mut bytes, &layout.sweep, &layout.cells).unwrap();
    bytes
}

#[test]
fn chunks_reach_the_sink_in_order_and_its_error_stops_the_run() {
    // Chunks of 3 trials on 2 threads, two computing at once: later chunks often finish first.
    let exp = experiment("trials = 40\nschemes = [\"eef\", \"ekf\"]\n[swarm]\nsteps = 30\n[channel]\nalpha = [0.3]\n");
    let plan = exp.plan();
    let opts = RunOptions { chunk: Some(3), threads: Some(2), ..RunOptions::default() };
    for cpu in [CpuEngine::Simd, CpuEngine::Reference] {
        let mut sunk: Vec<Vec<u64>> = Vec::new();
        let result = run_chunks(&Engine::Cpu(cpu), &plan, 0, exp.precision, &opts, |ts| {
            sunk.push(ts.iter().map(|t| t.trial).collect());
            anyhow::ensure!(sunk.len() < 5, "the sink refused chunk {}", sunk.len());
            Ok(())
        });
        assert_eq!(result.err().map(|e| e.to_string()).as_deref(), Some("the sink refused chunk 5"));
        let want: Vec<Vec<u64>> = (0..5).map(|c| (3 * c..3 * c + 3).collect()).collect();
        assert_eq!(sunk, want, "{cpu:?}: chunks 0..5 in trial order, none after the error");
    }
}

#[test]
fn simd_and_reference_engines_write_the_same_bytes() {
    // Every scheme, both frames and precisions, every channel and swarm feature, divergence
    // (by the limit and by overflow), trial counts that leave a partial block, a sweep whose
    // points change the twin, and the smallest and a large swarm.
    let all = common::every_scheme();
    let cases = [
        format!("trials = 13\n{all}\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.2, 0.7]\n"),
        format!("trials = 11\n{all}\n[swarm]\nsteps = 60\nframe = \"global\"\n[channel]\nalpha = [0.5]\n"),
        format!("trials = 9\nprecision = \"f64\"\n{all}\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.3]\n"),
        format!("trials = 7\nprecision = \"f64\"\n{all}\n[swarm]\nsteps = 40\nframe = \"global\"\n[channel]\nalpha = [0.6]\n"),
        format!("trials = 9\n{all}\n[swarm]\nsteps = 80\n[channel]\nmodel = \"gilbert-elliott\"\nalpha = [0.3]\nburst = 4.0\n"),
        format!("trials = 9\n{all}\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.2]\nnoise = 0.05\n"),
        format!("trials = 9\n{all}\n[swarm]\nsteps = 60\nconceal_horizon = 2\n[channel]\nalpha = [0.5]\n"),
        format!("trials = 9\n{all}\n[swarm]\nsteps = 80\nrange = 1.5\n[channel]\nalpha = [0.4]\n"),
        "trials = 10\nschemes = [\"zoh\", \"linear\", \"eef\", \"eeef\"]\n[channel]\nalpha = [0.9]\n".into(),
        "trials = 6\nschemes = [\"linear\", \"eeef\"]\n[swarm]\ndiverge_limit = 1e9\n[channel]\nalpha = [0.95]\n".into(),
        "trials = 5\nschemes = [\"ee\", \"ekf\"]\n[swarm]\nsteps = 30\n[channel]\nalpha = [0.3]\n[sweep]\nswarm.dt = [0.05, 0.2]\n".into(),
        format!("trials = 5\n{all}\n[swarm]\nrobots = 3\nsteps = 50\n[channel]\nalpha = [0.5]\n"),
        "trials = 3\nschemes = [\"eef\"]\n[swarm]\nrobots = 1024\ninit_side = 40.0\nsteps = 2\n[channel]\nalpha = [0.5]\n".into(),
    ];
    let (reference, simd) = (Engine::Cpu(CpuEngine::Reference), Engine::Cpu(CpuEngine::Simd));
    let mut diverged = 0;
    for text in &cases {
        let exp = experiment(text);
        let a = run_bytes(&reference, &exp, RunOptions::default());
        let b = run_bytes(&simd, &exp, RunOptions::default());
        assert!(a == b, "the engines differ on\n{text}");
        let trials = run(&simd, &exp.plan(), 0..exp.trials);
        diverged += trials.iter().flat_map(|t| &t.cells).filter(|c| c.diverge_step.is_some()).count();
    }
    assert!(diverged > 0, "the divergence cases diverge");
}

#[test]
fn norms_do_not_overflow_for_finite_vectors_and_keep_their_bits_elsewhere() {
    // A 3-4-5 triangle at 1e30 (its squares overflow f32) and near f32::MAX / 2.
    assert_eq!(vnorm::<f32, f32>([3e30, -4e30]), 5e30);
    assert_eq!(vnorm::<f32, f32>([0.0, 1e38]), 1e38);
    assert!((vnorm::<f32, f32>([1.5e38, 1.5e38]) / (1.5e38 * 2f32.sqrt()) - 1.0).abs() < 1e-6);
    // Below the overflow it is √(x² + y²) to the bit.
    for (x, y) in [(3.0f32, 4.0f32), (0.1, -0.7), (1e19, 1e18), (-2.5e-3, 7.25)] {
        assert_eq!(vnorm::<f32, f32>([x, y]).to_bits(), (x * x + y * y).sqrt().to_bits());
    }
    assert!(!vnorm::<f32, f32>([f32::INFINITY, 1.0]).is_finite());
    assert!(vnorm::<f32, f32>([f32::NAN, 1.0]).is_nan());
}

#[test]
fn lengths_are_in_d_u_whatever_the_spacing() {
    // Every scheme at both of the paper's α, on both CPU engines in f64: a swarm of spacing d_u
    // reports what the same swarm at spacing 1 does (MODEL.md §5). Scaling by a power of two is
    // exact, so 2 and 0.5 give the same bits; 3 and 0.7 move every rounding, which the lossy
    // dynamics amplify over 210 steps to ~1e−9: held to 1e−7 relative (1e−10 d_u absolute
    // for values that are rounding noise, a formed lattice).
    let base = "trials = 12\n[channel]\nalpha = [0.2, 0.5]\n";
    let plan_at = |spacing: f64| experiment(&format!("{base}[swarm]\nspacing = {spacing}\n")).plan();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-7 * b.abs().max(1e-3);
    for cpu in [CpuEngine::Reference, CpuEngine::Simd] {
        let engine = Engine::Cpu(cpu);
        let unit = engine.run_chunk(&plan_at(1.0), Precision::F64, 0..12).unwrap().0;
        for spacing in [2.0, 0.5, 3.0, 0.7] {
            let got = engine.run_chunk(&plan_at(spacing), Precision::F64, 0..12).unwrap().0;
            for (t, u) in got.iter().zip(&unit) {
                for (c, (a, b)) in t.cells.iter().zip(&u.cells).enumerate() {
                    let at = format!("{cpu:?}, spacing {spacing}, trial {}, cell {c}", t.trial);
                    let (sa, sb) = (a.summary(0.05), b.summary(0.05));
                    assert!(close(sa.l_mean, sb.l_mean), "{at}: l_mean {} vs {}", sa.l_mean, sb.l_mean);
                    assert!(
                        close(sa.form_err_final, sb.form_err_final),
                        "{at}: form_err {} vs {}",
                        sa.form_err_final,
                        sb.form_err_final
                    );
                    assert!(close(sa.est_err_mean.unwrap(), sb.est_err_mean.unwrap()), "{at}: est_err");
                    assert_eq!((sa.converge_step, sa.diverge_step), (sb.converge_step, sb.diverge_step), "{at}");
                    if spacing == 2.0 || spacing == 0.5 {
                        assert_eq!(a, b, "{at}: a power of two scales exactly");
                    }
                }
            }
        }
    }
}

#[test]
fn judge_applies_the_divergence_rule() {
    use swarmplc::model::diverge::{judge, Transition};
    assert_eq!(judge(true, 1.0f32, 5.0, 0.1, 100.0), Transition::Live);
    assert_eq!(judge(true, 1.0f32, 100.0, 0.1, 100.0), Transition::Live, "at the limit is not beyond it");
    assert_eq!(judge(true, 1.0f32, 100.5, 0.1, 100.0), Transition::Diverged);
    for (finite, err, l, f) in [
        (false, 1.0, 5.0, 0.1),
        (true, f32::INFINITY, 5.0, 0.1),
        (true, 1.0, f32::NAN, 0.1),
        (true, 1.0, 5.0, f32::INFINITY),
    ] {
        assert_eq!(judge(finite, err, l, f, 100.0f32), Transition::Discarded, "{finite} {err} {l} {f}");
    }
}

#[test]
fn a_step_that_turns_non_finite_is_discarded_and_the_cell_frozen_before_it() {
    // Global frame, two robots at ±3e38: robot 0's belief of robot 1 is p_1 − p_0 = inf at the
    // very first step, so the step is discarded and the cell freezes at step 0, its values there.
    use swarmplc::engine::reference::{lossy_run_from, LossyState, Neighbors, Observer};
    use swarmplc::model::conceal::History;
    let swarm = SwarmParams { frame: Frame::Global, steps: 6, ..SwarmParams::defaults(3) };
    let plan = Plan::single(swarm, Default::default(), vec![Cell::new(0.5, Scheme::Linear)], key_of(3), 0..1);
    let k = plan.consts::<f32>().remove(0);
    let pos0: Vec<V2<f32>> = vec![[-3e38, 0.0], [3e38, 0.0], [0.0, 1.0]];
    let ideal: Vec<V2<f32>> = pos0.iter().cycle().take(3 * 7).copied().collect();
    struct Seen(Vec<Vec<V2<f32>>>);
    impl Observer<f32> for Seen {
        fn step(&mut self, _: usize, pos: &[V2<f32>], _: Option<&[Neighbors]>) {
            self.0.push(pos.to_vec());
        }
    }
    let mut seen = Seen(Vec::new());
    let state = LossyState::<f32, History<f32, { Builtin::Linear as u8 }>>::new(&pos0, &k);
    let r = lossy_run_from(&plan, &k, &plan.cells[0], 0, state, &ideal, &mut seen);
    assert_eq!(r.diverge_step, Some(1));
    assert!(r.l.iter().all(|&l| l == 0.0), "l_α frozen at its step-0 value: {:?}", r.l);
    assert_eq!((r.lost_total(), r.packets), (0, 0), "the discarded step counts nothing");
    assert!(seen.0.iter().all(|p| *p == pos0), "the positions never move");
}

engine_tests! {
    fn lossless_swarms_form_the_lattice(engine) {
        // Seed 1, trials 0..200. (Seed 2015 trial 94 is a one-in-4000 slow rearrangement still
        // at 0.088 at step 210; see the next test.)
        let plan = experiment("trials = 200\nseed = 1\nschemes = [\"zoh\"]\n[channel]\nalpha = [0.0]\n").plan();
        let finals: Vec<f64> = run(engine, &plan, 0..200).iter().map(|t| t.cells[0].form_err[210]).collect();
        let worst = finals.iter().cloned().fold(0.0, f64::max);
        assert!(worst < 0.05, "a trial ended at form_err {worst}");
        let tight = finals.iter().filter(|&&f| f < 1e-3).count();
        assert!(tight >= 180, "only {tight} of 200 trials below 1e-3");
    }

    fn the_slow_transient_of_seed_2015_settles_given_time(engine) {
        let plan = experiment("trials = 95\nseed = 2015\nschemes = [\"zoh\"]\n[swarm]\nsteps = 2000\n[channel]\nalpha = [0.0]\n").plan();
        let t = &run(engine, &plan, 94..95)[0];
        assert!(t.cells[0].form_err[210] > 0.05, "the documented slow trial");
        assert!(t.cells[0].form_err[2000] < 0.01, "ends at {}", t.cells[0].form_err[2000]);
    }

    fn a_lossless_lossy_run_is_the_ideal_twin_in_both_frames(engine) {
        for frame in ["relative", "global"] {
            let plan = experiment(&format!("trials = 20\n[swarm]\nframe = \"{frame}\"\n[channel]\nalpha = [0.0]\n")).plan();
            for t in run(engine, &plan, 0..20) {
                for (c, r) in plan.cells.iter().zip(&t.cells) {
                    assert!(r.l.iter().all(|&l| l == 0.0), "{frame} {}: l_α not 0", c.scheme);
                    assert_eq!(r.lost_total(), 0);
                }
            }
        }
    }

    fn est_err_at_step_1_is_the_closed_form_hold_error_in_each_frame(engine) {
        // At step 1 every memory holds one sample (from step 0), so every scheme holds:
        // global frame: ĉ = p_j(0); relative frame: ĉ = p_i(1) + p_j(0) − p_i(0). The lossy
        // swarm is the ideal one up to step 1, whose positions come from the f64 ideal twin.
        for frame in [Frame::Global, Frame::Relative] {
            let mut swarm = SwarmParams::defaults(10);
            swarm.frame = frame;
            let plan = Plan::single(swarm, Default::default(), vec![Cell::new(0.5, Scheme::Eef)], key_of(5), 0..1);
            let k = &plan.consts::<f64>()[0];
            let ideal = ideal_twin(&plan.points[0], k, &initial_positions(plan.key, 0, 10, k).unwrap());
            let r = &run(engine, &plan, 0..1)[0].cells[0];
            let p = |s: usize, i: usize| ideal[s * 10 + i];
            let (mut sum, mut count) = (0.0, 0u32);
            for i in 0..10 {
                for j in (0..10).filter(|&j| j != i) {
                    if rng::is_lost(plan.key, 0, 1, i as u32, j as u32, plan.cells[0].threshold) {
                        let belief = match frame {
                            Frame::Global => p(0, j),
                            Frame::Relative => [p(1, i)[0] + p(0, j)[0] - p(0, i)[0], p(1, i)[1] + p(0, j)[1] - p(0, i)[1]],
                        };
                        sum += vnorm(vsub(belief, p(1, j)));
                        count += 1;
                    }
                }
            }
            assert!(count > 20);
            assert_eq!(r.lost[1], count);
            assert!((r.est_err_sum[1] - sum).abs() < 1e-5 * sum, "{frame:?}: {} vs {sum}", r.est_err_sum[1]);
        }
    }

    fn frames_differ_under_loss_and_both_converge(engine) {
        let mut firsts = Vec::new();
        for frame in ["relative", "global"] {
            let plan = experiment(&format!("trials = 40\nschemes = [\"zoh\", \"linear\"]\n[swarm]\nframe = \"{frame}\"\n[channel]\nalpha = [0.2]\n")).plan();
            let trials = run(engine, &plan, 0..40);
            let mean_form: f64 = trials.iter().map(|t| t.cells[1].form_err[210]).sum::<f64>() / 40.0;
            assert!(mean_form < 0.05, "{frame}: mean final form_err {mean_form}");
            firsts.push(trials[0].cells[1].l.clone());
        }
        assert_ne!(firsts[0], firsts[1], "the frame changes what linear extrapolates");
    }

    fn realised_loss_fraction_tracks_alpha(engine) {
        let plan = experiment("trials = 50\nschemes = [\"zoh\"]\n[channel]\nalpha = [0.2, 0.5]\n").plan();
        let trials = run(engine, &plan, 0..50);
        for (c, alpha) in [(0, 0.2), (1, 0.5)] {
            let lost: u64 = trials.iter().map(|t| t.cells[c].lost_total()).sum();
            let packets: u64 = trials.iter().map(|t| t.cells[c].packets).sum();
            assert_eq!(packets, 50 * 209 * 90);
            let p = lost as f64 / packets as f64;
            assert!((p - alpha).abs() < 4.0 * (alpha * (1.0 - alpha) / packets as f64).sqrt(), "{alpha}: {p}");
        }
    }

    fn same_bytes_whatever_the_thread_count_or_chunk_size(engine) {
        let exp = experiment("trials = 37\nschemes = [\"eef\", \"ekf\"]\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.3]\n");
        let base = run_bytes(engine, &exp, RunOptions { chunk: Some(256), threads: Some(1), ..RunOptions::default() });
        for (chunk, threads) in [(1, 2), (5, 2), (16, 1), (37, 3)] {
            let other = run_bytes(engine, &exp, RunOptions { chunk: Some(chunk), threads: Some(threads), ..RunOptions::default() });
            assert!(base == other, "chunk {chunk} threads {threads} changed the output");
        }
    }

    fn divergent_cells_freeze_and_leave_the_others_alone(engine) {
        // α = 0.9: chained extrapolation runs away; zero-order hold does not.
        let exp = experiment("trials = 12\nschemes = [\"zoh\", \"linear\", \"eef\"]\n[channel]\nalpha = [0.9]\n");
        let plan = exp.plan();
        let all = run(engine, &plan, 0..12);
        let (n, steps) = (10u64, 210usize);
        let mut diverged = 0;
        for t in &all {
            for (cell, r) in plan.cells.iter().zip(&t.cells) {
                assert!(r.l.iter().chain(&r.form_err).chain(&r.est_err_sum).all(|v| v.is_finite()), "{}", cell.scheme);
                let Some(d) = r.diverge_step else { continue };
                diverged += 1;
                assert!(r.l[d] > 100.0 && r.l[d - 1] <= 100.0, "{}: froze at {d} with l {}", cell.scheme, r.l[d]);
                assert!(r.l[d..].iter().all(|&l| l == r.l[d]) && r.form_err[d..].iter().all(|&f| f == r.form_err[d]), "frozen values");
                assert!(r.lost[d..].iter().all(|&c| c == 0) && r.est_err_sum[d..].iter().all(|&e| e == 0.0), "no packets once frozen");
                assert_eq!(r.packets, (d as u64 - 1) * n * (n - 1), "packets of steps 1 … d − 1");
                assert!(d < steps);
            }
        }
        assert!(diverged >= 20, "linear and eef at α = 0.9 run away: {diverged} of 24");
        // The ideal twin and the zoh cell are the same as in a run without the runaway cells.
        let alone = experiment("trials = 12\nschemes = [\"zoh\"]\n[channel]\nalpha = [0.9]\n").plan();
        for (a, b) in run(engine, &alone, 0..12).iter().zip(&all) {
            assert_eq!(a.cells[0], b.cells[0], "trial {}", a.trial);
        }
    }

    fn a_finite_belief_never_freezes_a_cell_in_f32(engine) {
        // Seed 2015, trial 148, linear at α = 0.8: a link lost for long holds a belief near
        // 1e19 d_u, whose squared error overflows f32 (MODEL.md §5). The swarm stays near its
        // twin (l_α ≈ 2), and f64 carries on: the f32 cell must not freeze either.
        let plan = experiment("trials = 149\nseed = 2015\nschemes = [\"linear\"]\n[channel]\nalpha = [0.8]\n").plan();
        let wide = &run_chunk(&plan, Precision::F64, 148..149).unwrap()[0].cells[0];
        assert_eq!(wide.diverge_step, None);
        let narrow = &run(engine, &plan, 148..149)[0].cells[0];
        assert_eq!(narrow.diverge_step, None, "l_α {:?}", &narrow.l[narrow.l.len() - 5..]);
        assert!(narrow.l.iter().all(|&l| l < 10.0), "the swarm stays near its twin");
        assert!(narrow.est_err_sum.iter().any(|&e| e > 1e18), "the overflowing belief is still there");
    }

    fn a_sweep_point_runs_as_its_own_experiment(engine) {
        // Every cell of a sweep pairs with the same experiment run alone at that point: the
        // same trials, the same streams, the same bytes.
        let base = "trials = 6\nschemes = [\"zoh\", \"eef\"]\n[swarm]\nsteps = 40\n[channel]\nalpha = [0.3]\n";
        let swept = experiment(&format!("{base}[sweep]\nswarm.robots = [5, 8]\nswarm.dt = [0.05, 0.2]\n"));
        assert_eq!(swept.points.len(), 4);
        let all = run(engine, &swept.plan(), 0..6);
        for (p, point) in swept.points.iter().enumerate() {
            let sets: Vec<swarmplc::spec::document::Set> =
                [format!("swarm.robots={}", point.values[0]), format!("swarm.dt={}", point.values[1])].iter().map(|s| s.parse().unwrap()).collect();
            let alone = Experiment::parse_with(base, "t", "t", &sets).unwrap();
            assert_eq!(alone.points[0].swarm, point.swarm);
            for (a, b) in run(engine, &alone.plan(), 0..6).iter().zip(&all) {
                assert_eq!(a.cells[..], b.cells[2 * p..2 * p + 2], "point {p}, trial {}", a.trial);
            }
        }
    }
}
