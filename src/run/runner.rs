//! Runs an experiment chunk by chunk: the engine fills trials, the aggregates fold them in
//! trial order, `trials.csv` streams to disk, so memory is bounded by the chunk. After every
//! chunk a checkpoint records where the run stands, so an interrupted run resumes to the same
//! bytes.

use crate::engine::gpu::GpuTiming;
use crate::engine::{Engine, EngineRequest, DEFAULT_GPU_MEMORY_MIB};
use crate::error::InputError;
use crate::model::outcome::TrialResult;
use crate::model::params::CONVERGED_PER_SPACING;
use crate::model::plan::Plan;
use crate::model::real::Precision;
use crate::report::curves::Curves;
use crate::report::summary::DEFAULT_BOOTSTRAP;
use crate::report::tables::{write_header, write_rows, write_table, CurveRow, Record, TrialRow};
use crate::run::checkpoint::{read_json, same_experiment, Accumulators, Checkpoint, ACCUMULATORS, CHECKPOINT};
use crate::run::manifest::{EngineInfo, Manifest, Origin, MANIFEST};
use crate::run::output::{write_atomic, write_files, Staged};
use crate::run::shard::{chunks_from, shard_plan, Shard};
use crate::spec::Experiment;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::borrow::Cow;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Tests set this to a chunk number to make a run fail right after that chunk's checkpoint,
/// as a lost device would.
pub const FAULT_AFTER_CHUNK: &str = "SWARMPLC_FAULT_AFTER_CHUNK";

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Trials per chunk (default: the engine's); results do not depend on it.
    pub chunk: Option<u64>,
    pub threads: Option<usize>,
    pub quiet: bool,
    pub adapter: Option<String>,
    /// GPU memory a chunk may use, bytes.
    pub gpu_memory: u64,
    /// Bootstrap resamples of the statistics.
    pub bootstrap: usize,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            chunk: None,
            threads: None,
            quiet: true,
            adapter: None,
            gpu_memory: DEFAULT_GPU_MEMORY_MIB << 20,
            bootstrap: DEFAULT_BOOTSTRAP,
        }
    }
}

/// Runs `body` on a pool of `threads` (all cores when None).
pub fn with_threads<T: Send>(threads: Option<usize>, body: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    Ok(pool.install(body))
}

/// Runs the plan's trials from `from` on `engine`, handing each chunk to `sink` in trial order.
pub fn run_chunks(
    engine: &Engine,
    plan: &Plan,
    from: u64,
    precision: Precision,
    opts: &RunOptions,
    mut sink: impl FnMut(&[TrialResult]) -> Result<()> + Send,
) -> Result<EngineInfo> {
    with_threads(opts.threads, || -> Result<EngineInfo> {
        let chunk = engine.chunk_size(plan, opts.chunk, opts.gpu_memory)?;
        let mut timing = GpuTiming::default();
        for range in chunks_from(plan, from, chunk) {
            let (trials, t) = engine.run_chunk(plan, precision, range)?;
            timing += t;
            sink(&trials)?;
        }
        Ok(EngineInfo {
            backend: engine.name().into(),
            device: engine.device(),
            threads: rayon::current_num_threads(),
            chunk_trials: chunk,
            gpu_upload_s: timing.upload_s,
            gpu_compute_s: timing.compute_s,
            gpu_readback_s: timing.readback_s,
        })
    })?
}

/// What a finished run reports back.
pub struct RunReport {
    pub out: PathBuf,
    pub wall_s: f64,
    pub robot_steps: u64,
}

/// A run as the command line asks for it.
pub struct RunRequest<'a> {
    pub exp: &'a Experiment,
    pub target: &'a Path,
    pub force: bool,
    pub resume: bool,
    pub shard: Option<Shard>,
    pub opts: RunOptions,
}

/// Where a run starts: from scratch, or from a checkpoint.
struct Start {
    next_trial: u64,
    trials: File,
    curves: Curves,
    resumed: bool,
}

fn start(out: &Staged, plan: &Plan, experiment: &serde_json::Value, shard: Option<Shard>) -> Result<Start> {
    let path = out.path("trials.csv");
    let checkpoint = out.path(CHECKPOINT);
    if out.resuming() && checkpoint.exists() {
        let c: Checkpoint = read_json(&checkpoint)?;
        same_experiment("the interrupted run", &c.experiment, experiment)?;
        if c.shard != shard {
            return Err(InputError::new(format!(
                "the interrupted run is shard {:?}, this request {:?}",
                c.shard, shard
            ))
            .into());
        }
        // Rows past the checkpoint belong to a chunk that did not finish: cut them.
        let mut trials =
            OpenOptions::new().write(true).open(&path).with_context(|| format!("cannot reopen {}", path.display()))?;
        trials.set_len(c.trials_csv_bytes)?;
        trials.seek(std::io::SeekFrom::End(0))?;
        return Ok(Start { next_trial: c.next_trial, trials, curves: c.curves.into_owned(), resumed: true });
    }
    let mut trials = File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
    write_header::<TrialRow, _>(&mut trials)?;
    Ok(Start {
        next_trial: plan.trials.start,
        trials,
        curves: Curves::new(plan.cells.len(), plan.swarm.steps),
        resumed: false,
    })
}

/// Runs the experiment (or one shard of it) and writes `trials.csv`, `curves.csv`, the
/// statistics, figures and `report.html`, `accumulators.json` and `manifest.json` into the
/// folder `target`, which appears only when the run has succeeded. A run that fails after its first chunk keeps its finished chunks
/// for `--resume`.
pub fn run_experiment(req: RunRequest) -> Result<RunReport> {
    let RunRequest { exp, target, force, resume, shard, opts } = req;
    let mut out = Staged::begin(target, force, resume)?;
    let engine = Engine::open(&EngineRequest {
        backend: exp.backend,
        gpu_unsupported: exp.gpu_unsupported(),
        adapter: opts.adapter.clone(),
        precision: exp.precision,
        quiet: opts.quiet,
    })?;
    let plan = shard_plan(exp, shard);
    let experiment = serde_json::to_value(exp)?;
    let Start { next_trial, trials, mut curves, resumed } = start(&out, &plan, &experiment, shard)?;
    if resumed {
        out.keep_on_failure();
    }
    let total = plan.trials.end - plan.trials.start;
    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} trials  {per_sec}  ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_position(next_trial - plan.trials.start);
    let mut writer = BufWriter::new(trials);
    let converged_below = CONVERGED_PER_SPACING * plan.swarm.spacing;
    let fault: Option<usize> = std::env::var(FAULT_AFTER_CHUNK).ok().and_then(|v| v.parse().ok());
    let (mut chunks_done, mut done) = (0usize, next_trial);
    let begun = Instant::now();
    let result = run_chunks(&engine, &plan, next_trial, exp.precision, &opts, |trials| {
        let rows: Vec<TrialRow> = trials
            .iter()
            .flat_map(|t| {
                plan.cells.iter().zip(&t.cells).map(|(cell, run)| TrialRow::new(t.trial, cell, run, converged_below))
            })
            .collect();
        write_rows(&mut writer, &rows)?;
        trials.iter().for_each(|t| curves.add(t));
        done = trials.last().map_or(done, |t| t.trial + 1);
        // The rows reach the disk before the checkpoint that counts them.
        writer.flush()?;
        let file = writer.get_mut();
        file.sync_data()?;
        let bytes = file.stream_position()?;
        let c = Checkpoint {
            experiment: Cow::Borrowed(&experiment),
            shard,
            next_trial: done,
            trials_csv_bytes: bytes,
            curves: Cow::Borrowed(&curves),
        };
        write_atomic(&out.path(CHECKPOINT), |w| Ok(serde_json::to_writer(w, &c)?))?;
        out.keep_on_failure();
        bar.inc(trials.len() as u64);
        chunks_done += 1;
        if fault == Some(chunks_done) {
            anyhow::bail!("injected fault after chunk {chunks_done} ({FAULT_AFTER_CHUNK})");
        }
        Ok(())
    });
    let engine_info = result.map_err(|e| {
        if out.kept() {
            e.context(format!(
                "the run stopped after trial {} of {}..{}; the finished chunks are kept in {}: rerun the same command with --resume to finish it",
                done,
                plan.trials.start,
                plan.trials.end,
                out.stage().display()
            ))
        } else {
            e
        }
    })?;
    let wall_s = begun.elapsed().as_secs_f64();
    bar.finish_and_clear();
    writer.flush()?;
    write_atomic(&out.path(CurveRow::FILE), |w| write_table(w, &curves.rows(&plan)))?;
    let files =
        with_threads(opts.threads, || crate::report::build(out.stage(), exp, plan.trials.clone(), opts.bootstrap))??;
    write_files(out.stage(), &files)?;
    let acc = Accumulators { experiment, shard, first_trial: plan.trials.start, end_trial: plan.trials.end, curves };
    write_atomic(&out.path(ACCUMULATORS), |w| Ok(serde_json::to_writer(w, &acc)?))?;
    let robot_steps = Plan { trials: next_trial..plan.trials.end, ..plan.clone() }.robot_steps();
    let origin = Origin::Run {
        precision: exp.precision.name().into(),
        backend_requested: exp.backend,
        engine: engine_info,
        resumed_at_trial: resumed.then_some(next_trial),
        wall_time_s: wall_s,
        robot_steps,
        robot_steps_per_s: robot_steps as f64 / wall_s,
    };
    let manifest = Manifest::new(exp, shard, [plan.trials.start, plan.trials.end], origin);
    write_atomic(&out.path(MANIFEST), |w| Ok(serde_json::to_writer_pretty(w, &manifest)?))?;
    std::fs::remove_file(out.path(CHECKPOINT)).ok();
    let out = out.commit()?;
    Ok(RunReport { out, wall_s, robot_steps })
}
