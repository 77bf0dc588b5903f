//! The engines: each turns a plan and a range of trial indices into `TrialResult`s, the same
//! record whichever engine made it. `Engine` is the one interface the rest of the crate uses.
pub mod gpu;
pub mod lanes;
pub mod reference;

use crate::error::InputError;
use crate::model::outcome::TrialResult;
use crate::model::plan::Plan;
use crate::model::real::Precision;
use anyhow::Result;
use gpu::{Gpu, GpuTiming};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none), set by `run::interrupt`: the engines give
/// up the chunk they compute at its next trial (CPU) or submission (GPU).
pub static STOP: AtomicUsize = AtomicUsize::new(0);

/// Trials the engines have finished in this process, for progress: the CPU engine counts each
/// trial as it ends, the GPU engine a chunk's trials when it is read back.
pub static TRIALS_DONE: AtomicU64 = AtomicU64::new(0);

/// Why an engine gave up a chunk: the run was asked to stop by signal `.0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("interrupted by {}", signal_name(*.0))]
pub struct Stopped(pub i32);

impl Backend {
    /// The name experiment files and `--backend` use.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        }
    }
}

fn signal_name(sig: i32) -> String {
    match sig {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        _ => format!("signal {sig}"),
    }
}

/// Err when a stop was asked for.
pub fn check_stop() -> Result<(), Stopped> {
    match STOP.load(Ordering::SeqCst) {
        0 => Ok(()),
        sig => Err(Stopped(sig as i32)),
    }
}

/// Which CPU engine runs the trials: the same bytes either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum CpuEngine {
    /// Trials in SIMD lanes, the instruction set chosen at run time (engine::lanes).
    #[default]
    Simd,
    /// One trial at a time, the line-for-line twin of MODEL.md (engine::reference).
    Reference,
}

impl CpuEngine {
    pub fn name(self) -> &'static str {
        match self {
            CpuEngine::Simd => "simd",
            CpuEngine::Reference => "reference",
        }
    }

    /// Trials a worker thread runs at once.
    pub fn lanes(self, precision: Precision) -> usize {
        match (self, precision) {
            (CpuEngine::Simd, Precision::F32) => lanes::LANES_F32,
            (CpuEngine::Simd, Precision::F64) => lanes::LANES_F64,
            (CpuEngine::Reference, _) => 1,
        }
    }

    /// The engine and how it computes here: "simd (avx2, 16 lanes in f32)", "reference".
    pub fn describe(self, precision: Precision) -> String {
        match self {
            CpuEngine::Simd => format!(
                "simd ({}, {} lanes in {})",
                crate::simd::instruction_set(),
                self.lanes(precision),
                precision.name()
            ),
            CpuEngine::Reference => "reference".into(),
        }
    }
}

/// Which engine a run asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The CPU engine `--engine` names (simd unless told).
    Cpu,
    /// The GPU engine on any adapter, software ones included.
    Gpu,
    /// A hardware GPU when there is one, else the CPU engine.
    Auto,
}

/// Trials per CPU chunk unless told otherwise: enough to keep every core busy.
pub const CPU_CHUNK: u64 = 256;
/// Host memory a chunk's per-step series may take unless told otherwise (`--chunk`): a trial
/// of a 500-α experiment of every scheme holds 24 MB of them, so its chunks get fewer trials
/// (but never fewer than a block of SIMD lanes per thread).
pub const CHUNK_SERIES_BYTES: u64 = 48 << 20;

/// Bytes of per-step series one trial of `plan` returns (`CellRun`: l, est_err_sum, lost,
/// form_err per step and cell).
fn series_bytes(plan: &Plan) -> u64 {
    let per_step = (3 * std::mem::size_of::<f64>() + std::mem::size_of::<u32>()) as u64;
    plan.cells.iter().map(|c| (plan.points[c.point].swarm.steps as u64 + 1) * per_step).sum()
}
/// GPU memory a run may use unless told otherwise (`--gpu-memory`, MiB).
pub const DEFAULT_GPU_MEMORY_MIB: u64 = 1024;

/// The engine a run uses.
pub enum Engine {
    Cpu(CpuEngine),
    Gpu(Box<Gpu>),
}

/// Which engine to open and how.
#[derive(Clone, Debug)]
pub struct EngineRequest {
    pub backend: Backend,
    pub adapter: Option<String>,
    pub precision: Precision,
    /// The CPU engine, where the CPU runs the trials.
    pub cpu: CpuEngine,
    pub quiet: bool,
}

impl Engine {
    /// cpu: the CPU engine. gpu: any adapter, software ones included, or a clear error.
    /// auto: a hardware GPU when there is one (and the precision is f32), else the CPU engine;
    /// says which on stderr.
    pub fn open(req: &EngineRequest) -> Result<Engine, InputError> {
        let f32_only = |what: &str| {
            InputError::new(format!(
                "{what}: the GPU engine computes in f32; use --precision f32, or --backend cpu for f64"
            ))
        };
        match req.backend {
            Backend::Cpu => Ok(Engine::Cpu(req.cpu)),
            Backend::Gpu => {
                if req.precision == Precision::F64 {
                    return Err(f32_only("--backend gpu with --precision f64"));
                }
                let g = Gpu::open(req.adapter.as_deref(), false)
                    .map_err(|e| InputError::new(format!("--backend gpu: {e}; use --backend cpu or auto")))?;
                Ok(Engine::Gpu(Box::new(g)))
            }
            Backend::Auto => {
                let choice = if req.precision == Precision::F64 {
                    Err("precision f64".to_string())
                } else {
                    Gpu::open(req.adapter.as_deref(), true).map_err(|e| e.to_string())
                };
                let engine = match choice {
                    Ok(g) => Engine::Gpu(Box::new(g)),
                    Err(why) => {
                        if !req.quiet {
                            eprintln!("backend auto: using the CPU engine ({why})");
                        }
                        return Ok(Engine::Cpu(req.cpu));
                    }
                };
                if !req.quiet {
                    eprintln!("backend auto: using the GPU engine on {}", engine.device());
                }
                Ok(engine)
            }
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Engine::Cpu(_) => "cpu",
            Engine::Gpu(_) => "gpu",
        }
    }

    /// The engine in a word: simd, reference or gpu.
    pub fn label(&self) -> &'static str {
        match self {
            Engine::Cpu(c) => c.name(),
            Engine::Gpu(_) => "gpu",
        }
    }

    /// The device in words.
    pub fn device(&self) -> String {
        match self {
            Engine::Cpu(_) => cpu_name(),
            Engine::Gpu(g) => g.describe(),
        }
    }

    /// Trials per chunk: `requested`, capped on the GPU by what fits `gpu_memory` bytes; on
    /// the CPU, unrequested, `CPU_CHUNK` capped so that the chunk's series fit
    /// `CHUNK_SERIES_BYTES`.
    pub fn chunk_size(&self, plan: &Plan, requested: Option<u64>, gpu_memory: u64) -> Result<u64> {
        match self {
            Engine::Cpu(_) => {
                // At least a block of lanes per thread, or the SIMD engine idles.
                let fits = (CHUNK_SERIES_BYTES / series_bytes(plan).max(1))
                    .max((lanes::LANES_F32 * rayon::current_num_threads()) as u64);
                Ok(requested.unwrap_or(CPU_CHUNK.min(fits)))
            }
            Engine::Gpu(g) => {
                let most = g.max_chunk(plan, gpu_memory)?;
                Ok(requested.map_or(most, |r| r.min(most)))
            }
        }
    }

    /// Chunks of `chunk` trials to compute at once (`run::flow`): two on the CPU, so that the
    /// cores that finish a chunk's last blocks start the next one's, where the three chunks
    /// then held (two computing, one written) take no more series than two chunks of
    /// `CHUNK_SERIES_BYTES`; else one, as on the GPU, whose chunk fills the memory it may use.
    pub fn chunks_ahead(&self, plan: &Plan, chunk: u64) -> usize {
        match self {
            Engine::Cpu(_) if 3 * chunk * series_bytes(plan) <= 2 * CHUNK_SERIES_BYTES => 2,
            _ => 1,
        }
    }

    /// Runs trials `range` (no more than `chunk_size`), lengths in d_u.
    pub fn run_chunk(
        &self,
        plan: &Plan,
        precision: Precision,
        range: Range<u64>,
    ) -> Result<(Vec<TrialResult>, GpuTiming)> {
        let (mut trials, timing) = match self {
            Engine::Cpu(CpuEngine::Simd) => (lanes::run_chunk(plan, precision, range)?, GpuTiming::default()),
            Engine::Cpu(CpuEngine::Reference) => (reference::run_chunk(plan, precision, range)?, GpuTiming::default()),
            Engine::Gpu(g) => {
                let trials = range.end - range.start;
                let out = g.run_chunk(plan, range)?;
                TRIALS_DONE.fetch_add(trials, Ordering::Relaxed);
                out
            }
        };
        for t in &mut trials {
            for (run, cell) in t.cells.iter_mut().zip(&plan.cells) {
                run.to_du(plan.point(cell).swarm.spacing);
            }
        }
        Ok((trials, timing))
    }
}

pub(crate) fn cpu_name() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|m| m.trim().to_string())
    });
    format!(
        "{} ({} threads)",
        model.unwrap_or_else(|| std::env::consts::ARCH.to_string()),
        rayon::current_num_threads()
    )
}
