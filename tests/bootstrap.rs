//! The batched bootstrap against a plain one written from its definition (draw the indices,
//! build the resample, sort it, take the statistic), and the coverage of its intervals on
//! distributions whose centre is known.

use rand::{Rng, SeedableRng};
use swarmplc::model::rng::{key_of, philox4x32_10};
use swarmplc::report::stats::{intervals, Job, Statistic, Stream, BOOTSTRAP_STREAM};

/// The resample b of x by the documented counters: draw d is word d mod 4 of Philox at
/// [id, b, d div 4, BOOTSTRAP_STREAM + kind], scaled to an index as (word · n) >> 32.
fn resample(x: &[f64], b: u32, key: [u32; 2], s: Stream) -> Vec<f64> {
    let n = x.len() as u64;
    (0..x.len())
        .map(|d| {
            let w = philox4x32_10([s.id, b, (d / 4) as u32, BOOTSTRAP_STREAM + s.kind], key)[d % 4];
            x[((w as u64 * n) >> 32) as usize]
        })
        .collect()
}

fn statistic(mut v: Vec<f64>, s: Statistic) -> f64 {
    v.sort_by(f64::total_cmp);
    let cut = match s {
        Statistic::Mean => 0,
        Statistic::Iqm => v.len() / 4,
    };
    let kept = &v[cut..v.len() - cut];
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// numpy's percentile with linear interpolation, on sorted values.
fn percentile(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    if lo + 1 < v.len() {
        v[lo] + (h - h.floor()) * (v[lo + 1] - v[lo])
    } else {
        v[lo]
    }
}

fn plain(x: &[f64], s: Statistic, resamples: u32, key: [u32; 2], stream: Stream) -> (f64, f64) {
    let mut values: Vec<f64> = (0..resamples).map(|b| statistic(resample(x, b, key, stream), s)).collect();
    values.sort_by(f64::total_cmp);
    (percentile(&values, 0.025), percentile(&values, 0.975))
}

fn normal(rng: &mut impl Rng) -> f64 {
    let (u, v): (f64, f64) = (rng.gen_range(f64::EPSILON..1.0), rng.gen());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn every_job_equals_the_plain_bootstrap_of_its_column() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let key = key_of(2015);
    let stream = Stream { kind: 8, id: 3 };
    // Lengths around the batch and chunk sizes, heavy tails, ties, a column with +inf.
    for n in [1, 2, 3, 5, 17, 64, 101, 400] {
        let heavy: Vec<f64> = (0..n).map(|_| normal(&mut rng).exp().powi(3)).collect();
        let ties: Vec<f64> = (0..n).map(|_| rng.gen_range(0..4) as f64).collect();
        let jobs = [
            Job { x: &heavy, statistic: Statistic::Mean },
            Job { x: &heavy, statistic: Statistic::Iqm },
            Job { x: &ties, statistic: Statistic::Mean },
            Job { x: &ties, statistic: Statistic::Iqm },
        ];
        for resamples in [1, 31, 33, 200] {
            let got = intervals(&jobs, resamples, key, stream);
            for (job, got) in jobs.iter().zip(&got) {
                let (lo, hi) = got.unwrap();
                let (plo, phi) = plain(job.x, job.statistic, resamples as u32, key, stream);
                assert!(
                    close(lo, plo) && close(hi, phi),
                    "n {n}, {resamples} resamples, {:?}: {lo} {hi} vs {plo} {phi}",
                    job.statistic
                );
            }
        }
    }
    // With +inf in the column, an IQM that cuts it is finite and equals the plain one; the
    // mean is +inf in the resamples that draw it, so its upper bound is not finite.
    let mut x: Vec<f64> = (0..40).map(|i| i as f64).collect();
    x[7] = f64::INFINITY;
    let got = intervals(
        &[Job { x: &x, statistic: Statistic::Iqm }, Job { x: &x, statistic: Statistic::Mean }],
        300,
        key,
        stream,
    );
    let (lo, hi) = got[0].unwrap();
    let (plo, phi) = plain(&x, Statistic::Iqm, 300, key, stream);
    assert!(close(lo, plo) && close(hi, phi));
    assert_eq!(got[1], None);
    // A NaN, or nothing: no interval; zero resamples: none.
    assert_eq!(intervals(&[Job { x: &[1.0, f64::NAN], statistic: Statistic::Mean }], 100, key, stream), [None]);
    assert_eq!(intervals(&[Job { x: &[], statistic: Statistic::Iqm }], 100, key, stream), [None]);
    assert_eq!(intervals(&[Job { x: &x, statistic: Statistic::Iqm }], 0, key, stream), [None]);
}

#[test]
fn many_means_of_one_index_set_each_equal_the_plain_bootstrap() {
    // Means are resampled several columns per pass (and the rest one by one): 14 columns make
    // two full passes and two single ones.
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let (key, stream) = (key_of(7), Stream { kind: 2, id: 9 });
    for n in [5, 101, 400] {
        let cols: Vec<Vec<f64>> =
            (0..14).map(|k| (0..n).map(|_| normal(&mut rng) * (k + 1) as f64 + k as f64).collect()).collect();
        let jobs: Vec<Job> = cols.iter().map(|x| Job { x, statistic: Statistic::Mean }).collect();
        for resamples in [33, 200] {
            for (job, got) in jobs.iter().zip(intervals(&jobs, resamples, key, stream)) {
                let (lo, hi) = got.unwrap();
                let (plo, phi) = plain(job.x, Statistic::Mean, resamples as u32, key, stream);
                assert!(close(lo, plo) && close(hi, phi), "n {n}, {resamples} resamples: {lo} {hi} vs {plo} {phi}");
            }
        }
    }
}

#[test]
fn intervals_cover_a_known_centre_about_95_percent_of_the_time() {
    // 400 samples of 200 draws: a normal (mean = IQM = 1) and an exponential (mean 1). The
    // percentile bootstrap runs a little below nominal at this size: 400 samples put a
    // coverage of 0.95 within 0.92..0.975 with probability > 0.99.
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let key = key_of(1);
    let (samples, n) = (400, 200);
    let mut covered = [0usize; 3];
    for k in 0..samples {
        let norm: Vec<f64> = (0..n).map(|_| 1.0 + normal(&mut rng)).collect();
        let expo: Vec<f64> = (0..n).map(|_| -rng.gen_range(f64::EPSILON..1.0f64).ln()).collect();
        let jobs = [
            Job { x: &norm, statistic: Statistic::Mean },
            Job { x: &norm, statistic: Statistic::Iqm },
            Job { x: &expo, statistic: Statistic::Mean },
        ];
        for (c, iv) in covered.iter_mut().zip(intervals(&jobs, 1000, key, Stream { kind: 0, id: k })) {
            let (lo, hi) = iv.unwrap();
            *c += usize::from(lo <= 1.0 && 1.0 <= hi);
        }
    }
    for (what, c) in ["normal mean", "normal IQM", "exponential mean"].iter().zip(covered) {
        let rate = c as f64 / samples as f64;
        assert!((0.92..=0.975).contains(&rate), "{what}: coverage {rate}");
    }
}

#[test]
fn intervals_are_refused_past_the_trials_the_counts_hold() {
    use swarmplc::report::ReportOptions;
    let with = ReportOptions { bootstrap: 2000, ..ReportOptions::default() };
    assert!(with.check_trials(2_147_483_647).is_ok());
    let err = with.check_trials(2_147_483_648).unwrap_err().to_string();
    assert!(err.contains("--bootstrap 2000") && err.contains("2147483648"), "{err}");
    let without = ReportOptions { bootstrap: 0, ..ReportOptions::default() };
    assert!(without.check_trials(1 << 32).is_ok());
}
