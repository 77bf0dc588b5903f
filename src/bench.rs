//! `swarmplc bench`: robot-steps per second on the paper configuration (n = 10, 210 steps, the
//! ideal twin plus one lossy cell at α = 0.2), for several batch sizes and both engines side by
//! side, no files written. A robot-step is one robot's whole update in one run.

use crate::conceal::Scheme;
use crate::engine::Engine;
use crate::plan::Plan;
use crate::real::Precision;
use crate::runner::{run_chunks, RunOptions};
use crate::spec::Experiment;
use anyhow::Result;
use std::time::Instant;

/// The benchmark's experiment: the paper's swarm, `scheme` at α = 0.2.
pub fn bench_experiment(trials: u64, scheme: Scheme) -> Experiment {
    let text = format!("name = \"bench\"\ntrials = {trials}\nseed = 1\nschemes = [\"{scheme}\"]\n[channel]\nalpha = [0.2]\n");
    Experiment::parse(&text, "bench", "bench").expect("the bench experiment is valid")
}

/// The best of `repeat` runs of one batch size on one engine.
#[derive(Clone, Debug)]
pub struct BenchRow {
    pub engine: &'static str,
    pub trials: u64,
    pub robot_steps: u64,
    pub best_s: f64,
    pub upload_s: f64,
    pub compute_s: f64,
    pub readback_s: f64,
}

impl BenchRow {
    pub fn rate(&self) -> f64 {
        self.robot_steps as f64 / self.best_s
    }
}

pub fn bench(engine: &Engine, exp: &Experiment, precision: Precision, opts: &RunOptions, repeat: usize) -> Result<BenchRow> {
    let plan = Plan::new(exp);
    let mut best: Option<BenchRow> = None;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let mut checksum = 0.0;
        let info = run_chunks(engine, &plan, plan.trials.start, precision, opts, |trials| {
            // Touch the results so the work cannot be skipped.
            checksum += trials.iter().map(|t| t.cells[0].l[plan.swarm.steps]).sum::<f64>();
            Ok(())
        })?;
        std::hint::black_box(checksum);
        let row = BenchRow {
            engine: engine.name(),
            trials: exp.trials,
            robot_steps: exp.robot_steps(),
            best_s: start.elapsed().as_secs_f64(),
            upload_s: info.gpu_upload_s,
            compute_s: info.gpu_compute_s,
            readback_s: info.gpu_readback_s,
        };
        if best.as_ref().is_none_or(|b| row.best_s < b.best_s) {
            best = Some(row);
        }
    }
    Ok(best.expect("at least one repetition"))
}
