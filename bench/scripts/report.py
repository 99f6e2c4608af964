#!/usr/bin/python3
"""Plots for `plumb study report`: reads DIR/ate_ratios.csv and DIR/runtime.csv (written by the
report) and writes DIR/ate_ratios.png (per-sequence ATE ratio of each layout against the
baseline, one panel per modifier) and DIR/runtime_shares.png (matching and filter algebra as
shares of per-scan core time). Run with Debian's /usr/bin/python3 (python3-matplotlib).

Exit codes: 0 written (or nothing to plot), 2 usage, 3 matplotlib missing.
"""
import csv
import os
import sys


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def plot_ratios(plt, rows, out_path):
    modifiers = []
    for r in rows:
        if r["modifier"] not in modifiers:
            modifiers.append(r["modifier"])
    fig, axes = plt.subplots(len(modifiers), 1, figsize=(9, 2.6 * len(modifiers) + 0.6),
                             squeeze=False)
    for ax, mod in zip(axes[:, 0], modifiers):
        sub = [r for r in rows if r["modifier"] == mod]
        layouts = sorted({r["layout"] for r in sub})
        sequences = sorted({r["sequence"] for r in sub})
        width = 0.8 / max(1, len(layouts))
        for k, layout in enumerate(layouts):
            values = {r["sequence"]: float(r["ate_ratio"]) for r in sub if r["layout"] == layout}
            xs = [i + k * width for i, s in enumerate(sequences) if s in values]
            ys = [values[s] for s in sequences if s in values]
            ax.bar(xs, ys, width=width, label=layout)
        # 1 is "same as the baseline"; the 5% equivalence margin is shaded.
        ax.axhspan(1 / 1.05, 1.05, color="0.85", zorder=0)
        ax.axhline(1.0, color="k", linewidth=0.8)
        ax.set_xticks([i + 0.4 - width / 2 for i in range(len(sequences))])
        ax.set_xticklabels(sequences, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel("ATE / baseline")
        ax.set_title("modifier " + mod, fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def plot_runtime(plt, rows, out_path):
    ids = [r["id"] for r in rows]
    match = [100 * float(r["match_share"]) for r in rows]
    algebra = [100 * float(r["algebra_share"]) for r in rows]
    other = [max(0.0, 100 - m - a) for m, a in zip(match, algebra)]
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(ids) + 1.5))
    ys = range(len(ids))
    ax.barh(ys, match, label="matching (k-NN + plane fits)")
    ax.barh(ys, algebra, left=match, label="filter algebra")
    ax.barh(ys, other, left=[m + a for m, a in zip(match, algebra)], label="rest", color="0.7")
    ax.set_yticks(list(ys))
    ax.set_yticklabels(ids, fontsize=6)
    ax.set_xlabel("share of per-scan core time (%)")
    ax.set_xlim(0, 100)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) != 2:
        print("usage: report.py REPORT_DIR", file=sys.stderr)
        return 2
    out_dir = argv[1]
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is missing: install python3-matplotlib and run /usr/bin/python3 "
              "(plots skipped, tables are complete)")
        return 3
    ratios = read_rows(os.path.join(out_dir, "ate_ratios.csv"))
    runtime = read_rows(os.path.join(out_dir, "runtime.csv"))
    if ratios:
        plot_ratios(plt, ratios, os.path.join(out_dir, "ate_ratios.png"))
    if runtime:
        plot_runtime(plt, runtime, os.path.join(out_dir, "runtime_shares.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
