use clap::Parser;
use std::process::ExitCode;
use swarmplc::error::InputError;
use swarmplc::run::runner::Interrupted;

/// Counts the heap, for `bench --robots`' memory per trial.
#[global_allocator]
static HEAP: swarmplc::heap::Counting = swarmplc::heap::Counting;

/// One line, whatever the message quotes: control characters (a newline or NUL in a name the
/// user gave) are shown escaped.
fn one_line(msg: &str) -> String {
    msg.chars().flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect()
}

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
            if let Some(i) = e.downcast_ref::<Interrupted>() {
                eprintln!("{}", one_line(&i.to_string()));
                return ExitCode::from(128 + i.stopped.0 as u8);
            }
            eprintln!("error: {}", one_line(&format!("{e:#}")));
            if let Some(lines) = e.chain().find_map(|c| c.downcast_ref::<InputError>()?.excerpt()) {
                eprintln!("{lines}");
            }
            if e.chain().any(|c| c.downcast_ref::<InputError>().is_some()) {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
