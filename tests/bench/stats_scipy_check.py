#!/usr/bin/python3
"""Reference values for tests/bench/stats_test.cpp from Debian's python3-scipy.

usage: stats_scipy_check.py CASES.json OUT.json

CASES.json is a list of {"name", "kind", ...}; OUT.json maps each name to scipy's numbers:
  tost             a, b, margin -> one-sided ttest_1samp of ln(b/a) against the margin bounds
                   (alternative 'greater' at ln(1/(1+m)), 'less' at ln(1+m)) and the 90% t CI
  wilcoxon_exact   d            -> scipy.stats.wilcoxon(d, method='exact') (no ties, no zeros)
  wilcoxon_approx  d, correction -> scipy.stats.wilcoxon(d, method='approx', correction=...)
                   with the default zero_method 'wilcox'
  wilcoxon_perm    d            -> exact sign-flip permutation test of W+ over the nonzero d
                   (scipy.stats.permutation_test), the exact null with ties that scipy's own
                   wilcoxon does not offer
Exits 77 when numpy or scipy cannot be imported, so the test can skip with the reason.
"""
import json
import math
import sys
import warnings

try:
    import numpy as np
    import scipy
    from scipy import stats
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"scipy unavailable: {error}", file=sys.stderr)
    sys.exit(77)


def w_plus(x, axis):
    ranks = stats.rankdata(np.abs(x), axis=axis)
    return np.sum(ranks * (x > 0), axis=axis)


def run(case):
    kind = case["kind"]
    if kind == "tost":
        a = np.asarray(case["a"], dtype=float)
        b = np.asarray(case["b"], dtype=float)
        m = case["margin"]
        d = np.log(b / a)
        lower = math.log(1.0 / (1.0 + m))
        upper = math.log1p(m)
        lo = stats.ttest_1samp(d, lower, alternative="greater")
        up = stats.ttest_1samp(d, upper, alternative="less")
        ci = stats.t.interval(0.90, len(d) - 1, loc=np.mean(d), scale=stats.sem(d))
        return {
            "p_lower": float(lo.pvalue),
            "p_upper": float(up.pvalue),
            "t_lower": float(lo.statistic),
            "t_upper": float(up.statistic),
            "ci_lo_log": float(ci[0]),
            "ci_hi_log": float(ci[1]),
        }
    d = np.asarray(case["d"], dtype=float)
    if kind == "wilcoxon_exact":
        r = stats.wilcoxon(d, method="exact")
        return {"statistic": float(r.statistic), "p": float(r.pvalue)}
    if kind == "wilcoxon_approx":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = stats.wilcoxon(d, method="approx", correction=bool(case["correction"]))
        return {"statistic": float(r.statistic), "p": float(r.pvalue), "z": float(r.zstatistic)}
    if kind == "wilcoxon_perm":
        nz = d[d != 0]
        r = stats.permutation_test((nz,), w_plus, permutation_type="samples", vectorized=True,
                                   n_resamples=np.inf, alternative="two-sided")
        return {"w_plus": float(r.statistic), "p": float(r.pvalue)}
    raise ValueError(f"unknown case kind {kind!r}")


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)
    out = {"scipy_version": scipy.__version__, "results": {c["name"]: run(c) for c in cases}}
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        json.dump(out, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
