#!/usr/bin/env python3
"""The numba peer of `swarmplc bench`: the same work as a careful numba user would write it, so
BENCHMARKS.md can say where the SIMD engine stands against compiled Python. The paper's swarm
(n = 10, 210 steps, d_u = 1, a = k = 1, T = 0.1), each trial the ideal twin plus one lossy run
with eef at α = 0.2, relative frame; float32, no fastmath, Philox4x32-10 of MODEL.md §4 and the
operations of swarmplc's engines in their order, so that its per-trial columns are swarmplc's
bytes: `--check DIR` compares them with the trials.csv of

    swarmplc run --backend cpu --set trials=N --set seed=1 --set 'schemes=["eef"]' \\
        --set 'channel.alpha=[0.2]' --bootstrap 0 --out DIR

Blocks of `--block` trials (64 unless told) run in parallel (prange), the trials of a block side
by side in the innermost axis, so LLVM vectorises their branch-free selects.

    python3 scripts/numba_peer.py --trials 4096 --repeat 3
"""
import argparse
import csv
import math
import time

import numba
import numpy as np
from numba import njit, prange

F = np.float32
U32, U64 = np.uint32, np.uint64
N, STEPS, ALPHA, SEED = 10, 210, 0.2, 1
THRESHOLD = U32(round(ALPHA * 16_777_216.0))
GR = F(-math.expm1(-1.0 * 0.1))  # 1 − e^(−aT), radial and tangential alike
APEX = F(math.sqrt(0.75))
EPS = F(1e-6)
SIDE = F(2.0 * math.sqrt(N))
MIN_SEP_SQ = F(0.1 * 0.1)
HALF, THIRD, ZERO, ONE = F(0.5), F(1.0 / 3.0), F(0.0), F(1.0)
BIG = F(np.finfo(np.float32).max)
INF = F(np.inf)
DOWN, UP = F(2.0**-70), F(2.0**70)
PLAIN_BELOW = F(4.611686018427388e18)
M0, M1, W0, W1 = U64(0xD2511F53), U64(0xCD9E8D57), U32(0x9E3779B9), U32(0xBB67AE85)
MASK32 = U64(0xFFFFFFFF)


@njit(inline="always", error_model="numpy")
def philox(c0, c1, c2, c3, k0, k1):
    for r in range(10):
        if r > 0:
            k0 = U32(k0 + W0)
            k1 = U32(k1 + W1)
        p0 = M0 * U64(c0)
        p1 = M1 * U64(c2)
        c0, c1, c2, c3 = (U32(U32(p1 >> U64(32)) ^ c1 ^ k0), U32(p1 & MASK32),
                          U32(U32(p0 >> U64(32)) ^ c3 ^ k1), U32(p0 & MASK32))
    return c0, c1, c2, c3


@njit(inline="always", error_model="numpy")
def uniform24(w):
    return F(float(w >> U32(8)) * (1.0 / 16_777_216.0))


@njit(inline="always", error_model="numpy")
def vnorm(x, y):
    # Branch-free, so that a loop over trials vectorises: the scaled root is kept only where
    # the plain one overflowed.
    r = np.sqrt(x * x + y * y)
    xs, ys = x * DOWN, y * DOWN
    return np.sqrt(xs * xs + ys * ys) * UP if r == INF else r


@njit(inline="always", error_model="numpy")
def finite_or(x, hold):
    return x if np.isfinite(x) else hold


@njit(inline="always", error_model="numpy")
def eef(x0, x1, x2, x3):
    lin = finite_or(x3 + x3 - x2, x3)
    b2 = x0 - x1 - x1 + x2
    b1 = x1 - x2 - x2 + x3
    q = b1 / b2
    fits = (abs(b2) >= EPS) & (abs(b1) >= EPS) & (ZERO < q) & (q < ONE)
    return finite_or(lin + b1 * q, x3) if fits else lin


@njit(inline="always", error_model="numpy")
def update(rx, ry, rd, me, n, B, dx, dy, sc, at):
    """Steps 3-5 of robot `me` for every lane b: beliefs rx, ry (n, B), their roots rd; `sc`
    (6, B) and `at` are the scans' buffers."""
    best, r1x, r1y, best2, r2x, r2y = sc[0], sc[1], sc[2], sc[3], sc[4], sc[5]
    for b in range(B):
        best[b], best2[b], at[b], r1x[b], r1y[b], r2x[b], r2y[b] = BIG, BIG, me, ZERO, ZERO, ZERO, ZERO
    for j in range(n):
        if j == me:
            continue
        for b in range(B):
            v = rd[j, b]
            take = v < best[b]
            best[b] = v if take else best[b]
            at[b] = j if take else at[b]
            r1x[b] = rx[j, b] if take else r1x[b]
            r1y[b] = ry[j, b] if take else r1y[b]
    for j in range(n):
        if j == me:
            continue
        for b in range(B):
            ex, ey = rx[j, b] - r1x[b], ry[j, b] - r1y[b]
            v = rd[j, b] + np.sqrt(ex * ex + ey * ey)
            take = (j != at[b]) & (v < best2[b])
            best2[b] = v if take else best2[b]
            r2x[b] = rx[j, b] if take else r2x[b]
            r2y[b] = ry[j, b] if take else r2y[b]
    # The paper configuration keeps every score far below 2⁶², where the scans on the plain
    # root are exact (swarmplc redoes them scaled otherwise): refuse to go on.
    exact = True
    for b in range(B):
        exact &= (best[b] < PLAIN_BELOW) & (best2[b] < PLAIN_BELOW)
    if not exact:
        raise ValueError("a score reached 2^62: this peer has no scaled scans")
    for b in range(B):
        mx, my = (r1x[b] + r2x[b]) * HALF, (r1y[b] + r2y[b]) * HALF
        tx, ty = r2x[b] - r1x[b], r2y[b] - r1y[b]
        tn = np.sqrt(tx * tx + ty * ty)
        nux, nuy = -ty / tn, tx / tn
        flip = -(mx * nux + my * nuy) < ZERO
        nux, nuy = (-nux if flip else nux), (-nuy if flip else nuy)
        gx, gy = mx + APEX * nux, my + APEX * nuy
        cx, cy = (r1x[b] + r2x[b]) * THIRD, (r1y[b] + r2y[b]) * THIRD
        cn = np.sqrt(cx * cx + cy * cy)
        ux, uy = (nux, nuy) if cn == ZERO else (-cx / cn, -cy / cn)
        el = gx * ux + gy * uy
        erx, ery = el * ux, el * uy
        etx, ety = gx - erx, gy - ery
        moves = not tn == ZERO
        dx[b] = GR * erx + GR * etx if moves else ZERO
        dy[b] = GR * ery + GR * ety if moves else ZERO


@njit(inline="always", error_model="numpy")
def l_alpha(px, py, qx, qy, n, B, out):
    for b in range(B):
        total = ZERO
        for j in range(n):
            total = total + vnorm(px[j, b] - qx[j, b], py[j, b] - qy[j, b])
        out[b] = total / F(n)


@njit(inline="always", error_model="numpy")
def form_err(px, py, n, B, out):
    for b in range(B):
        total = ZERO
        for i in range(n):
            a, c = BIG, BIG
            for j in range(n):
                if j == i:
                    continue
                ex, ey = px[j, b] - px[i, b], py[j, b] - py[i, b]
                d2 = ex * ex + ey * ey
                below = d2 < a
                c = a if below else (d2 if d2 < c else c)
                a = d2 if below else a
            total = total + (abs(np.sqrt(a) - ONE) + abs(np.sqrt(c) - ONE)) * HALF
        out[b] = total / F(n)


@njit(error_model="numpy")
def block(first, trials, B, k0, k1, out):
    n = N
    lane_trial = np.array([min(first + b, trials - 1) for b in range(B)], dtype=np.uint32)
    ix = np.zeros((n, B), dtype=F)
    iy = np.zeros((n, B), dtype=F)
    for b in range(B):
        for i in range(n):
            for m in range(1000):
                w = philox(lane_trial[b], U32(0xFFFFFFFF), U32(i), U32(0x01000000 + m), k0, k1)
                x, y = SIDE * uniform24(w[0]), SIDE * uniform24(w[1])
                clear = True
                for q in range(i):
                    ex, ey = x - ix[q, b], y - iy[q, b]
                    if not ex * ex + ey * ey >= MIN_SEP_SQ:
                        clear = False
                if clear:
                    ix[i, b], iy[i, b] = x, y
                    break
    px, py = ix.copy(), iy.copy()
    hist = np.zeros((n, n, 2, 4, B), dtype=F)
    rx = np.zeros((n, B), dtype=F)
    ry = np.zeros((n, B), dtype=F)
    rd = np.zeros((n, B), dtype=F)
    dx = np.zeros(B, dtype=F)
    dy = np.zeros(B, dtype=F)
    sc = np.zeros((6, B), dtype=F)
    at = np.zeros(B, dtype=np.int64)
    nix, niy = np.zeros((n, B), dtype=F), np.zeros((n, B), dtype=F)
    npx, npy = np.zeros((n, B), dtype=F), np.zeros((n, B), dtype=F)
    words = np.zeros((4 * ((n + 3) // 4), B), dtype=np.uint32)
    l_now, f_now = np.zeros(B, dtype=F), np.zeros(B, dtype=F)
    l_sum = np.zeros(B)
    err_sum = np.zeros(B)
    lost_total = np.zeros(B, dtype=np.int64)
    form = np.zeros((STEPS + 1, B))
    form_err(px, py, n, B, f_now)
    form[0] = f_now
    err = np.zeros(B, dtype=F)
    robot_err = np.zeros(B, dtype=F)
    for s in range(STEPS):
        err[:] = ZERO
        for i in range(n):
            # The ideal twin: every robot's truth, robot i included.
            for j in range(n):
                for b in range(B):
                    ex, ey = ix[j, b] - ix[i, b], iy[j, b] - iy[i, b]
                    rx[j, b], ry[j, b], rd[j, b] = ex, ey, np.sqrt(ex * ex + ey * ey)
            update(rx, ry, rd, i, n, B, dx, dy, sc, at)
            for b in range(B):
                nix[i, b], niy[i, b] = ix[i, b] + dx[b], iy[i, b] + dy[b]
            # The lossy run: packets j → i, concealed where lost.
            if s > 0:
                for g in range(words.shape[0] // 4):
                    for b in range(B):
                        w = philox(lane_trial[b], U32(s), U32(i), U32(g), k0, k1)
                        for c in range(4):
                            words[4 * g + c, b] = w[c]
            robot_err[:] = ZERO
            for j in range(n):
                if j == i:
                    continue
                h = hist[i, j]
                for b in range(B):
                    lost = (s > 0) & ((words[j, b] >> U32(8)) < THRESHOLD)
                    for c in range(2):
                        seen = (px[j, b] - px[i, b]) if c == 0 else (py[j, b] - py[i, b])
                        if s == 0:
                            belief = seen
                            h[c, 0, b], h[c, 1, b], h[c, 2, b] = ZERO, ZERO, ZERO
                        else:
                            est = eef(h[c, 0, b], h[c, 1, b], h[c, 2, b], h[c, 3, b]) if s >= 4 else h[c, 3, b]
                            belief = est if lost else seen
                            h[c, 0, b], h[c, 1, b], h[c, 2, b] = h[c, 1, b], h[c, 2, b], h[c, 3, b]
                        h[c, 3, b] = belief
                    bx, by = h[0, 3, b], h[1, 3, b]
                    rx[j, b], ry[j, b], rd[j, b] = bx, by, np.sqrt(bx * bx + by * by)
                    e = vnorm(bx - (px[j, b] - px[i, b]), by - (py[j, b] - py[i, b]))
                    robot_err[b] = robot_err[b] + (e if lost else ZERO)
                    lost_total[b] += lost
            for b in range(B):
                err[b] = err[b] + robot_err[b]
            update(rx, ry, rd, i, n, B, dx, dy, sc, at)
            for b in range(B):
                npx[i, b], npy[i, b] = px[i, b] + dx[b], py[i, b] + dy[b]
        ix, nix = nix, ix
        iy, niy = niy, iy
        px, npx = npx, px
        py, npy = npy, py
        l_alpha(px, py, ix, iy, n, B, l_now)
        form_err(px, py, n, B, f_now)
        for b in range(B):
            l_sum[b] += float(l_now[b])
            err_sum[b] += float(err[b])
            form[s + 1, b] = float(f_now[b])
    for b in range(B):
        t = first + b
        if t >= trials:
            break
        tail = 0
        while tail <= STEPS and form[STEPS - tail, b] < 0.05:
            tail += 1
        out[t, 0] = l_sum[b] / STEPS
        out[t, 1] = float(l_now[b])
        out[t, 2] = err_sum[b] / lost_total[b] if lost_total[b] > 0 else np.nan
        out[t, 3] = form[STEPS, b]
        out[t, 4] = STEPS + 1 - tail if tail > 0 else -1
        out[t, 5] = lost_total[b] / ((STEPS - 1) * n * (n - 1))  # no draws at step 0


@njit(parallel=True, error_model="numpy")
def run(trials, B, k0, k1, out):
    for k in prange((trials + B - 1) // B):
        block(k * B, trials, B, k0, k1, out)


COLUMNS = ["l_mean", "l_final", "est_err_mean", "form_err_final", "converge_step", "lost_fraction"]


def check(out, folder):
    """Each column against swarmplc's trials.csv of the same trials: the bytes it prints."""
    rows = list(csv.DictReader(open(f"{folder}/trials.csv")))
    if len(rows) != len(out):
        raise SystemExit(f"{folder}/trials.csv has {len(rows)} trials, this run {len(out)}")
    for c, name in enumerate(COLUMNS):
        theirs = np.array([float(r[name]) if r[name] else np.nan for r in rows])
        mine = out[:, c] if name != "converge_step" else np.where(out[:, c] < 0, np.nan, out[:, c])
        same = (mine == theirs) | (np.isnan(mine) & np.isnan(theirs))
        worst = np.nanmax(np.abs(mine - theirs) / np.maximum(np.abs(theirs), 1e-300))
        print(f"{name}: {same.sum()} of {len(rows)} trials equal, largest relative difference {worst:.3g}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--block", type=int, default=64, help="trials side by side in a block")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--check", metavar="DIR", help="a swarmplc result folder of the same trials")
    a = ap.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    out = np.zeros((a.trials, len(COLUMNS)))
    k0, k1 = U32(SEED & 0xFFFFFFFF), U32(SEED >> 32)
    run(min(a.trials, a.block), a.block, k0, k1, out[: a.block])  # compile outside the timing
    best = math.inf
    for _ in range(a.repeat):
        start = time.perf_counter()
        run(a.trials, a.block, k0, k1, out)
        best = min(best, time.perf_counter() - start)
    steps = 2 * N * STEPS * a.trials
    print(f"numba {numba.__version__}: {a.trials} trials, blocks of {a.block}, {numba.get_num_threads()} threads, "
          f"{steps:.4e} robot-steps, best {best:.3f} s, {steps / best:.4e} robot-steps/s; "
          f"mean l_mean {out[:, 0].mean():.5f}")
    if a.check:
        check(out, a.check)


if __name__ == "__main__":
    main()
