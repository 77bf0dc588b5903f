//! Running experiments: splitting trials into shards and chunks, the chunked run with its
//! checkpoints and manifest, output folders that appear whole, merging shards, and rebuilding
//! a finished folder's report.

pub mod checkpoint;
pub mod flow;
pub mod integrity;
pub mod interrupt;
pub mod json;
pub mod lock;
pub mod manifest;
pub mod merge;
pub mod output;
pub mod progress;
pub mod rebuild;
pub mod runner;
pub mod shard;
