//! The GPU engine: wgpu compute pipelines over the WGSL files in `shaders/`, producing the same
//! `TrialResult`s as the CPU engines. A chunk of trials is one set of buffers: the host places
//! the robots (model::start, the same bits as the CPU engines); per window of steps one
//! dispatch runs the ideal twin and one per scheme its cells, the swarm on chip
//! (shaders/swarm.wgsl; docs/architecture.md, "The GPU kernel"), and the per-step series come
//! back in one readback.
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
