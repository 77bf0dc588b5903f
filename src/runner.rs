//! Runs an experiment chunk by chunk: the engine fills trials, the aggregates fold them in
//! trial order, `trials.csv` streams to disk, so memory is bounded by the chunk.

use crate::engine::cpu;
use crate::error::InputError;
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

/// Trials per chunk unless told otherwise: enough to keep every core busy, small enough that
/// a chunk of per-step series stays a few tens of MiB.
pub const DEFAULT_CHUNK: u64 = 256;

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub chunk: u64,
    pub threads: Option<usize>,
    pub quiet: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { chunk: DEFAULT_CHUNK, threads: None, quiet: true }
    }
}

/// The engine a run used, as the manifest records it.
#[derive(Clone, Debug, Serialize)]
pub struct EngineInfo {
    pub backend: &'static str,
    pub device: String,
    pub threads: usize,
}

/// Resolves the requested backend to an engine. Until the GPU engine exists `gpu` is refused
/// and `auto` means the CPU engine.
pub fn choose_engine(requested: Backend, quiet: bool) -> Result<&'static str, InputError> {
    match requested {
        Backend::Cpu => Ok("cpu"),
        Backend::Auto => {
            if !quiet {
                eprintln!("backend auto: using the CPU engine (this build has no GPU engine)");
            }
            Ok("cpu")
        }
        Backend::Gpu => Err(InputError::new(
            "backend gpu is not available: this build has no GPU engine yet; use --backend cpu or auto",
        )),
    }
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|m| m.trim().to_string()))
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Runs `body` on a pool of `threads` (all cores when None).
pub fn with_threads<T: Send>(threads: Option<usize>, body: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    Ok(pool.install(body))
}

/// Runs every trial of the plan through the CPU engine, handing each chunk to `sink` in order.
pub fn run_chunks(
    plan: &Plan,
    precision: Precision,
    opts: &RunOptions,
    mut sink: impl FnMut(&[TrialResult]) -> Result<()> + Send,
) -> Result<EngineInfo> {
    with_threads(opts.threads, || -> Result<EngineInfo> {
        for range in plan.chunks(opts.chunk) {
            let trials = cpu::run_chunk(plan, precision, range).map_err(|e| InputError(e.to_string()))?;
            sink(&trials)?;
        }
        Ok(EngineInfo { backend: "cpu", device: cpu_name(), threads: rayon::current_num_threads() })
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
    chunk_trials: u64,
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
    choose_engine(exp.backend, opts.quiet)?;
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
    let engine = run_chunks(&plan, exp.precision, opts, |trials| {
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
        chunk_trials: opts.chunk,
        wall_time_s: wall_s,
        robot_steps,
        robot_steps_per_s: robot_steps as f64 / wall_s,
        files: ["trials.csv", "curves.csv", "manifest.json"],
    };
    write_atomic(&out.path("manifest.json"), |w| Ok(serde_json::to_writer_pretty(w, &manifest)?))?;
    let out = out.commit()?;
    Ok(RunReport { out, wall_s, robot_steps })
}
