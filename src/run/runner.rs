//! Runs an experiment chunk by chunk: the engine fills trials, the aggregates fold them in
//! trial order, `trials.csv` streams to disk, so memory is bounded by the chunks in flight
//! (`Engine::chunks_ahead`: no more series than two full chunks hold). After every chunk a
//! checkpoint records where the run stands (and what `trials.csv` holds, with its hash), so an
//! interrupted run resumes to the same bytes, and a tampered one is refused.

use crate::engine::gpu::GpuTiming;
use crate::engine::{check_stop, CpuEngine, Engine, EngineRequest, Stopped, DEFAULT_GPU_MEMORY_MIB};
use crate::error::InputError;
use crate::model::outcome::TrialResult;
use crate::model::params::CONVERGED_PER_SPACING;
use crate::model::plan::Plan;
use crate::model::real::Precision;
use crate::report::curves::Curves;
use crate::report::tables::{write_header, write_rows, CurveRow, Layout, Record, TrialRow};
use crate::report::{ReportChoices, ReportOptions};
use crate::run::checkpoint::{same_experiment, Accumulators, Checkpoint, ACCUMULATORS, CHECKPOINT};
use crate::run::flow::flow;
use crate::run::integrity::{digest, hex, verify, FileRecord};
use crate::run::json::{read_sealed, write_json, write_sealed};
use crate::run::lock::FolderLock;
use crate::run::manifest::{EngineInfo, Manifest, Origin, MANIFEST};
use crate::run::output::{resolve, write_atomic, write_files, Staged};
use crate::run::progress::{say, watch};
use crate::run::rebuild::{read_manifest, rebuild};
use crate::run::shard::{chunks_from, describe, shard_plan, Shard};
use crate::spec::Experiment;
use anyhow::{Context, Result};
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::borrow::Cow;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// Tests set this to a chunk number to make a run fail right after that chunk's checkpoint,
/// as a lost device would (`panic-N`: panic there, as a bug would).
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
    /// How the statistics and figures are made.
    pub report: ReportOptions,
    /// The CPU engine (results do not depend on it).
    pub cpu_engine: CpuEngine,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            chunk: None,
            threads: None,
            quiet: true,
            adapter: None,
            gpu_memory: DEFAULT_GPU_MEMORY_MIB << 20,
            report: ReportOptions::default(),
            cpu_engine: CpuEngine::default(),
        }
    }
}

/// Runs `body` on a pool of `threads` (all cores when None).
pub fn with_threads<T: Send>(threads: Option<usize>, body: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    Ok(pool.install(body))
}

/// Runs the plan's trials from `from` on `engine`, handing each chunk to `sink` in trial order.
/// A chunk's sink (its rows, curves and checkpoint) runs while the engine computes the next
/// chunks, so the workers do not wait on it; the first error in chunk order stops the run.
pub fn run_chunks(
    engine: &Engine,
    plan: &Plan,
    from: u64,
    precision: Precision,
    opts: &RunOptions,
    sink: impl FnMut(&[TrialResult]) -> Result<()> + Send,
) -> Result<EngineInfo> {
    with_threads(opts.threads, || -> Result<EngineInfo> {
        let chunk = engine.chunk_size(plan, opts.chunk, opts.gpu_memory)?;
        let ranges: Vec<_> = chunks_from(plan, from, chunk).collect();
        let timings = flow(engine, plan, precision, &ranges, engine.chunks_ahead(plan, chunk), sink)?;
        let per_chunk: Vec<f64> = timings.iter().map(|t| t.kernel_s.unwrap_or(t.compute_s)).collect();
        let mut timing = GpuTiming::default();
        timings.iter().for_each(|&t| timing += t);
        let gpu = match engine {
            Engine::Gpu(g) => Some(g),
            Engine::Cpu(_) => None,
        };
        Ok(EngineInfo {
            backend: engine.name().into(),
            device: engine.device(),
            cpu_engine: match engine {
                Engine::Cpu(c) => Some(c.describe(precision)),
                Engine::Gpu(_) => None,
            },
            threads: rayon::current_num_threads(),
            chunk_trials: chunk,
            gpu_upload_s: timing.upload_s,
            gpu_compute_s: timing.compute_s,
            gpu_readback_s: timing.readback_s,
            gpu_timer: gpu.map(|g| g.timer().to_string()),
            gpu_kernel_s: timing.kernel_s,
            gpu_chunk_s: if gpu.is_some() { per_chunk } else { Vec::new() },
        })
    })?
}

/// What a finished run reports back.
pub struct RunReport {
    pub out: PathBuf,
    /// Seconds of simulation.
    pub wall_s: f64,
    /// Seconds in all, the statistics and figures included.
    pub total_s: f64,
    pub robot_steps: u64,
    /// The folder already held this result whole: nothing was run.
    pub reused: bool,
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

/// A run that a signal stopped: what it kept and how to go on. Printed as it is; the
/// process exits with 128 + the signal.
#[derive(Debug, thiserror::Error)]
#[error("{stopped}: {kept}")]
pub struct Interrupted {
    pub stopped: Stopped,
    kept: String,
}

/// `trials.csv` as it grows: the open file, and the bytes, rows and hash written so far.
struct TrialsFile {
    file: BufWriter<File>,
    hasher: Sha256,
    bytes: u64,
    rows: u64,
}

impl TrialsFile {
    fn append(&mut self, bytes: &[u8], rows: u64) -> Result<()> {
        self.file.write_all(bytes).context("cannot write trials.csv")?;
        self.hasher.update(bytes);
        self.bytes += bytes.len() as u64;
        self.rows += rows;
        Ok(())
    }

    /// Everything written so far, on disk.
    fn sync(&mut self) -> Result<()> {
        self.file.flush().context("cannot write trials.csv")?;
        self.file.get_mut().sync_data().context("cannot write trials.csv")?;
        Ok(())
    }

    /// The manifest's record of the file, from what was written: it is hashed once, as it
    /// streams, never read back.
    fn record(&self) -> FileRecord {
        let sha256 = hex(self.hasher.clone().finalize());
        FileRecord { name: TrialRow::FILE.into(), bytes: self.bytes, rows: Some(self.rows), sha256 }
    }

    /// Syncs the rows, then writes the checkpoint that counts them.
    fn checkpoint(&mut self, out: &Staged, c: Checkpoint) -> Result<()> {
        self.sync()?;
        let c = Checkpoint {
            trials_csv_bytes: self.bytes,
            trials_csv_rows: self.rows,
            trials_csv_sha256: hex(self.hasher.clone().finalize()),
            ..c
        };
        write_sealed(&out.path(CHECKPOINT), &c)
    }
}

/// Where a run starts: from scratch, or from a checkpoint.
struct Start {
    next_trial: u64,
    trials: TrialsFile,
    curves: Curves,
    resumed: bool,
}

/// Refuses a checkpoint that does not describe `trials.csv`, or the plan, exactly: a file cut,
/// padded or edited, a count or a next trial changed.
fn check_checkpoint(c: &Checkpoint, path: &Path, plan: &Plan) -> Result<Sha256> {
    let bad = |what: String| -> anyhow::Error {
        InputError::new(format!("{} does not match its checkpoint ({what}); start over with --force", path.display()))
            .into()
    };
    let len = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?.len();
    if len < c.trials_csv_bytes {
        return Err(bad(format!("{len} bytes on disk, the checkpoint counts {}", c.trials_csv_bytes)));
    }
    let (_, lines, hasher) = digest(path, Some(c.trials_csv_bytes))?;
    let rows = lines.saturating_sub(1);
    if hex(hasher.clone().finalize()) != c.trials_csv_sha256 || rows != c.trials_csv_rows {
        return Err(bad(format!("its first {} bytes hold {rows} rows with another SHA-256", c.trials_csv_bytes)));
    }
    let cells = plan.cells.len() as u64;
    let done = c.next_trial.checked_sub(plan.trials.start).filter(|_| c.next_trial <= plan.trials.end);
    if done.is_none_or(|d| d * cells != rows) {
        return Err(bad(format!(
            "next trial {} does not follow {rows} rows of {cells} cells from trial {}",
            c.next_trial, plan.trials.start
        )));
    }
    if c.curves.cells.iter().any(|cc| cc.l.first().is_some_and(|w| w.n != rows / cells)) {
        return Err(bad("its aggregates count other trials".into()));
    }
    Ok(hasher)
}

fn start(
    out: &Staged,
    plan: &Plan,
    layout: &Layout,
    experiment: &serde_json::Value,
    shard: Option<Shard>,
) -> Result<Start> {
    let path = out.path(TrialRow::FILE);
    let checkpoint = out.path(CHECKPOINT);
    if out.resuming() && checkpoint.exists() {
        let c: Checkpoint = read_sealed(&checkpoint)?;
        same_experiment("the interrupted run", &c.experiment, experiment)?;
        if c.shard != shard {
            return Err(InputError::new(format!(
                "the interrupted run is {}, this request {}: give the same --shard",
                describe(c.shard),
                describe(shard)
            ))
            .into());
        }
        let hasher = check_checkpoint(&c, &path, plan)?;
        // Rows past the checkpoint belong to a chunk that did not finish: cut them.
        let mut file =
            OpenOptions::new().write(true).open(&path).with_context(|| format!("cannot reopen {}", path.display()))?;
        file.set_len(c.trials_csv_bytes)?;
        file.seek(std::io::SeekFrom::End(0))?;
        let trials =
            TrialsFile { file: BufWriter::new(file), hasher, bytes: c.trials_csv_bytes, rows: c.trials_csv_rows };
        return Ok(Start { next_trial: c.next_trial, trials, curves: c.curves.into_owned(), resumed: true });
    }
    let file = File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut trials = TrialsFile { file: BufWriter::new(file), hasher: Sha256::new(), bytes: 0, rows: 0 };
    let mut header = Vec::new();
    write_header::<TrialRow, _>(&mut header, &layout.sweep)?;
    trials.append(&header, 0)?;
    let curves = Curves::new(plan);
    Ok(Start { next_trial: plan.trials.start, trials, curves, resumed: false })
}

/// The manifest of `target` when it already holds this experiment's (or shard's) finished
/// result, every file as its manifest records: a rerun (a requeued cluster task) then has
/// nothing to simulate.
fn finished_already(target: &Path, experiment: &serde_json::Value, shard: Option<Shard>) -> Result<Option<Manifest>> {
    if !target.join(MANIFEST).is_file() {
        return Ok(None);
    }
    let _lock = FolderLock::acquire(target)?;
    let m = read_manifest(target)?;
    if serde_json::to_value(&m.experiment)? != *experiment || m.shard != shard {
        return Ok(None);
    }
    let names: Vec<&str> = m.files.iter().map(|r| r.name.as_str()).collect();
    verify(target, &m.files, &names, "its manifest.json")?;
    Ok(Some(m))
}

/// Says how a stop after the last chunk left the run: every trial kept, the statistics not made.
fn stopped_after_trials(stopped: Stopped, total: u64, stage: &Path) -> anyhow::Error {
    let kept = format!(
        "all {total} trials are done and kept in {}, the statistics were not made; rerun the same command with --resume to make them (no trial is rerun)",
        stage.display()
    );
    Interrupted { stopped, kept }.into()
}

/// Runs the experiment (or one shard of it) and writes `trials.csv`, `curves.csv`, the
/// statistics, figures and `report.html`, `accumulators.json` and `manifest.json` into the
/// folder `target`, which appears only when the run has succeeded. A run that fails or is
/// interrupted after its first chunk keeps its finished chunks for `--resume`; a signal after
/// the last chunk keeps them all. A target that already holds this very result is left as it
/// is (its report rebuilt if other report options are asked for).
pub fn run_experiment(req: RunRequest) -> Result<RunReport> {
    let RunRequest { exp, target, force, resume, shard, opts } = req;
    let started = SystemTime::now();
    crate::run::interrupt::install();
    let target = &resolve(target, "--out")?;
    let experiment = serde_json::to_value(exp)?;
    if let Some(m) = if force { None } else { finished_already(target, &experiment, shard)? } {
        if m.report != opts.report {
            let r = opts.report;
            rebuild(
                target,
                ReportChoices { bootstrap: Some(r.bootstrap), centre: Some(r.centre), look: Some(r.look) },
            )?;
        }
        return Ok(RunReport { out: target.clone(), wall_s: 0.0, total_s: 0.0, robot_steps: 0, reused: true });
    }
    let plan = shard_plan(exp, shard);
    // Before anything is simulated or written: the report at the end would refuse it.
    opts.report.check_trials(plan.trials.end - plan.trials.start)?;
    let mut out = Staged::begin(target, force, resume)?;
    let engine = Engine::open(&EngineRequest {
        backend: exp.backend,
        adapter: opts.adapter.clone(),
        precision: exp.precision,
        cpu: opts.cpu_engine,
        quiet: opts.quiet,
    })?;
    let layout = Layout::new(exp, &plan);
    let Start { next_trial, mut trials, mut curves, resumed } = start(&out, &plan, &layout, &experiment, shard)?;
    if resumed {
        out.keep_on_failure();
    }
    let total = plan.trials.end - plan.trials.start;
    let fault_var = std::env::var(FAULT_AFTER_CHUNK).unwrap_or_default();
    let panics = fault_var.starts_with("panic-");
    let fault: Option<usize> = fault_var.trim_start_matches("panic-").parse().ok();
    let (mut chunks_done, mut done, mut saved) = (0usize, next_trial, next_trial);
    // When the last checkpoint ended and how long it took to write.
    let mut last_save: Option<(Instant, f64)> = None;
    // The checkpoint after trial `done`; `TrialsFile::checkpoint` fills in what it holds.
    fn checkpoint<'a>(
        experiment: &'a serde_json::Value,
        shard: Option<Shard>,
        done: u64,
        curves: &'a Curves,
    ) -> Checkpoint<'a> {
        Checkpoint {
            experiment: Cow::Borrowed(experiment),
            shard,
            next_trial: done,
            trials_csv_bytes: 0,
            trials_csv_rows: 0,
            trials_csv_sha256: String::new(),
            curves: Cow::Borrowed(curves),
        }
    }
    let begun = Instant::now();
    let result = watch(opts.quiet, total, next_trial - plan.trials.start, || {
        run_chunks(&engine, &plan, next_trial, exp.precision, &opts, |chunk| {
            // Each trial's rows formatted in parallel, written in trial order.
            let each = chunk.par_iter().map(|t| -> Result<Vec<u8>> {
                let rows: Vec<TrialRow> = (0..t.cells.len())
                    .map(|c| TrialRow::new(t.trial, &layout.cells[c], &t.cells[c], CONVERGED_PER_SPACING))
                    .collect();
                let mut bytes = Vec::new();
                write_rows(&mut bytes, &rows)?;
                Ok(bytes)
            });
            let bytes = each.collect::<Result<Vec<_>>>()?.concat();
            trials.append(&bytes, chunk.iter().map(|t| t.cells.len() as u64).sum())?;
            curves.add(chunk);
            done = chunk.last().map_or(done, |t| t.trial + 1);
            // A checkpoint holds every curve aggregate (115 MB for 500 α): written after every
            // chunk unless that would spend more than a tenth of the run writing them.
            let due = last_save.is_none_or(|(at, took)| took <= at.elapsed().as_secs_f64() / 10.0);
            if !due && fault != Some(chunks_done + 1) && out.kept() {
                chunks_done += 1;
                return Ok(());
            }
            let writing = Instant::now();
            trials.checkpoint(&out, checkpoint(&experiment, shard, done, &curves))?;
            out.keep_on_failure();
            saved = done;
            last_save = Some((Instant::now(), writing.elapsed().as_secs_f64()));
            chunks_done += 1;
            if fault == Some(chunks_done) {
                assert!(!panics, "injected panic after chunk {chunks_done} ({FAULT_AFTER_CHUNK})");
                anyhow::bail!("injected fault after chunk {chunks_done} ({FAULT_AFTER_CHUNK})");
            }
            Ok(())
        })
    });
    let engine_info = result.map_err(|e| {
        let kept = (saved - plan.trials.start, total, out.stage().display());
        let stopped = e.chain().find_map(|c| c.downcast_ref::<Stopped>()).copied();
        match (stopped, out.kept()) {
            (Some(stopped), true) => Interrupted {
                stopped,
                kept: format!(
                    "{} of {} trials are kept in {}; rerun the same command with --resume to finish",
                    kept.0, kept.1, kept.2
                ),
            }
            .into(),
            (Some(stopped), false) => Interrupted { stopped, kept: "no chunk had finished, so nothing is kept".into() }.into(),
            (None, true) => e.context(format!(
                "the run stopped after trial {} of {}..{}; the finished chunks are kept in {}: rerun the same command with --resume to finish it",
                saved,
                plan.trials.start,
                plan.trials.end,
                kept.2
            )),
            (None, false) => e,
        }
    })?;
    let wall_s = begun.elapsed().as_secs_f64();
    // Every trial is done: from here a failure, or a signal, keeps them all for --resume.
    if saved != done {
        trials.checkpoint(&out, checkpoint(&experiment, shard, done, &curves))?;
    }
    let trials_record = trials.record();
    drop(trials);
    out.keep_on_failure();
    let stop = |out: &Staged| check_stop().map_err(|s| stopped_after_trials(s, total, out.stage()));
    write_atomic(&out.path(CurveRow::FILE), |w| curves.write(w, &layout.sweep, &layout.cells))?;
    stop(&out)?;
    let quiet = opts.quiet;
    let tell = |s: &str| {
        if !quiet {
            say(s)
        }
    };
    let acc = Accumulators { experiment, shard, first_trial: plan.trials.start, end_trial: plan.trials.end, curves };
    let records = with_threads(opts.threads, || -> Result<Vec<FileRecord>> {
        // The accumulators are written while the report is made: neither reads the other.
        let (files, written) = rayon::join(
            || crate::report::build(out.stage(), exp, &layout, plan.trials.clone(), opts.report, &tell),
            || write_json(&out.path(ACCUMULATORS), &acc, false),
        );
        let files = files?;
        written?;
        stop(&out)?;
        write_files(out.stage(), &files)?;
        FileRecord::all(out.stage(), &[MANIFEST, CHECKPOINT], &[trials_record])
    })??;
    let robot_steps = Plan { trials: next_trial..plan.trials.end, ..plan.clone() }.robot_steps();
    let origin = Origin::Run {
        precision: exp.precision.name().into(),
        backend_requested: exp.backend,
        engine: engine_info,
        resumed_at_trial: resumed.then_some(next_trial),
        wall_time_s: wall_s,
        robot_steps,
        robot_steps_per_s: if wall_s > 0.0 { robot_steps as f64 / wall_s } else { 0.0 },
    };
    let manifest =
        Manifest::new(started, exp, shard, [plan.trials.start, plan.trials.end], origin, opts.report, records);
    write_json(&out.path(MANIFEST), &manifest, true)?;
    stop(&out)?;
    let kept = format!(
        "all {total} trials are kept in {}: rerun the same command with --resume to finish (no trial is rerun)",
        out.stage().display()
    );
    let out = out.commit().map_err(|e| e.context(kept))?;
    Ok(RunReport { out, wall_s, total_s: begun.elapsed().as_secs_f64(), robot_steps, reused: false })
}
