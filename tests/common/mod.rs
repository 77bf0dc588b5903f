//! Running the binary from the black-box tests. Each test crate uses only some of these.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmplc"))
}

pub fn swarmplc(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().unwrap()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The first line of stderr that is one of ours ("error: …").
pub fn first_error_line(o: &Output) -> String {
    stderr(o).lines().find(|l| l.starts_with("error")).unwrap_or("").to_string()
}
