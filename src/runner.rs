//! Runs an experiment chunk by chunk: the engine fills trials, the aggregates fold them in
//! trial order, `trials.csv` streams to disk, so memory is bounded by the chunk.

use crate::engine::gpu::GpuTiming;
use crate::engine::{Engine, EngineRequest, DEFAULT_GPU_MEMORY_MIB};
use crate::output::{write_atomic, Staged};
use crate::plan::Plan;
use crate::real::Precision;
use crate::results::{Curves, TrialResult};
use crate::spec::{Backend, Experiment};
use crate::tables::{write_curves, TrialsWriter};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Trials per chunk (default: the engine's); results do not depend on it.
    pub chunk: Option<u64>,
    pub threads: Option<usize>,
    pub quiet: bool,
    pub adapter: Option<String>,
    /// GPU memory a chunk may use, bytes.
    pub gpu_memory: u64,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { chunk: None, threads: None, quiet: true, adapter: None, gpu_memory: DEFAULT_GPU_MEMORY_MIB << 20 }
    }
}

/// The engine a run used, as the manifest records it.
#[derive(Clone, Debug, Serialize)]
pub struct EngineInfo {
    pub backend: &'static str,
    pub device: String,
    pub threads: usize,
    pub chunk_trials: u64,
    pub gpu_upload_s: f64,
    pub gpu_compute_s: f64,
    pub gpu_readback_s: f64,
}

/// Runs `body` on a pool of `threads` (all cores when None).
pub fn with_threads<T: Send>(threads: Option<usize>, body: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    Ok(pool.install(body))
}

/// Runs every trial of the plan on `engine`, handing each chunk to `sink` in trial order.
pub fn run_chunks(
    engine: &Engine,
    plan: &Plan,
    precision: Precision,
    opts: &RunOptions,
    mut sink: impl FnMut(&[TrialResult]) -> Result<()> + Send,
) -> Result<EngineInfo> {
    with_threads(opts.threads, || -> Result<EngineInfo> {
        let chunk = engine.chunk_size(plan, opts.chunk, opts.gpu_memory)?;
        let mut timing = GpuTiming::default();
        for range in plan.chunks(chunk) {
            let (trials, t) = engine.run_chunk(plan, precision, range)?;
            timing += t;
            sink(&trials)?;
        }
        Ok(EngineInfo {
            backend: engine.name(),
            device: engine.device(),
            threads: rayon::current_num_threads(),
            chunk_trials: chunk,
            gpu_upload_s: timing.upload_s,
            gpu_compute_s: timing.compute_s,
            gpu_readback_s: timing.readback_s,
        })
    })?
}

#[derive(Serialize)]
struct Manifest<'a> {
    swarmplc_version: &'static str,
    experiment: &'a Experiment,
    seed: u64,
    trials: u64,
    precision: &'static str,
    backend_requested: Backend,
    engine: EngineInfo,
    wall_time_s: f64,
    robot_steps: u64,
    robot_steps_per_s: f64,
    files: [&'static str; 3],
}

/// What a finished run reports back.
pub struct RunReport {
    pub out: PathBuf,
    pub wall_s: f64,
    pub robot_steps: u64,
}

/// Runs the experiment and writes `trials.csv`, `curves.csv`, `manifest.json` into the folder
/// `target`, which appears only when the run has succeeded.
pub fn run_experiment(exp: &Experiment, target: &Path, force: bool, opts: &RunOptions) -> Result<RunReport> {
    crate::output::check_target(target, force, "--out")?;
    let engine = Engine::open(&EngineRequest {
        backend: exp.backend,
        adapter: opts.adapter.clone(),
        precision: exp.precision,
        quiet: opts.quiet,
    })?;
    let out = Staged::begin(target, force)?;
    let plan = Plan::new(exp);
    let bar = if opts.quiet { ProgressBar::hidden() } else { ProgressBar::with_draw_target(Some(exp.trials), ProgressDrawTarget::stderr()) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} trials  {per_sec}  ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let trials_path = out.path("trials.csv");
    let file = File::create(&trials_path).with_context(|| format!("cannot write {}", trials_path.display()))?;
    let mut writer = TrialsWriter::new(BufWriter::new(file), &plan)?;
    let mut curves = Curves::new(plan.cells.len(), plan.swarm.steps);
    let start = Instant::now();
    let engine = run_chunks(&engine, &plan, exp.precision, opts, |trials| {
        writer.write(&plan, trials)?;
        trials.iter().for_each(|t| curves.add(t));
        bar.inc(trials.len() as u64);
        Ok(())
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    use std::io::Write;
    writer.finish()?.flush()?;
    write_atomic(&out.path("curves.csv"), |w| write_curves(w, &plan, &curves))?;
    let robot_steps = exp.robot_steps();
    let manifest = Manifest {
        swarmplc_version: env!("CARGO_PKG_VERSION"),
        experiment: exp,
        seed: exp.seed,
        trials: exp.trials,
        precision: exp.precision.name(),
        backend_requested: exp.backend,
        engine,
        wall_time_s: wall_s,
        robot_steps,
        robot_steps_per_s: robot_steps as f64 / wall_s,
        files: ["trials.csv", "curves.csv", "manifest.json"],
    };
    write_atomic(&out.path("manifest.json"), |w| Ok(serde_json::to_writer_pretty(w, &manifest)?))?;
    let out = out.commit()?;
    Ok(RunReport { out, wall_s, robot_steps })
}
