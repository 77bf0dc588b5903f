//! Progress of a run on stderr, per trial: a bar on a terminal; elsewhere (a Slurm log, a
//! pipe) a plain line every few seconds. Both read `engine::TRIALS_DONE` from a watcher thread,
//! so the engines only count.

use crate::engine::TRIALS_DONE;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Seconds between plain lines.
const PLAIN_EVERY: Duration = Duration::from_secs(5);

/// A rate to three significant digits: "312 trials/s", "4.57 trials/s", "1.23e4 trials/s".
pub fn rate_words(per_s: f64) -> String {
    let r = if !per_s.is_finite() || per_s <= 0.0 {
        "0".to_string()
    } else if per_s >= 1e4 {
        format!("{per_s:.2e}")
    } else if per_s >= 100.0 {
        format!("{per_s:.0}")
    } else if per_s >= 10.0 {
        format!("{per_s:.1}")
    } else {
        format!("{per_s:.2}")
    };
    format!("{r} trials/s")
}

/// "1h 02m", "3m 05s", "12s".
pub fn duration_words(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m {s:02}s"),
        (h, m, _) => format!("{h}h {m:02}m"),
    }
}

/// What the watcher shows: trials `done` of `total`, `before` of them done by an earlier
/// (resumed) run, over `elapsed`.
fn line(done: u64, before: u64, total: u64, elapsed: Duration) -> String {
    let (rate, eta) = rate_and_eta(done, before, total, elapsed);
    let pct = 100.0 * done as f64 / total.max(1) as f64;
    format!("{done}/{total} trials ({pct:.0} %), {}, ETA {eta}", rate_words(rate))
}

/// This run's own rate (the `before` trials of an earlier run are not its work: counting
/// them would make a resumed run look fast, then slow) and the time left at it.
fn rate_and_eta(done: u64, before: u64, total: u64, elapsed: Duration) -> (f64, String) {
    let rate = done.saturating_sub(before) as f64 / elapsed.as_secs_f64().max(1e-9);
    let left = total.saturating_sub(done) as f64;
    let eta = if rate > 0.0 { duration_words(Duration::from_secs_f64(left / rate)) } else { "?".into() };
    (rate, eta)
}

/// One stage of the statistics and figures, on stderr: what runs after the progress bar.
pub fn say(stage: &str) {
    eprintln!("report: {stage}");
}

/// Runs `body` while stderr shows how many of `total` trials are done (`before` of them at the
/// start); nothing when `quiet`.
pub fn watch<T>(quiet: bool, total: u64, before: u64, body: impl FnOnce() -> T) -> T {
    if quiet {
        return body();
    }
    let base = TRIALS_DONE.load(Ordering::Relaxed);
    let done = || (before + TRIALS_DONE.load(Ordering::Relaxed) - base).min(total);
    let finished = AtomicBool::new(false);
    let start = Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| {
            if std::io::stderr().is_terminal() {
                let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
                let style =
                    ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} trials  {rate}  ETA {left}")
                        .expect("a valid template")
                        .with_key("rate", move |st: &ProgressState, w: &mut dyn std::fmt::Write| {
                            let _ = w.write_str(&rate_words(rate_and_eta(st.pos(), before, total, st.elapsed()).0));
                        })
                        // Not indicatif's {eta}: its rate counts the resumed run's jump to `before`.
                        .with_key("left", move |st: &ProgressState, w: &mut dyn std::fmt::Write| {
                            let _ = w.write_str(&rate_and_eta(st.pos(), before, total, st.elapsed()).1);
                        })
                        .progress_chars("=> ");
                bar.set_style(style);
                while !finished.load(Ordering::Relaxed) {
                    bar.set_position(done());
                    std::thread::sleep(Duration::from_millis(100));
                }
                bar.finish_and_clear();
            } else {
                let mut next = start + PLAIN_EVERY;
                while !finished.load(Ordering::Relaxed) {
                    if Instant::now() >= next {
                        eprintln!("progress: {}", line(done(), before, total, start.elapsed()));
                        next += PLAIN_EVERY;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        });
        // Set when `body` returns or unwinds: a panic must not leave the watcher (and the
        // scope that joins it) waiting forever.
        struct Finish<'a>(&'a AtomicBool);
        impl Drop for Finish<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Relaxed);
            }
        }
        let _finish = Finish(&finished);
        body()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_durations_read_plainly() {
        assert_eq!(rate_words(165.7604), "166 trials/s");
        assert_eq!(rate_words(4.5678), "4.57 trials/s");
        assert_eq!(rate_words(12345.0), "1.23e4 trials/s");
        assert_eq!(duration_words(Duration::from_secs(185)), "3m 05s");
        assert_eq!(duration_words(Duration::from_secs(3720)), "1h 02m");
        assert_eq!(line(150, 50, 200, Duration::from_secs(10)), "150/200 trials (75 %), 10.0 trials/s, ETA 5s");
        // Resumed at 1096 of 2000, 52 trials/s of this run's own: 17 s left, not the 9 s that
        // counting the earlier run's trials as this run's would give.
        assert_eq!(rate_and_eta(1096 + 52 * 2, 1096, 2000, Duration::from_secs(2)).1, "15s");
        assert_eq!(rate_and_eta(1096, 1096, 2000, Duration::from_secs(1)).1, "?");
    }
}
