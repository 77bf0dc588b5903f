"""Checks every row of a result's claims.csv against the established libraries, recomputed from
its trials.csv and manifest.json: Pratt's signed-rank p with scipy, the Hodges-Lehmann estimate
and its interval by brute force over the Walsh averages, the paired t test and its interval with
scipy (the restricted mean time to convergence), McNemar with statsmodels, Holm with
statsmodels, and the verdict from significance and the margin. Also that a significant verdict's
interval leaves 0 out and a non-significant one's holds it.
Usage: python3 scripts/check_claims.py results/default"""
import csv
import json
import sys

import numpy as np
from scipy import stats
from statsmodels.stats.contingency_tables import mcnemar
from statsmodels.stats.multitest import multipletests

folder = sys.argv[1]
exp = json.load(open(f"{folder}/manifest.json"))["experiment"]
sweep = [a["key"].split(".", 1)[1] for a in exp.get("sweep", [])]
trials = {}
for r in csv.DictReader(open(f"{folder}/trials.csv")):
    trials.setdefault((tuple(r[k] for k in sweep), float(r["alpha"]), r["scheme"]), []).append(r)


def hl_interval(d, level):
    n = len(d)
    walsh = np.sort(np.add.outer(d, d)[np.triu_indices(n)] / 2)
    _, counts = np.unique(d, return_counts=True)
    sigma = np.sqrt((n * (n + 1) * (2 * n + 1) - np.sum(counts**3 - counts) / 2) / 24)
    c = int(np.ceil(n * (n + 1) / 4 - stats.norm.ppf(1 - level / 2) * sigma))
    ci = (walsh[c - 1], walsh[len(walsh) - c]) if c >= 1 else None
    return float(np.median(walsh)), ci


def values(point, side, alpha, metric):
    scheme, _, at = side.partition(" at alpha ")
    sw = tuple(exp["points"][point]["values"]) if sweep else ()
    key = next(k for k in trials if k[0] == tuple(str(v) for v in sw) or k[0] == tuple(f"{v}" for v in sw))
    rows = trials[(key[0], float(at) if at else alpha, scheme)]
    s = exp["points"][point]["swarm"]
    horizon = (s["steps"] + 1) * s["dt"]
    if metric == "l_mean":
        return np.array([float(r["l_mean"]) for r in rows])
    if metric == "converge_time":
        return np.array([float(r["converge_step"]) * s["dt"] if r["converge_step"] else horizon for r in rows])
    return np.array([1.0 if r["converge_step"] else 0.0 for r in rows])


bad, rows = 0, list(csv.DictReader(open(f"{folder}/claims.csv")))
families = {}
for c in rows:
    if c["metric"] == "cost":
        continue
    point, alpha, metric = int(c["point"]), float(c["alpha"]) if c["alpha"] else None, c["metric"]
    if metric == "l_mean_did":
        l = lambda s, a: values(point, s, a, "l_mean")
        d = (l(c["a"], 0.5) - l(c["a"], 0.2)) - (l(c["b"], 0.5) - l(c["b"], 0.2))
    else:
        d = values(point, c["a"], alpha, metric) - values(point, c["b"], alpha, metric)
    level = 1 - float(c["confidence"]) if c["confidence"] else 0.05
    if metric == "converge_time":
        t = stats.ttest_rel(d, np.zeros(len(d)))
        p, est = float(t.pvalue), float(np.mean(d))
        ci = tuple(t.confidence_interval(1 - level)) if np.std(d) > 0 else None
        better = est < 0
    elif metric == "converged":
        b, k = int(np.sum(d > 0)), int(np.sum(d < 0))
        p = float(mcnemar([[0, b], [k, 0]], exact=b + k < 25, correction=True).pvalue) if b + k else None
        est, ci, better = float(np.mean(d)), None, b > k
    else:
        w = stats.wilcoxon(d, zero_method="pratt", correction=False, method="approx") if np.any(d != 0) else None
        p = float(w.pvalue) if w else None
        est, ci = hl_interval(d, level)
        w_plus = stats.wilcoxon(d, zero_method="pratt", correction=False, method="approx", alternative="greater").statistic if w else 0
        ranks = stats.rankdata(np.abs(d))
        better = w is not None and w_plus < np.sum(ranks[d < 0])
    families.setdefault(c["family"], []).append((c, p))
    sig = c["holm_p"] != "" and float(c["holm_p"]) < 0.05
    m = float(c["margin"]) if c["margin"] else None
    equivalent = ci is not None and m is not None and ci[0] > -m and ci[1] < m
    want = ("negligible" if equivalent else "supported" if better else "contradicted") if sig else ("equivalent" if equivalent else "undecided")
    if "against every other scheme" in c["claim"]:
        want = {"supported": "closer", "contradicted": "farther"}.get(want, want)
    ok = c["verdict"] == want
    ok &= (p is None and c["p"] == "") or (p is not None and c["p"] != "" and (p < 1e-290 or abs(p - float(c["p"])) <= 1e-9 * p))
    ok &= abs(est - float(c["estimate"])) <= 1e-12 * max(1.0, abs(est))
    if ci is not None:
        ok &= abs(ci[0] - float(c["ci_low"])) <= 1e-9 * max(1e-12, abs(ci[0])) and abs(ci[1] - float(c["ci_high"])) <= 1e-9 * max(1e-12, abs(ci[1]))
        ok &= sig == (ci[0] > 0 or ci[1] < 0)
    bad += not ok
    print(f"{'ok ' if ok else 'BAD'} {c['claim'][:60]:60s} {metric:13s} {c['a'][:18]:18s} {c['b'][:6]:6s} {c['verdict']}")
# Holm within each family, by statsmodels.
for name, members in families.items():
    tested = [(c, p) for c, p in members if p is not None]
    if not tested:
        continue
    adjusted = multipletests([p for _, p in tested], method="holm")[1]
    for (c, _), h in zip(tested, adjusted):
        if abs(h - float(c["holm_p"])) > 1e-9 * max(h, 1e-300) and h > 1e-290:
            bad += 1
            print("BAD Holm", c["claim"], c["metric"], h, c["holm_p"])
print("rows that disagree with the libraries:", bad)
sys.exit(1 if bad else 0)
