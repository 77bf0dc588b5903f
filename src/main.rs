use clap::Parser;
use std::process::ExitCode;
use swarmplc::error::InputError;

fn main() -> ExitCode {
    // Output piped into `head` and the like: end quietly when the reader goes, as Unix tools
    // do, instead of panicking on a write to a closed pipe.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Mesa's Vulkan drivers look for a Wayland display when probed and print an error line
    // when XDG_RUNTIME_DIR is unset (headless machines, CI). Nothing here draws; pointing it at
    // the temporary folder keeps stderr to this program's own messages. Set before any thread
    // exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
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
