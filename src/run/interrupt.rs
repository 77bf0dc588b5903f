//! SIGINT and SIGTERM during a run: the first one asks the engines to stop (`engine::STOP`),
//! so the run abandons its current chunk, keeps its checkpoint and says how to resume; a
//! second one ends the process at once, as if no handler were installed.

use crate::engine::STOP;
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use std::sync::atomic::AtomicBool;
use std::sync::Once;

static SEEN: AtomicBool = AtomicBool::new(false);

/// Installs the handlers (once per process).
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for sig in [SIGINT, SIGTERM] {
            // In order: a repeated signal takes the default action; the first sets STOP.
            let ok = flag::register_conditional_default(sig, &SEEN).is_ok()
                && flag::register_usize(sig, &STOP, sig as usize).is_ok()
                && flag::register(sig, &SEEN).is_ok();
            if !ok {
                eprintln!("warning: cannot handle signal {sig}: an interrupted run keeps only its last checkpoint");
            }
        }
    });
}
