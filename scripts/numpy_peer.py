#!/usr/bin/env python3
"""The batched numpy peer of `swarmplc bench`: the same work, written as a careful numpy user
would, vectorised over trials and senders, so BENCHMARKS.md can say what the Rust engines gain
over it. Not bit-identical to swarmplc (numpy's generator, not Philox; f32 throughout), but
the same model: the paper's swarm (n = 10, 210 steps, d_u = 1, a = k = 1, T = 0.1), each
trial the ideal twin plus one lossy run with eef at α = 0.2, relative frame. It prints the
mean l_mean (the mean of l_α(1..S)) with its standard error, to check against
`swarmplc run` of the same cell (BENCHMARKS.md).

    python3 scripts/numpy_peer.py --trials 4096 --repeat 3
"""
import argparse
import time

import numpy as np

F = np.float32
N, STEPS, ALPHA, DT = 10, 210, 0.2, 0.1
GAIN = F(-np.expm1(-1.0 * DT))  # 1 − e^(−aT), radial and tangential alike
APEX = F(np.sqrt(0.75))
EPS = F(1e-6)
BIG = F(np.finfo(np.float32).max)


def norm(v):
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def update(rel, i):
    """Steps 3-5 for robot i of every trial: rel (B, n, 2) beliefs relative to robot i."""
    d = norm(rel)
    d[:, i] = BIG
    b = np.arange(rel.shape[0])
    n1 = np.argmin(d, axis=1)
    r1 = rel[b, n1]
    per = d + norm(rel - r1[:, None, :])
    per[b, n1] = BIG
    per[:, i] = BIG
    r2 = rel[b, np.argmin(per, axis=1)]
    m = (r1 + r2) * F(0.5)
    t = r2 - r1
    tn = norm(t)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = np.stack([-t[:, 1], t[:, 0]], axis=1) / tn
        nu = np.where((-(m * nu).sum(1) < 0)[:, None], -nu, nu)
        target = m + APEX * nu
        c = (r1 + r2) * F(1.0 / 3.0)
        cn = norm(c)[:, None]
        u = np.where(cn == 0, nu, -c / cn)
    er = (target * u).sum(1)[:, None] * u
    delta = GAIN * er + GAIN * (target - er)
    return np.where(tn == 0, F(0), delta)


def eef(h):
    """eef on histories h (..., 4), oldest first; linear out of its domain (|b2| < ε, |b1| < ε
    or q outside (0, 1): MODEL.md §3 with its erratum), hold if not finite."""
    x0, x1, x2, x3 = h[..., 0], h[..., 1], h[..., 2], h[..., 3]
    lin = x3 + x3 - x2
    b2 = x0 - x1 - x1 + x2
    b1 = x1 - x2 - x2 + x3
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = b1 / b2
        fits = (np.abs(b2) >= EPS) & (np.abs(b1) >= EPS) & (q > 0) & (q < 1)
        pred = np.where(fits, lin + b1 * q, lin)
    return np.where(np.isfinite(pred), pred, x3)


def trial_batch(trials, rng):
    """Each trial's l_mean: the ideal twin and the lossy run stepped side by side."""
    pos0 = (rng.random((trials, N, 2), dtype=F) * F(2.0 * np.sqrt(N))).astype(F)
    ideal, pos = pos0.copy(), pos0.copy()
    # Link (i, j) keeps the last 4 values of r_ij per coordinate, oldest first; after step s
    # it holds s + 1 of them (MODEL.md §2): eef needs 4, so it runs from step 4, and a loss
    # before then holds the last value.
    hist = np.zeros((trials, N, N, 2, 4), dtype=F)
    l_sum = np.zeros(trials)
    for s in range(STEPS):
        nxt_ideal, nxt = ideal.copy(), pos.copy()
        lost = rng.random((trials, N, N), dtype=F) < F(ALPHA) if s > 0 else np.zeros((trials, N, N), bool)
        for i in range(N):
            nxt_ideal[:, i] += update(ideal - ideal[:, i : i + 1], i)
            truth = pos - pos[:, i : i + 1]
            h = hist[:, i]
            est = eef(h) if s >= 4 else h[..., 3]
            belief = np.where(lost[:, i, :, None], est, truth)
            hist[:, i] = np.concatenate([h[..., 1:], belief[..., None]], axis=-1)
            nxt[:, i] += update(belief, i)
        ideal, pos = nxt_ideal, nxt
        l_sum += norm(pos - ideal).mean(axis=1)  # l_α(s + 1)
    return l_sum / STEPS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(1)
    runs = [timed(a.trials, rng) for _ in range(a.repeat)]
    best = min(t for t, _ in runs)
    steps = 2 * N * STEPS * a.trials
    l_mean = np.concatenate([l for _, l in runs])
    print(f"numpy {np.__version__}: {a.trials} trials, {steps:.4e} robot-steps, best {best:.3f} s, "
          f"{steps / best:.4e} robot-steps/s; mean l_mean {l_mean.mean():.5f} ± {l_mean.std(ddof=1) / np.sqrt(len(l_mean)):.5f} "
          f"(standard error, {len(l_mean)} trials)")


def timed(trials, rng):
    start = time.perf_counter()
    l_mean = trial_batch(trials, rng)
    return time.perf_counter() - start, l_mean


if __name__ == "__main__":
    main()
