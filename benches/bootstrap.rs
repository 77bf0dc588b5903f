//! The bootstrap's kernels alone, on one thread: the resample draws, the IQM pass and the mean
//! tiles, per group of the α sweep's shape (1000 trials, 2000 resamples; 24 IQM jobs and 52
//! mean jobs, as `summary::group_stats` makes for 8 schemes). `cargo bench --bench bootstrap`;
//! run it with `RAYON_NUM_THREADS=1` so the figures are one core's. Each figure is the best of
//! 15 calls of `intervals`, each of which draws its index sets, so the IQM and mean figures
//! include one draw figure.

use std::time::Instant;
use swarmplc::report::bootstrap::{intervals, Job, Statistic, Stream};

const TRIALS: usize = 1000;
const RESAMPLES: usize = 2000;

fn main() {
    // Heavy-tailed columns (log-normal, as l_mean is), from a fixed xorshift64 stream.
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let columns: Vec<Vec<f64>> =
        (0..52).map(|_| (0..TRIALS).map(|_| (3.0 * (uniform() - 0.5)).exp()).collect()).collect();
    for (name, statistic, jobs) in
        [("draws only", Statistic::Mean, 1), ("24 IQMs", Statistic::Iqm, 24), ("52 means", Statistic::Mean, 52)]
    {
        let jobs: Vec<Job> = columns[..jobs].iter().map(|x| Job { x, statistic }).collect();
        let best = (0..15)
            .map(|_| {
                let t = Instant::now();
                let ci = intervals(&jobs, RESAMPLES, [1, 2], Stream { kind: 3, id: 4 });
                assert!(ci.iter().all(Option::is_some), "every interval is defined");
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        println!("{name:>10}: {:.2} ms per group", best * 1e3);
    }
}
