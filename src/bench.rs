//! `swarmplc bench`: robot-steps per second on the paper configuration (n = 10, 210 steps,
//! the ideal twin plus one lossy cell), no files written.

use crate::conceal::Scheme;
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

#[derive(Clone, Debug)]
pub struct BenchResult {
    pub robot_steps: u64,
    /// Wall seconds of each repetition.
    pub seconds: Vec<f64>,
    pub threads: usize,
}

impl BenchResult {
    pub fn best_rate(&self) -> f64 {
        self.robot_steps as f64 / self.seconds.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    pub fn median_rate(&self) -> f64 {
        let mut s = self.seconds.clone();
        s.sort_by(f64::total_cmp);
        self.robot_steps as f64 / s[s.len() / 2]
    }
}

/// Runs the bench experiment `repeat` times on the CPU engine.
pub fn bench_cpu(exp: &Experiment, precision: Precision, threads: Option<usize>, repeat: usize) -> Result<BenchResult> {
    let plan = Plan::new(exp);
    let opts = RunOptions { threads, ..RunOptions::default() };
    let mut seconds = Vec::with_capacity(repeat);
    let mut used = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let mut checksum = 0.0;
        let info = run_chunks(&plan, precision, &opts, |trials| {
            // Touch the results so the work cannot be skipped.
            checksum += trials.iter().map(|t| t.cells[0].l[plan.swarm.steps]).sum::<f64>();
            Ok(())
        })?;
        seconds.push(start.elapsed().as_secs_f64());
        used = info.threads;
        std::hint::black_box(checksum);
    }
    Ok(BenchResult { robot_steps: exp.robot_steps(), seconds, threads: used })
}
