//! `swarmplc validate`: the GPU engine held to the CPU f32 reference on the same trials, check
//! by check (the tolerances of the GPU issue). The GPU tests run exactly these checks.

use crate::engine::gpu::{Gpu, StepLink, StepState};
use crate::engine::reference::{self, LossyState};
use crate::engine::DEFAULT_GPU_MEMORY_MIB;
use crate::model::conceal::{predict_after, LinkMemory};
use crate::model::outcome::TrialResult;
use crate::model::params::Consts;
use crate::model::plan::{Cell, Plan};
use crate::model::real::{Precision, Real};
use crate::model::rng;
use crate::model::scheme::{with_memory, Scheme};
use crate::model::start::initial_positions;
use crate::model::step::V2;
use crate::report::curves::Curves;
use crate::run::shard::chunks_from;
use crate::spec::Experiment;
use anyhow::Result;

/// One line of the agreement table.
#[derive(Clone, Debug)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub detail: String,
}

#[derive(Clone, Debug)]
pub struct Validation {
    pub device: String,
    pub checks: Vec<Check>,
    /// Per cell: the fraction of trials whose l_α agrees to 1e−3 at every step (reported,
    /// not asserted: chained extrapolation makes late steps chaotic).
    pub full_run: Vec<(String, f64)>,
}

impl Validation {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }
}

pub const SCHEME_CASES: usize = 10_000;
pub const STEP_STATES: [usize; 4] = [0, 50, 100, 200];
pub const NEAR_TIE: f64 = 1e-5;

/// The most trials `validate` compares: it holds every trial's series of both engines (and a
/// second GPU run) at once, about 100 KB a trial for the default experiment.
pub const MAX_TRIALS: u64 = 4096;

/// The plan's trials on the GPU, in chunks that fit its default memory budget, as `run` does.
fn gpu_trials(gpu: &Gpu, plan: &Plan) -> Result<Vec<TrialResult>> {
    let chunk = gpu.max_chunk(plan, DEFAULT_GPU_MEMORY_MIB << 20)?;
    let mut all = Vec::new();
    for range in chunks_from(plan, plan.trials.start, chunk) {
        all.extend(gpu.run_chunk(plan, range)?.0);
    }
    Ok(all)
}

/// Runs every check on `trials` trials of `exp` (trial numbers 0 … trials − 1).
pub fn validate(gpu: &Gpu, exp: &Experiment, trials: u64) -> Result<Validation> {
    let mut exp = exp.clone();
    exp.trials = trials;
    let plan = exp.plan();
    let mut checks = vec![philox(gpu)?, schemes(gpu, &plan)?, one_step(gpu, &plan)?];
    let g = gpu_trials(gpu, &plan)?;
    let c = reference::run_chunk(&plan, Precision::F32, 0..trials).map_err(|e| anyhow::anyhow!("{e}"))?;
    checks.push(draws(&g, &c));
    checks.push(early_steps(&g, &c));
    checks.push(curves(&plan, &g, &c));
    let again = gpu_trials(gpu, &plan)?;
    checks.push(Check {
        name: "same adapter, same bytes",
        passed: again == g,
        detail: format!("two GPU runs of {trials} trials: {}", if again == g { "identical" } else { "different" }),
    });
    let full_run = plan
        .cells
        .iter()
        .enumerate()
        .map(|(k, cell)| {
            let agree =
                g.iter().zip(&c).filter(|(a, b)| max_dev(&a.cells[k].l, &b.cells[k].l, usize::MAX) <= 1e-3).count();
            (format!("alpha {} {}", cell.alpha, cell.scheme), agree as f64 / trials as f64)
        })
        .collect();
    Ok(Validation { device: gpu.describe(), checks, full_run })
}

fn max_dev(a: &[f64], b: &[f64], upto: usize) -> f64 {
    a.iter().zip(b).take(upto.saturating_add(1)).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn philox(gpu: &Gpu) -> Result<Check> {
    let kats = rng::kat_vectors();
    let got = gpu.philox(&kats.iter().map(|(c, k, _)| (*c, *k)).collect::<Vec<_>>())?;
    let bad = kats.iter().zip(&got).filter(|((_, _, want), got)| want != *got).count();
    Ok(Check {
        name: "philox known answers",
        passed: bad == 0,
        detail: format!("{} of {} vectors reproduced", kats.len() - bad, kats.len()),
    })
}

/// Histories drawn from the schemes' own model families and from plain noise, 1 to 8 samples,
/// from a Philox stream of their own.
fn histories(scheme: Scheme) -> Vec<Vec<f32>> {
    let key = rng::key_of(0x5EED_0000 + scheme.code() as u64);
    (0..SCHEME_CASES as u32)
        .map(|c| {
            let w = rng::philox4x32_10([c, 0, 0, 0x0200_0000], key);
            let u = |k: usize| rng::uniform24(w[k]);
            let len = 1 + (w[3] % 8) as usize;
            let (a, q, lin, d) = (4.0 * u(0) - 2.0, 0.05 + 0.9 * u(1), u(2) - 0.5, 2.0 * u(3) - 1.0);
            (0..len)
                .map(|t| {
                    let noise = rng::uniform24(rng::philox4x32_10([c, t as u32 + 1, 0, 0x0200_0000], key)[0]) - 0.5;
                    let x = match c % 4 {
                        0 => a * q.powi(t as i32),
                        1 => a * (1.0 - q.powi(t as i32 + 1)),
                        2 => a * q.powi(t as i32) + lin * t as f64 + d,
                        _ => 3.0 * noise,
                    };
                    x as f32
                })
                .collect()
        })
        .collect()
}

/// Every scheme on random histories, with the constants of the plan's first point.
fn schemes(gpu: &Gpu, plan: &Plan) -> Result<Check> {
    let plan = &plan.at_point(0);
    let k = Consts::<f32>::new(&plan.points[0].swarm);
    let (mut bad, mut worst) = (0usize, 0f64);
    // The built-ins, and the plan's own schemes.
    let mut all = Scheme::ALL.to_vec();
    for c in &plan.cells {
        if !all.contains(&c.scheme) {
            all.push(c.scheme);
        }
    }
    for &s in &all {
        let cases: Vec<(Scheme, Vec<f32>)> = histories(s).into_iter().map(|h| (s, h)).collect();
        let got = gpu.predict_after(plan, &cases)?;
        for ((_, h), g) in cases.iter().zip(got) {
            let want = predict_after(s, h, &k) as f64;
            let allowed = (1e-5 * want.abs()).max(1e-6);
            let dev = (g as f64 - want).abs();
            worst = worst.max(dev / allowed);
            if dev.is_nan() || dev > allowed {
                bad += 1;
            }
        }
    }
    Ok(Check {
        name: "schemes on random histories",
        passed: bad == 0,
        detail: format!(
            "{} histories per scheme, {} schemes: {bad} outside 1e-5 relative / 1e-6 absolute (worst at {worst:.3} of the allowance)",
            SCHEME_CASES,
            all.len()
        ),
    })
}

/// CPU lossy states of one cell at step s for trials 0 … t − 1, one CPU step from each, and
/// the selection margins of that step.
struct CpuSteps {
    states: Vec<StepState>,
    after: Vec<Vec<V2<f32>>>,
    margins: Vec<Vec<f32>>,
}

fn cpu_states<R: Real, M: LinkMemory<R>>(plan: &Plan, cell: &Cell, trials: u32, s: usize) -> CpuSteps {
    let k = Consts::<R>::new(&plan.point(cell).swarm);
    let n = plan.point(cell).swarm.robots;
    let f32s = |p: &[V2<R>]| p.iter().map(|v| [v[0].f64() as f32, v[1].f64() as f32]).collect::<Vec<_>>();
    let mut out = CpuSteps { states: Vec::new(), after: Vec::new(), margins: Vec::new() };
    for t in 0..trials {
        let pos0 = initial_positions(plan.key, t, n, &k).expect("placed");
        let mut st = LossyState::<R, M>::new(&pos0, &k);
        for step in 0..s {
            st.step(plan, &k, cell, t, step);
        }
        let mut words = vec![R::zero(); st.links.len() * M::WORDS];
        for (m, w) in st.links.iter().zip(words.chunks_exact_mut(M::WORDS)) {
            m.to_words(w);
        }
        let links = (0..n * n)
            .map(|l| StepLink { samples: st.links[2 * l].samples().f64() as u32, ..StepLink::from(st.link_state(l)) })
            .collect();
        out.states.push(StepState {
            pos: f32s(&st.pos),
            memories: words.iter().map(|w| w.f64() as f32).collect(),
            links,
        });
        st.step(plan, &k, cell, t, s);
        out.after.push(f32s(&st.pos));
        out.margins.push(st.margins.iter().map(|m| m.f64() as f32).collect());
    }
    out
}

fn one_step(gpu: &Gpu, plan: &Plan) -> Result<Check> {
    let trials = (plan.trials.end - plan.trials.start).min(256) as u32;
    let (mut checked, mut ties, mut bad, mut worst) = (0usize, 0usize, 0usize, 0f64);
    for cell in &plan.cells {
        // The cell alone, at its point.
        let one = Plan { cells: vec![Cell { point: 0, ..*cell }], ..plan.at_point(cell.point) };
        let (cell, swarm) = (&one.cells[0], &one.points[0].swarm);
        for s in STEP_STATES.into_iter().filter(|&s| s < swarm.steps) {
            let CpuSteps { states, after, margins } =
                with_memory!(cell.scheme, f32, cpu_states::<f32>(&one, cell, trials, s));
            let got = gpu.step_from(&one, 0, &states, s)?;
            for t in 0..trials as usize {
                for i in 0..swarm.robots {
                    if (margins[t][i] as f64) < NEAR_TIE {
                        ties += 1;
                        continue;
                    }
                    checked += 1;
                    for c in 0..2 {
                        let (g, w) = (got[t][i][c] as f64, after[t][i][c] as f64);
                        let dev = (g - w).abs() / (1.0 + w.abs());
                        worst = worst.max(dev);
                        if dev > 1e-5 {
                            bad += 1;
                        }
                    }
                }
            }
        }
    }
    Ok(Check {
        name: "one step from the same state",
        passed: bad == 0,
        detail: format!(
            "{trials} trials x {} cells x steps {}: {checked} robots checked, {bad} coordinates beyond 1e-5(1+|x|) (worst {worst:.2e}), {ties} near ties (margin < {NEAR_TIE}) skipped",
            plan.cells.len(),
            STEP_STATES.map(|s| s.to_string()).join(", ")
        ),
    })
}

pub fn draws(g: &[TrialResult], c: &[TrialResult]) -> Check {
    let pairs = g.iter().zip(c).flat_map(|(a, b)| a.cells.iter().zip(&b.cells));
    let (mut total, mut bad) = (0usize, 0usize);
    for (a, b) in pairs {
        total += 1;
        if a.lost != b.lost || a.l[0] != b.l[0] || a.form_err[0] != b.form_err[0] {
            bad += 1;
        }
    }
    Check {
        name: "starts and loss patterns bit-identical",
        passed: bad == 0,
        detail: format!(
            "{total} (trial, cell) runs: {bad} with a different lost-packet count at some step or a different start"
        ),
    }
}

pub fn early_steps(g: &[TrialResult], c: &[TrialResult]) -> Check {
    let pairs: Vec<f64> =
        g.iter().zip(c).flat_map(|(a, b)| a.cells.iter().zip(&b.cells).map(|(x, y)| max_dev(&x.l, &y.l, 30))).collect();
    let ok = pairs.iter().filter(|&&d| d <= 1e-3).count();
    let frac = ok as f64 / pairs.len() as f64;
    Check {
        name: "per-trial l_alpha, steps 0-30",
        passed: frac >= 0.99,
        detail: format!(
            "{ok} of {} (trial, cell) pairs within 1e-3 at every step ({:.2} %; at least 99 % required)",
            pairs.len(),
            100.0 * frac
        ),
    }
}

pub fn curves(plan: &Plan, g: &[TrialResult], c: &[TrialResult]) -> Check {
    let agg = |r: &[TrialResult]| {
        let mut cv = Curves::new(plan);
        cv.add(r);
        cv
    };
    let (cg, cc) = (agg(g), agg(c));
    let (mut bad, mut worst) = (0usize, 0f64);
    for (a, b) in cg.cells.iter().zip(&cc.cells) {
        for (x, y) in a.l.iter().zip(&b.l) {
            let dev = (x.mean - y.mean).abs();
            let se = (x.sem().unwrap_or(0.0).powi(2) + y.sem().unwrap_or(0.0).powi(2)).sqrt();
            let allowed = (0.02 * y.mean.abs()).max(3.0 * se);
            worst = worst.max(if allowed > 0.0 {
                dev / allowed
            } else if dev > 0.0 {
                f64::INFINITY
            } else {
                0.0
            });
            if dev > allowed {
                bad += 1;
            }
        }
    }
    Check {
        name: "curves l_mean",
        passed: bad == 0,
        detail: format!(
            "{bad} (cell, step) means beyond 2 % or 3 combined standard errors (worst at {worst:.2} of the allowance)"
        ),
    }
}
