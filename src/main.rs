use clap::Parser;
use std::process::ExitCode;
use swarmplc::error::InputError;

fn main() -> ExitCode {
    let cli = swarmplc::cli::Cli::parse();
    match swarmplc::cli::main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.chain().any(|c| c.downcast_ref::<InputError>().is_some()) {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
