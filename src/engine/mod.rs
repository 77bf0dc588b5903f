//! The engines: each turns a plan and a range of trial indices into `TrialResult`s.
pub mod cpu;
pub mod gpu;
