//! The GPU engine: wgpu compute pipelines over the WGSL files in `shaders/`, producing the same
//! `TrialResult`s as the CPU engine. A chunk of trials is one set of buffers: the host places the
//! robots (model::start, the same bits as the CPU engine), each step is three dispatches of one
//! kernel (step, per-robot metrics, reduction; see shaders/kernels.wgsl for why), and the
//! per-step series come back in one readback.
//!
//! `device` opens an adapter and holds the pipelines, `shader` composes the WGSL program and
//! the `Params` it shares with the host, `run` runs chunks, `probe` exposes single functions
//! to the agreement checks.

mod device;
mod probe;
mod run;
pub mod shader;

pub use device::{check_backend_env, list_adapters, AdapterSummary, Gpu, GpuTiming, GpuUnavailable};
pub use run::{StepLink, StepState, MAX_CHUNK};
