//! Chunks in flight: the engine computes up to `ahead` chunks at once while the finished ones
//! go to the sink in trial order, one at a time, so `ahead` + 1 chunks of results are held at
//! most (`Engine::chunks_ahead` chooses). With two computing, the cores that finish a chunk's
//! last blocks start the next chunk's instead of waiting for the slowest one: a barrier at
//! every chunk left a core idle for 25–50 ms at each of the default experiment's chunk ends,
//! and cost `bench`, whose sink does nothing, 1.18× (BENCHMARKS.md, speed II's eighth round).

use crate::engine::gpu::GpuTiming;
use crate::engine::Engine;
use crate::model::outcome::TrialResult;
use crate::model::plan::Plan;
use crate::model::real::Precision;
use anyhow::Result;
use std::collections::BTreeMap;
use std::ops::Range;
use std::sync::Mutex;

/// Runs the chunks `ranges` of `plan` on `engine`, at most `ahead` at once, and hands each to
/// `sink` in order, while later chunks compute; returns each chunk's timing. The first error
/// in chunk order, the engine's or the sink's, is the run's: no chunk after it is sunk, and
/// none is started once any chunk has failed.
pub fn flow(
    engine: &Engine,
    plan: &Plan,
    precision: Precision,
    ranges: &[Range<u64>],
    ahead: usize,
    sink: impl FnMut(&[TrialResult]) -> Result<()> + Send,
) -> Result<Vec<GpuTiming>> {
    let flow =
        Flow { engine, plan, precision, ranges, ahead: ahead.max(1), sink: Mutex::new(sink), state: Mutex::default() };
    rayon::scope(|s| (0..flow.ahead.min(ranges.len())).for_each(|c| flow.spawn(s, c)));
    // Poisoned only by a panic, which the scope has raised again.
    let state = flow.state.into_inner().expect("no chunk panicked");
    state.failed.map_or(Ok(state.timings), Err)
}

struct Flow<'a, S> {
    engine: &'a Engine,
    plan: &'a Plan,
    precision: Precision,
    ranges: &'a [Range<u64>],
    ahead: usize,
    sink: Mutex<S>,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    /// Computed chunks (or their errors) not sunk yet, by number.
    done: BTreeMap<usize, Result<(Vec<TrialResult>, GpuTiming)>>,
    /// The chunk to sink next.
    next: usize,
    /// A worker is sinking; the others leave their chunks to it.
    sinking: bool,
    /// A chunk failed: start no more.
    stopped: bool,
    failed: Option<anyhow::Error>,
    timings: Vec<GpuTiming>,
}

impl<'a, S: FnMut(&[TrialResult]) -> Result<()> + Send> Flow<'a, S> {
    fn spawn<'s>(&'s self, s: &rayon::Scope<'s>, c: usize) {
        s.spawn(move |s| {
            let computed = self.engine.run_chunk(self.plan, self.precision, self.ranges[c].clone());
            let mut st = self.state.lock().expect("no chunk panicked");
            st.stopped |= computed.is_err();
            st.done.insert(c, computed);
            if !std::mem::replace(&mut st.sinking, true) {
                drop(st);
                self.sink_ready(s);
            }
        });
    }

    /// Sinks the computed chunks in order until the next one has not been computed, starting
    /// chunk c + `ahead` as chunk c is taken: no more than `ahead` compute while one is sunk.
    fn sink_ready<'s>(&'s self, s: &rayon::Scope<'s>) {
        loop {
            let chunk = {
                let mut st = self.state.lock().expect("no chunk panicked");
                let next = st.next;
                match st.done.remove(&next).filter(|_| st.failed.is_none()) {
                    Some(chunk) => {
                        st.next += 1;
                        if !st.stopped && next + self.ahead < self.ranges.len() {
                            self.spawn(s, next + self.ahead);
                        }
                        chunk
                    }
                    None => {
                        st.sinking = false;
                        return;
                    }
                }
            };
            let sunk = chunk.and_then(|(trials, timing)| {
                (self.sink.lock().expect("the sink did not panic"))(&trials)?;
                Ok(timing)
            });
            let mut st = self.state.lock().expect("no chunk panicked");
            match sunk {
                Ok(timing) => st.timings.push(timing),
                Err(e) => {
                    st.stopped = true;
                    st.failed = Some(e);
                }
            }
        }
    }
}
