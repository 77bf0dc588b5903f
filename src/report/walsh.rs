//! Order statistics of Walsh averages (v_i + v_j)/2, i ≤ j, of sorted values, without listing
//! the n(n + 1)/2 of them: row i of the averages is non-decreasing in j (the computed average
//! is monotone in each argument), so how many are at most t is one pass with a pointer, and a
//! selection narrows each row to a range of candidates (a Floyd–Rivest step: two pivots from a
//! sample of the candidates, bracketing the rank sought) until few enough are left to list.
//! Exact: the k-th smallest computed average, whatever pivots are drawn.

/// Candidate averages sampled per step.
const SAMPLE: usize = 256;
/// Sample ranks each side of the rank sought: the pivots bracket it but for about 2σ of the
/// sample's rank error at the median (√(256/4) = 8), far more in the tails.
const SPREAD: usize = 16;

fn average(v: &[f64], i: usize, j: usize) -> f64 {
    (v[i] + v[j]) / 2.0
}

/// The candidates: row i's averages of j in `lo[i]..hi[i]`, all larger than `below` others.
struct Candidates {
    lo: Vec<usize>,
    hi: Vec<usize>,
    below: u64,
}

impl Candidates {
    fn left(&self) -> u64 {
        self.lo.iter().zip(&self.hi).map(|(&l, &h)| (h - l) as u64).sum()
    }

    /// Each row's end among its candidates of the averages below t (`strict`) or at most t,
    /// and how many averages in all lie there.
    fn ends(&self, v: &[f64], t: f64, strict: bool) -> (Vec<usize>, u64) {
        let n = v.len();
        let mut ends = Vec::with_capacity(n);
        let mut count = self.below;
        // The end over all of row i (j ≥ i) does not grow with i: one pointer serves every row.
        let mut j = n;
        for i in 0..n {
            while j > i && (if strict { average(v, i, j - 1) >= t } else { average(v, i, j - 1) > t }) {
                j -= 1;
            }
            let end = j.max(i).clamp(self.lo[i], self.hi[i]);
            count += (end - self.lo[i]) as u64;
            ends.push(end);
        }
        (ends, count)
    }

    /// SAMPLE candidates spread evenly over them (row by row), sorted.
    fn sample(&self, v: &[f64], left: u64) -> Vec<f64> {
        let mut out = Vec::with_capacity(SAMPLE);
        let (mut row, mut before) = (0, 0u64);
        for m in 0..SAMPLE as u128 {
            let at = ((2 * m + 1) * left as u128 / (2 * SAMPLE as u128)) as u64;
            while before + (self.hi[row] - self.lo[row]) as u64 <= at {
                before += (self.hi[row] - self.lo[row]) as u64;
                row += 1;
            }
            out.push(average(v, row, self.lo[row] + (at - before) as usize));
        }
        out.sort_by(f64::total_cmp);
        out
    }

    /// Keeps the candidates on the k-th's side of [a, b] (a ≤ b, both candidates): below a,
    /// above b, or between; the k-th itself where it lies in [a, b] and a = b.
    fn narrow(&mut self, v: &[f64], k: u64, a: f64, b: f64) -> Option<f64> {
        let (below_a, under_a) = self.ends(v, a, true);
        if k <= under_a {
            self.hi = below_a;
            return None;
        }
        let (upto_b, through_b) = self.ends(v, b, false);
        if k > through_b {
            (self.lo, self.below) = (upto_b, through_b);
        } else if a == b {
            return Some(a);
        } else {
            (self.lo, self.hi, self.below) = (below_a, upto_b, under_a);
        }
        None
    }

    /// The averages listed, and the k-th smallest of all (k − below among them).
    fn select(&self, v: &[f64], k: u64) -> f64 {
        let mut listed: Vec<f64> =
            (0..v.len()).flat_map(|i| (self.lo[i]..self.hi[i]).map(move |j| average(v, i, j))).collect();
        let (_, x, _) = listed.select_nth_unstable_by((k - self.below - 1) as usize, f64::total_cmp);
        *x
    }
}

/// The k-th smallest (1-based) Walsh average of sorted, finite values `v` (1 ≤ k ≤ n(n + 1)/2);
/// a zero is returned as +0.
pub fn walsh_order_statistic(v: &[f64], k: u64) -> f64 {
    let n = v.len();
    let mut c = Candidates { lo: (0..n).collect(), hi: vec![n; n], below: 0 };
    let mut left = c.left();
    loop {
        if left <= (2 * n + SAMPLE) as u64 {
            return c.select(v, k) + 0.0;
        }
        let sample = c.sample(v, left);
        let at = ((k - c.below - 1) as u128 * SAMPLE as u128 / left as u128) as usize;
        let (a, b) = (sample[at.saturating_sub(SPREAD)], sample[(at + SPREAD).min(SAMPLE - 1)]);
        if let Some(x) = c.narrow(v, k, a, b) {
            return x + 0.0;
        }
        let mut now = c.left();
        if now == left {
            // a and b were the least and the largest candidates: split at the sample's median,
            // which leaves it out of the candidates or is the answer.
            let p = sample[SAMPLE / 2];
            if let Some(x) = c.narrow(v, k, p, p) {
                return x + 0.0;
            }
            now = c.left();
        }
        left = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every Walsh average listed and sorted.
    fn listed(v: &[f64]) -> Vec<f64> {
        let mut all: Vec<f64> = (0..v.len()).flat_map(|i| (i..v.len()).map(move |j| average(v, i, j))).collect();
        all.sort_by(f64::total_cmp);
        all
    }

    fn check(v: &mut [f64], ks: impl Iterator<Item = u64>) {
        v.sort_by(f64::total_cmp);
        let all = listed(v);
        for k in ks {
            let (got, want) = (walsh_order_statistic(v, k), all[k as usize - 1] + 0.0);
            assert_eq!(got.to_bits(), want.to_bits(), "k {k} of {} values", v.len());
        }
    }

    #[test]
    fn every_order_statistic_equals_the_listed_averages() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for n in [1, 2, 3, 7, 20, 41] {
            let total = (n * (n + 1) / 2) as u64;
            let mut v: Vec<f64> = (0..n).map(|_| rng.gen_range(-3.0..3.0)).collect();
            check(&mut v, 1..=total);
        }
        // Past the listing threshold: heavy tails, ties, zeros of both signs, one value, huge
        // and tiny magnitudes, both signs.
        let shapes: [fn(&mut rand::rngs::StdRng, usize) -> f64; 6] = [
            |r, _| r.gen_range(-1.0f64..1.0).powi(3) * 1e6,
            |r, _| r.gen_range(0..5) as f64 - 2.0,
            |r, _| if r.gen_bool(0.5) { 0.0 } else { -0.0 },
            |_, _| 0.25,
            |r, i| if i % 2 == 0 { r.gen_range(-1e300..1e300) } else { r.gen_range(-1e-300..1e-300) },
            |r, i| (i % 7) as f64 * r.gen_range(0.0..1e-9) + 1.0,
        ];
        for shape in shapes {
            for n in [60, 333] {
                let total = (n * (n + 1) / 2) as u64;
                let mut v: Vec<f64> = (0..n).map(|i| shape(&mut rng, i)).collect();
                let ks = [1, 2, total / 40, total / 2, total / 2 + 1, total - total / 40, total - 1, total];
                check(&mut v, ks.into_iter().chain((0..40).map(|_| rng.gen_range(1..=total))));
            }
        }
    }
}
