//! The model of MODEL.md (docs/model.md): everything a trial computes, independent of the
//! engine that runs it. Nothing here depends on another folder of the crate.
//!
//! | MODEL.md | here |
//! |---|---|
//! | §1 parameters | [`params`] |
//! | §2 one step | [`step`] (geometry, metrics), mirrored by `shaders/step.wgsl` |
//! | §3 schemes | [`scheme`] (the registry), [`conceal`] (functions, memories), mirrored by `shaders/conceal.wgsl`; the user's own in [`program`] |
//! | §4 randomness | [`rng`] (mirrored by `shaders/rng.wgsl`), [`start`] (initial positions), [`channel`] (which packets a link loses) |
//! | §5 what a trial reports | [`outcome`] |
//! | §6 divergence | [`diverge`] (mirrored by the reduction of `shaders/swarm.wgsl`) |
//!
//! The formulas of [`step`] and [`conceal`] are written once over [`num::Num`]: on one float for the
//! reference engine, on a block of trials' floats for the SIMD engine.

pub mod channel;
pub mod conceal;
pub mod diverge;
pub mod num;
pub mod outcome;
pub mod params;
pub mod plan;
pub mod program;
pub mod real;
pub mod rng;
pub mod scheme;
pub mod start;
pub mod step;
