//! swarmplc: packet loss concealment for robot swarm pattern formation, as Monte Carlo
//! experiments. MODEL.md (docs/model.md here) is the contract every module implements.

pub mod conceal;
pub mod engine;
pub mod error;
pub mod merge;
pub mod model;
pub mod page;
pub mod plan;
pub mod plot;
pub mod provenance;
pub mod real;
pub mod report;
pub mod results;
pub mod rng;
pub mod spec;
pub mod stats;
pub mod bench;
pub mod cli;
pub mod output;
pub mod runner;
pub mod tables;
pub mod trace;
pub mod validate;
