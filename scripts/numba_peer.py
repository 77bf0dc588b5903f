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
by side in the innermost axis, so LLVM vectorises their branch-free selects (8 lanes of f32 per
AVX2 vector; `--remarks` prints LLVM's vectorisation remarks as the kernels compile).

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
U32, U64, I32 = np.uint32, np.uint64, np.int32
# Trials side by side in a block: a compile-time constant, so that every lane loop has a known
# trip count (`--block` sets it before the first call compiles).
B = 64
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
    # The overflow-free norm of MODEL.md §5: the plain root unless it overflowed. The kernels
    # take plain roots and call this only for a lane whose sum came out +inf, as swarmplc does.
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


# How the loops are written, so that LLVM vectorises them over the lanes b: the lane loop holds
# a robot's loop over the others (a constant trip count, unrolled), so a lane's state stays in
# registers; every operand is loaded before a select (a select on a value loaded in one branch,
# or a store of a select between a new value and the same element, compiles to masked loads
# and stores, slow on x86); and a loop touches few distinct arrays (each pair of arrays that
# one loop writes and reads costs a run-time overlap check, and past a handful LLVM does not
# vectorise).


@njit(inline="always", error_model="numpy")
def update(rel, me, move):
    """Steps 3-5 of robot `me` in every lane b, from the beliefs rel (3, N, B): x, y and root;
    the move into `move` (2, B)."""
    exact, me = True, I32(me)  # 32-bit lanes throughout: 8 per vector, not 4
    for b in range(B):
        best, at, r1x, r1y = BIG, me, ZERO, ZERO
        for j in range(N):
            jx, jy, v = rel[0, j, b], rel[1, j, b], rel[2, j, b]
            take = (I32(j) != me) & (v < best)
            best = v if take else best
            at = I32(j) if take else at
            r1x = jx if take else r1x
            r1y = jy if take else r1y
        best2, r2x, r2y = BIG, ZERO, ZERO
        for j in range(N):
            jx, jy, d = rel[0, j, b], rel[1, j, b], rel[2, j, b]
            ex, ey = jx - r1x, jy - r1y
            v = d + np.sqrt(ex * ex + ey * ey)
            take = (I32(j) != me) & (I32(j) != at) & (v < best2)
            best2 = v if take else best2
            r2x = jx if take else r2x
            r2y = jy if take else r2y
        # The paper configuration keeps every score far below 2⁶², where the scans on the
        # plain root are exact (swarmplc redoes them scaled otherwise): counted, refused below.
        exact &= (best < PLAIN_BELOW) & (best2 < PLAIN_BELOW)
        mx, my = (r1x + r2x) * HALF, (r1y + r2y) * HALF
        tx, ty = r2x - r1x, r2y - r1y
        tn = np.sqrt(tx * tx + ty * ty)
        nux, nuy = -ty / tn, tx / tn
        flip = -(mx * nux + my * nuy) < ZERO
        nux, nuy = (-nux if flip else nux), (-nuy if flip else nuy)
        gx, gy = mx + APEX * nux, my + APEX * nuy
        cx, cy = (r1x + r2x) * THIRD, (r1y + r2y) * THIRD
        cn = np.sqrt(cx * cx + cy * cy)
        ux, uy = (nux if cn == ZERO else -cx / cn), (nuy if cn == ZERO else -cy / cn)
        el = gx * ux + gy * uy
        erx, ery = el * ux, el * uy
        etx, ety = gx - erx, gy - ery
        moves = not tn == ZERO
        move[0, b] = GR * erx + GR * etx if moves else ZERO
        move[1, b] = GR * ery + GR * ety if moves else ZERO
    if not exact:
        raise ValueError("a score reached 2^62: this peer has no scaled scans")


@njit(inline="always", error_model="numpy")
def moved(pos, i, move, out):
    for b in range(B):
        out[0, i, b], out[1, i, b] = pos[0, i, b] + move[0, b], pos[1, i, b] + move[1, b]


@njit(inline="always", error_model="numpy")
def l_alpha(pos, ideal, out):
    # The plain roots; a lane where one overflowed (the sum is +inf) is summed again with
    # vnorm, in the same order, as swarmplc does.
    over = False
    for b in range(B):
        total = ZERO
        for j in range(N):
            ex, ey = pos[0, j, b] - ideal[0, j, b], pos[1, j, b] - ideal[1, j, b]
            total = total + np.sqrt(ex * ex + ey * ey)
        out[b] = total
        over |= total == INF
    if over:
        for b in range(B):
            if out[b] == INF:
                total = ZERO
                for j in range(N):
                    total = total + vnorm(pos[0, j, b] - ideal[0, j, b], pos[1, j, b] - ideal[1, j, b])
                out[b] = total
    for b in range(B):
        out[b] = out[b] / F(N)


@njit(inline="always", error_model="numpy")
def form_err(pos, out):
    for b in range(B):
        out[b] = ZERO
    for i in range(N):
        for b in range(B):
            a, c = BIG, BIG
            xi, yi = pos[0, i, b], pos[1, i, b]
            for j in range(N):
                ex, ey = pos[0, j, b] - xi, pos[1, j, b] - yi
                d2 = ex * ex + ey * ey
                below = (j != i) & (d2 < a)
                c = a if below else (d2 if (j != i) & (d2 < c) else c)
                a = d2 if below else a
            out[b] = out[b] + (abs(np.sqrt(a) - ONE) + abs(np.sqrt(c) - ONE)) * HALF
    for b in range(B):
        out[b] = out[b] / F(N)


@njit(inline="always", error_model="numpy")
def loss_words(lane_trial, s, i, k0, k1, words):
    """Receiver i's loss words at step s, four senders per Philox call."""
    for g in range(words.shape[0] // 4):
        for b in range(B):
            w0, w1, w2, w3 = philox(lane_trial[b], U32(s), U32(i), U32(g), k0, k1)
            words[4 * g, b], words[4 * g + 1, b], words[4 * g + 2, b], words[4 * g + 3, b] = w0, w1, w2, w3


@njit(inline="always", error_model="numpy")
def packets(pos, i, j, words, s, link, lost_total):
    """What robot i saw of robot j (link[0, j], link[1, j]) and whether it was lost (link[2, j])."""
    for b in range(B):
        lost = (s > 0) & ((words[j, b] >> U32(8)) < THRESHOLD)
        link[0, j, b], link[1, j, b] = pos[0, j, b] - pos[0, i, b], pos[1, j, b] - pos[1, i, b]
        link[2, j, b] = ONE if lost else ZERO
        lost_total[b] += I32(lost)


@njit(inline="always", error_model="numpy")
def conceal(h, link, j, late, rel, robot_err):
    """Link j's memory h (2, 4, B) takes the step's packets: the beliefs (eef from four
    samples, else the last value, where lost) into rel, the estimates' errors (plain roots:
    see `robot_errors`) into robot_err."""
    for b in range(B):
        sx, sy, lost = link[0, j, b], link[1, j, b], link[2, j, b] != ZERO
        x0, x1, x2, x3 = h[0, 0, b], h[0, 1, b], h[0, 2, b], h[0, 3, b]
        y0, y1, y2, y3 = h[1, 0, b], h[1, 1, b], h[1, 2, b], h[1, 3, b]
        est_x, est_y = eef(x0, x1, x2, x3), eef(y0, y1, y2, y3)
        bx = (est_x if late else x3) if lost else sx
        by = (est_y if late else y3) if lost else sy
        h[0, 0, b], h[0, 1, b], h[0, 2, b], h[0, 3, b] = x1, x2, x3, bx
        h[1, 0, b], h[1, 1, b], h[1, 2, b], h[1, 3, b] = y1, y2, y3, by
        rel[0, j, b], rel[1, j, b], rel[2, j, b] = bx, by, np.sqrt(bx * bx + by * by)
        ex, ey = bx - sx, by - sy
        robot_err[b] = robot_err[b] + (np.sqrt(ex * ex + ey * ey) if lost else ZERO)


@njit(inline="always", error_model="numpy")
def robot_errors(i, link, rel, robot_err):
    """Where a root of robot i's errors overflowed (its sum is +inf), the sum again with vnorm."""
    over = False
    for b in range(B):
        over |= robot_err[b] == INF
    if over:
        for b in range(B):
            if robot_err[b] == INF:
                total = ZERO
                for j in range(N):
                    if j != i:
                        e = vnorm(rel[0, j, b] - link[0, j, b], rel[1, j, b] - link[1, j, b])
                        total = total + (e if link[2, j, b] != ZERO else ZERO)
                robot_err[b] = total


@njit(error_model="numpy")
def block(first, trials, k0, k1, out):
    lane_trial = np.array([min(first + b, trials - 1) for b in range(B)], dtype=np.uint32)
    ideal = np.zeros((2, N, B), dtype=F)
    for b in range(B):
        for i in range(N):
            for m in range(1000):
                w = philox(lane_trial[b], U32(0xFFFFFFFF), U32(i), U32(0x01000000 + m), k0, k1)
                x, y = SIDE * uniform24(w[0]), SIDE * uniform24(w[1])
                clear = True
                for q in range(i):
                    ex, ey = x - ideal[0, q, b], y - ideal[1, q, b]
                    if not ex * ex + ey * ey >= MIN_SEP_SQ:
                        clear = False
                if clear:
                    ideal[0, i, b], ideal[1, i, b] = x, y
                    break
    pos = ideal.copy()
    hist = np.zeros((N, N, 2, 4, B), dtype=F)
    rel = np.zeros((3, N, B), dtype=F)
    move = np.zeros((2, B), dtype=F)
    link = np.zeros((3, N, B), dtype=F)
    next_ideal, next_pos = np.zeros((2, N, B), dtype=F), np.zeros((2, N, B), dtype=F)
    words = np.zeros((4 * ((N + 3) // 4), B), dtype=np.uint32)
    l_now, f_now = np.zeros(B, dtype=F), np.zeros(B, dtype=F)
    l_sum = np.zeros(B)
    err_sum = np.zeros(B)
    lost_total = np.zeros(B, dtype=np.int32)
    form = np.zeros((STEPS + 1, B))
    form_err(pos, f_now)
    form[0] = f_now
    err = np.zeros(B, dtype=F)
    robot_err = np.zeros(B, dtype=F)
    for s in range(STEPS):
        err[:] = ZERO
        late = s >= 4
        for i in range(N):
            # The ideal twin: every robot's truth, robot i included.
            for j in range(N):
                for b in range(B):
                    ex, ey = ideal[0, j, b] - ideal[0, i, b], ideal[1, j, b] - ideal[1, i, b]
                    rel[0, j, b], rel[1, j, b], rel[2, j, b] = ex, ey, np.sqrt(ex * ex + ey * ey)
            update(rel, i, move)
            moved(ideal, i, move, next_ideal)
            # The lossy run: packets j → i, concealed where lost (no draws at step 0).
            if s > 0:
                loss_words(lane_trial, s, i, k0, k1, words)
            robot_err[:] = ZERO
            for j in range(N):
                if j == i:
                    continue
                packets(pos, i, j, words, s, link, lost_total)
                # Step 0 needs no case of its own: nothing is lost, and the zeroed history
                # shifted takes the first sample as a start would.
                h = hist[i, j]
                if late:  # a constant in each copy, so that it leaves the lane loop
                    conceal(h, link, j, True, rel, robot_err)
                else:
                    conceal(h, link, j, False, rel, robot_err)
            robot_errors(i, link, rel, robot_err)
            for b in range(B):
                err[b] = err[b] + robot_err[b]
            update(rel, i, move)
            moved(pos, i, move, next_pos)
        ideal, next_ideal = next_ideal, ideal
        pos, next_pos = next_pos, pos
        l_alpha(pos, ideal, l_now)
        form_err(pos, f_now)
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
        out[t, 5] = lost_total[b] / ((STEPS - 1) * N * (N - 1))  # no draws at step 0


@njit(parallel=True, error_model="numpy")
def run(trials, k0, k1, out):
    for k in prange((trials + B - 1) // B):
        block(k * B, trials, k0, k1, out)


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
    ap.add_argument("--remarks", action="store_true", help="print LLVM's loop-vectorize remarks")
    a = ap.parse_args()
    if a.remarks:
        import llvmlite.binding as llvm

        for kind in ("", "-missed", "-analysis"):
            llvm.set_option("", f"--pass-remarks{kind}=loop-vectorize")
    global B
    B = a.block  # before the first call compiles the kernels
    if a.threads:
        numba.set_num_threads(a.threads)
    out = np.zeros((a.trials, len(COLUMNS)))
    k0, k1 = U32(SEED & 0xFFFFFFFF), U32(SEED >> 32)
    run(min(a.trials, B), k0, k1, out[:B])  # compile outside the timing
    best = math.inf
    for _ in range(a.repeat):
        start = time.perf_counter()
        run(a.trials, k0, k1, out)
        best = min(best, time.perf_counter() - start)
    steps = 2 * N * STEPS * a.trials
    print(f"numba {numba.__version__}: {a.trials} trials, blocks of {B}, {numba.get_num_threads()} threads, "
          f"{steps:.4e} robot-steps, best {best:.3f} s, {steps / best:.4e} robot-steps/s; "
          f"mean l_mean {out[:, 0].mean():.5f}")
    if a.check:
        check(out, a.check)


if __name__ == "__main__":
    main()
