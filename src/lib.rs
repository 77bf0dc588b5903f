//! swarmplc: packet loss concealment for robot swarm pattern formation, as Monte Carlo
//! experiments. MODEL.md (docs/model.md here) is the contract every module implements;
//! docs/architecture.md maps the flow of one experiment through the folders.
//!
//! The folders depend downwards only: `model` on nothing, `engine` on `model`, `spec` on both,
//! `report` on `model` and `spec`, `run` on all of them; the commands (`cli`, `bench`, `trace`,
//! `validate`) sit on top; `simd` (the run-time choice of instruction set) and `read` (bounded
//! reads of regular files) serve any of them.

pub mod bench;
pub mod cli;
pub mod engine;
pub mod error;
pub mod heap;
pub mod model;
pub mod read;
pub mod report;
pub mod run;
pub mod simd;
pub mod spec;
pub mod trace;
pub mod validate;
