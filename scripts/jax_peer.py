#!/usr/bin/env python3
"""The JAX peer of `swarmplc bench`: the numpy peer's model (scripts/numpy_peer.py) as a JAX
user would write it, jit-compiled, the steps in lax.scan, every receiver and every trial at
once. The paper's swarm (n = 10, 210 steps, d_u = 1, a = k = 1, T = 0.1), each trial the ideal
twin plus one lossy run with eef at α = 0.2, relative frame, float32. Not bit-identical to
swarmplc (JAX's generator, not Philox), the same model: it prints the mean l_mean and its
standard error to check against a run (BENCHMARKS.md).

    python3 scripts/jax_peer.py --trials 4096 --repeat 3
"""
import argparse
import math
import time

import jax
import jax.numpy as jnp
import numpy as np

F = jnp.float32
N, STEPS, ALPHA, DT = 10, 210, 0.2, 0.1
GAIN = np.float32(-math.expm1(-1.0 * DT))  # 1 − e^(−aT), radial and tangential alike
APEX = np.float32(math.sqrt(0.75))
EPS = np.float32(1e-6)
BIG = np.float32(np.finfo(np.float32).max)


def norm(v):
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def update(rel):
    """Steps 3-5 of every robot i of every trial: rel (T, i, j, 2) beliefs relative to i."""
    eye = jnp.eye(N, dtype=bool)
    d = jnp.where(eye, BIG, norm(rel))
    n1 = jnp.argmin(d, axis=-1)
    r1 = jnp.take_along_axis(rel, n1[..., None, None], axis=2)[:, :, 0]
    per = d + norm(rel - r1[:, :, None, :])
    per = jnp.where(eye | (jnp.arange(N) == n1[..., None]), BIG, per)
    r2 = jnp.take_along_axis(rel, jnp.argmin(per, axis=-1)[..., None, None], axis=2)[:, :, 0]
    m = (r1 + r2) * F(0.5)
    t = r2 - r1
    tn = norm(t)[..., None]
    nu = jnp.stack([-t[..., 1], t[..., 0]], axis=-1) / tn
    nu = jnp.where((-(m * nu).sum(-1) < 0)[..., None], -nu, nu)
    target = m + APEX * nu
    c = (r1 + r2) * F(1.0 / 3.0)
    cn = norm(c)[..., None]
    u = jnp.where(cn == 0, nu, -c / cn)
    er = (target * u).sum(-1)[..., None] * u
    delta = GAIN * er + GAIN * (target - er)
    return jnp.where(tn == 0, F(0), delta)


def eef(h):
    """eef on histories h (..., 4), oldest first; linear out of its domain (|b2| < ε, |b1| < ε
    or q outside (0, 1)), hold if not finite."""
    x0, x1, x2, x3 = h[..., 0], h[..., 1], h[..., 2], h[..., 3]
    lin = x3 + x3 - x2
    b2 = x0 - x1 - x1 + x2
    b1 = x1 - x2 - x2 + x3
    q = b1 / b2
    fits = (jnp.abs(b2) >= EPS) & (jnp.abs(b1) >= EPS) & (q > 0) & (q < 1)
    pred = jnp.where(fits, lin + b1 * q, lin)
    return jnp.where(jnp.isfinite(pred), pred, x3)


def relative(p):
    return p[:, None, :, :] - p[:, :, None, :]  # (T, i, j, 2): p_j − p_i


@jax.jit
def trial_batch(key):
    """Each trial's l_mean, the ideal twin and the lossy run stepped side by side."""
    k0, k1 = jax.random.split(key)
    trials = TRIALS
    pos0 = jax.random.uniform(k0, (trials, N, 2), dtype=F) * F(2.0 * math.sqrt(N))
    hist = jnp.zeros((trials, N, N, 2, 4), dtype=F)

    def step(carry, s):
        ideal, pos, hist, l_sum = carry
        ideal = ideal + update(relative(ideal))
        lost = (jax.random.uniform(jax.random.fold_in(k1, s), (trials, N, N)) < ALPHA) & (s > 0)
        truth = relative(pos)
        # A link's memory has s samples at step s: eef needs 4, before that a loss holds.
        est = jnp.where(s >= 4, eef(hist), hist[..., 3])
        belief = jnp.where(lost[..., None], est, truth)
        hist = jnp.concatenate([hist[..., 1:], belief[..., None]], axis=-1)
        pos = pos + update(belief)
        return (ideal, pos, hist, l_sum + norm(pos - ideal).mean(axis=1)), None

    init = (pos0, pos0, hist, jnp.zeros(trials, dtype=F))
    (_, _, _, l_sum), _ = jax.lax.scan(step, init, jnp.arange(STEPS))
    return l_sum / STEPS


def main():
    global TRIALS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    TRIALS = a.trials
    key = jax.random.PRNGKey(1)
    trial_batch(key).block_until_ready()  # compile outside the timing
    best, l_means = math.inf, []
    for r in range(a.repeat):
        start = time.perf_counter()
        l = trial_batch(jax.random.fold_in(key, r + 1)).block_until_ready()
        best = min(best, time.perf_counter() - start)
        l_means.append(np.asarray(l))
    l_mean = np.concatenate(l_means)
    steps = 2 * N * STEPS * a.trials
    print(f"jax {jax.__version__} ({jax.devices()[0].platform}): {a.trials} trials, {steps:.4e} robot-steps, "
          f"best {best:.3f} s, {steps / best:.4e} robot-steps/s; mean l_mean {l_mean.mean():.5f} ± "
          f"{l_mean.std(ddof=1) / math.sqrt(len(l_mean)):.5f} (standard error, {len(l_mean)} trials)")


TRIALS = 4096

if __name__ == "__main__":
    main()
