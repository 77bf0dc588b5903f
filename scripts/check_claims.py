"""Checks every verdict of a result's claims.csv against scipy's signed-rank test, recomputed
from its trials.csv: the p, the direction (W+ against W-) and the verdict. For a result
without a sweep. Usage: python3 scripts/check_claims.py results/default [S]
(S, the steps of the run, 210 by default: a trial that never converged counts as 2S + 1.)"""
import csv
import sys

from scipy import stats

folder = sys.argv[1]
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 210
trials = {}
for r in csv.DictReader(open(f"{folder}/trials.csv")):
    trials.setdefault((r["alpha"], r["scheme"]), []).append(r)


def side(name, alpha):
    """("ee", "0.2") from "ee" at the row's alpha, or from "ee at alpha 0.2"."""
    scheme, _, at = name.partition(" at alpha ")
    return (at or alpha, scheme)


bad = 0
for c in csv.DictReader(open(f"{folder}/claims.csv")):
    if c["metric"] == "cost":
        continue

    def value(r):
        if c["metric"] == "l_mean":
            return float(r["l_mean"])
        return float(r["converge_step"]) if r["converge_step"] else 2 * steps + 1

    a = [value(r) for r in trials[side(c["a"], c["alpha"])]]
    b = [value(r) for r in trials[side(c["b"], c["alpha"])]]
    d = [x - y for x, y in zip(a, b)]
    w = dict(zero_method="wilcox", correction=False, method="approx")
    w_plus = stats.wilcoxon(d, alternative="greater", **w).statistic
    nonzero = sum(1 for x in d if x != 0)
    w_minus = nonzero * (nonzero + 1) / 2 - w_plus
    p = stats.wilcoxon(d, **w).pvalue
    significant = float(c["holm_p"]) < 0.05
    want = (
        "supported" if significant and w_plus < w_minus
        else "contradicted" if significant and w_plus > w_minus
        else "no significant difference"
    )
    ok = c["verdict"] == want and (p < 1e-290 or abs(p - float(c["p"])) <= 1e-9 * p)
    bad += not ok
    r = (w_plus - w_minus) / (w_plus + w_minus)
    print(f"{'ok ' if ok else 'BAD'} {c['claim'][:66]:66s} {c['a'][:20]:20s} r = {r:+.3f} {c['verdict']}")
print("rows that disagree with their own test:", bad)
sys.exit(1 if bad else 0)
