//! `manifest.json`: what a result folder holds and how it was made, for a run and for a merge.

use crate::engine::Backend;
use crate::report::ReportOptions;
use crate::run::integrity::FileRecord;
use crate::run::shard::Shard;
use crate::spec::Experiment;
use serde::{Deserialize, Serialize};
use std::time::SystemTime;

pub const MANIFEST: &str = "manifest.json";

/// The engine a run used.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EngineInfo {
    pub backend: String,
    pub device: String,
    /// The CPU engine and its instruction set, on the CPU (absent before 0.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_engine: Option<String>,
    pub threads: usize,
    pub chunk_trials: u64,
    pub gpu_upload_s: f64,
    pub gpu_compute_s: f64,
    pub gpu_readback_s: f64,
    /// On the GPU: how the kernels were timed (timestamp queries, or the wall clock where the
    /// adapter has none), the kernels' seconds in all, and each chunk's compute seconds by
    /// that timer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpu_timer: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpu_kernel_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gpu_chunk_s: Vec<f64>,
}

/// How the folder came about: a run (of the whole experiment or one shard), or a merge.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
// One per manifest, so the size of the larger variant does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Origin {
    Run {
        precision: String,
        backend_requested: Backend,
        engine: EngineInfo,
        resumed_at_trial: Option<u64>,
        wall_time_s: f64,
        robot_steps: u64,
        robot_steps_per_s: f64,
    },
    Merge {
        merged_from: Vec<MergedShard>,
    },
}

/// One shard a merged folder was made from.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MergedShard {
    pub dir: String,
    pub shard: Shard,
    pub engine: Option<EngineInfo>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub swarmplc_version: String,
    /// When this run or merge began, UTC (RFC 3339, to the second); empty in folders of
    /// swarmplc before 0.2, which did not record it.
    #[serde(default)]
    pub started_utc: String,
    /// The command line that made the folder (empty before 0.2).
    #[serde(default)]
    pub command: Vec<String>,
    /// The resolved experiment, every default filled in.
    pub experiment: Experiment,
    pub seed: u64,
    pub trials: u64,
    pub shard: Option<Shard>,
    pub trial_range: [u64; 2],
    #[serde(flatten)]
    pub origin: Origin,
    /// How its statistics and figures were made (absent before 0.4: the defaults).
    #[serde(default)]
    pub report: ReportOptions,
    /// Every other file of the folder as it was written (`report`, `merge` and `--resume`
    /// check them before they read).
    pub files: Vec<FileRecord>,
}

impl Manifest {
    /// The manifest of a folder whose making began at `started`, by this process.
    pub fn new(
        started: SystemTime,
        experiment: &Experiment,
        shard: Option<Shard>,
        trial_range: [u64; 2],
        origin: Origin,
        report: ReportOptions,
        files: Vec<FileRecord>,
    ) -> Manifest {
        Manifest {
            swarmplc_version: env!("CARGO_PKG_VERSION").into(),
            started_utc: humantime::format_rfc3339_seconds(started).to_string(),
            command: std::env::args().collect(),
            experiment: experiment.clone(),
            seed: experiment.seed,
            trials: experiment.trials,
            shard,
            trial_range,
            origin,
            report,
            files,
        }
    }

    pub fn engine(&self) -> Option<&EngineInfo> {
        match &self.origin {
            Origin::Run { engine, .. } => Some(engine),
            Origin::Merge { .. } => None,
        }
    }
}
