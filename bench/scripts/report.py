#!/usr/bin/python3
"""Plots for `plumb report` (and its alias `plumb study report`). Reads the data files the
report writes into DIR and writes:

  effects.png            paired effects (mean % with the 90% CI) of every table row at the 5%
                         margin, ATE and RMSE_z side by side, the margin shaded (effects.csv)
  ate_ratios.png         per-sequence ATE ratio of each layout against the baseline, one panel
                         per modifier (ate_ratios.csv)
  runtime_shares.png     matching and filter algebra as shares of per-scan core time
                         (runtime.csv)
  ape_<modifier>.png     APE over time, one panel per sequence, one line per layout (first
                         repeat), LiDAR gaps shaded (runs.csv, ape/<id>.csv, gaps.csv)
  gravity_<modifier>.png angle of the gravity state from its initial direction over time, same
                         panels (runs.csv, gravity/<id>.csv, gaps.csv)

A run without a trace (outcome R, no ground truth, no scans.csv) is named in its panel.
Run with Debian's /usr/bin/python3 (python3-matplotlib).

Exit codes: 0 written (or nothing to plot), 2 usage, 3 matplotlib missing.
"""
import csv
import math
import os
import sys

# One colour per layout, the same in every figure.
LAYOUT_COLOURS = {
    "online": "#1f77b4",
    "fix_g": "#d62728",
    "fix_ba": "#2ca02c",
    "fix_g_ba": "#9467bd",
}
EXTRA_COLOURS = ["#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
MAX_PANELS = 16


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def colour_of(layout, order):
    if layout in LAYOUT_COLOURS:
        return LAYOUT_COLOURS[layout]
    extra = [l for l in order if l not in LAYOUT_COLOURS]
    return EXTRA_COLOURS[extra.index(layout) % len(EXTRA_COLOURS)]


def unique(values):
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def safe_name(text):
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in text)


def plot_effects(plt, rows, out_path):
    labels = unique((r["section"], r["label"]) for r in rows)
    metrics = ["ATE", "RMSE_z"]
    height = 0.32 * len(labels) + 1.6
    fig, axes = plt.subplots(1, 2, figsize=(11, height), sharey=True, squeeze=False)
    ys = {lab: len(labels) - 1 - i for i, lab in enumerate(labels)}
    for ax, metric in zip(axes[0], metrics):
        ax.axvspan(100 * (1 / 1.05 - 1), 5, color="0.88", zorder=0, label="5% margin")
        ax.axvline(0, color="k", linewidth=0.8)
        for r in rows:
            if r["metric"] != metric:
                continue
            y = ys[(r["section"], r["label"])]
            mean = number(r["mean_pct"])
            lo, hi = number(r["ci_lo_pct"]), number(r["ci_hi_pct"])
            equivalent = r["equivalent"] == "1"
            colour = "#1f77b4" if equivalent else "#d62728"
            if math.isnan(mean):
                continue
            if math.isnan(lo):
                # n = 1: the one ratio, no interval.
                ax.plot([mean], [y], marker="D", color="0.4", markersize=5)
                continue
            ax.errorbar([mean], [y], xerr=[[mean - lo], [hi - mean]], fmt="o", color=colour,
                        capsize=3, markersize=5)
        ax.set_title(metric + " (blue: equivalent, red: not; grey: n = 1)", fontsize=9)
        ax.set_xlabel("paired mean effect, % (90% CI)")
        ax.grid(axis="x", color="0.9")
    axes[0][0].set_yticks(list(ys.values()))
    axes[0][0].set_yticklabels(["%s: %s (n=%s)" % (s, l, n_of(rows, s, l)) for s, l in ys],
                               fontsize=7)
    axes[0][0].set_ylim(-0.7, len(labels) - 0.3)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def n_of(rows, section, label):
    for r in rows:
        if r["section"] == section and r["label"] == label:
            return r["n"]
    return "?"


def plot_ratios(plt, rows, out_path):
    modifiers = unique(r["modifier"] for r in rows)
    fig, axes = plt.subplots(len(modifiers), 1, figsize=(9, 2.6 * len(modifiers) + 0.6),
                             squeeze=False)
    layouts_all = unique(r["layout"] for r in rows)
    for ax, mod in zip(axes[:, 0], modifiers):
        sub = [r for r in rows if r["modifier"] == mod]
        layouts = unique(r["layout"] for r in sub)
        sequences = sorted({r["sequence"] for r in sub})
        width = 0.8 / max(1, len(layouts))
        for k, layout in enumerate(layouts):
            values = {r["sequence"]: number(r["ate_ratio"]) for r in sub if r["layout"] == layout}
            xs = [i + k * width for i, s in enumerate(sequences) if s in values]
            ys = [values[s] for s in sequences if s in values]
            ax.bar(xs, ys, width=width, label=layout, color=colour_of(layout, layouts_all))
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
    match = [100 * number(r["match_share"]) for r in rows]
    algebra = [100 * number(r["algebra_share"]) for r in rows]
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


def read_trace(out_dir, rel, column):
    if not rel:
        return None
    rows = read_rows(os.path.join(out_dir, rel))
    t = [number(r["t_s"]) for r in rows]
    v = [number(r[column]) for r in rows]
    return (t, v) if t else None


def broken_at_gaps(xs, ys, gap_s=0.5):
    """The line is not drawn across stretches without samples (no poses in a LiDAR gap)."""
    out_x, out_y = [], []
    for k, (x, y) in enumerate(zip(xs, ys)):
        if k > 0 and x - xs[k - 1] > gap_s:
            out_x.append(math.nan)
            out_y.append(math.nan)
        out_x.append(x)
        out_y.append(y)
    return out_x, out_y


def plot_traces(plt, out_dir, runs, gaps, modifier, kind, out_path):
    """One panel per sequence of `modifier`, one line per layout (repeat 0, else the lowest)."""
    column = "ape_m" if kind == "ape" else "angle_deg"
    key = "ape" if kind == "ape" else "gravity"
    cell = [r for r in runs if r["modifier"] == modifier]
    sequences = unique(r["sequence"] for r in cell)[:MAX_PANELS]
    layouts_all = unique(r["layout"] for r in runs)
    if not sequences:
        return False
    ncols = 1 if len(sequences) == 1 else 2 if len(sequences) <= 6 else 3
    nrows = (len(sequences) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 2.5 * nrows + 0.9),
                             squeeze=False)
    drew = False
    handles = {}
    for idx, seq in enumerate(sequences):
        ax = axes[idx // ncols][idx % ncols]
        here = [r for r in cell if r["sequence"] == seq]
        first_repeat = min(int(r["repeat"]) for r in here)
        here = [r for r in here if int(r["repeat"]) == first_repeat]
        traces = [(r, read_trace(out_dir, r[key], column)) for r in here]
        # Time from the stream's start (the ground truth's first pose), so a dropout that
        # removes the first scans shows as a gap at 0; else from the first trace sample.
        starts = [number(r.get("t0_s")) for r in here]
        starts = [t for t in starts if not math.isnan(t)]
        if not starts:
            starts = [tr[0][0] for _, tr in traces if tr]
        t0 = min(starts) if starts else 0.0
        # The gaps of the cell's runs: the same dropouts in every layout, shaded once.
        spans = sorted({(number(g["start_s"]), number(g["end_s"]), g.get("kind", "gap"))
                        for r in here for g in gaps.get(r["id"], [])})
        labelled = set()
        for a, b, span_kind in spans:
            label = "dropout window" if span_kind == "dropout" else "LiDAR gap (no scans)"
            ax.axvspan(a - t0, b - t0, color="#f2c14e", alpha=0.35, linewidth=0,
                       label=None if label in labelled else label)
            labelled.add(label)
        missing = []
        for r, tr in traces:
            tag = r["layout"] + ("" if r["outcome"] == "ok" else " (" + r["outcome"] + ")")
            if not tr:
                missing.append(tag)
                continue
            xs, ys = broken_at_gaps([t - t0 for t in tr[0]], tr[1])
            line, = ax.plot(xs, ys, linewidth=1.0,
                            color=colour_of(r["layout"], layouts_all), label=tag)
            handles.setdefault(r["layout"], line)
            drew = True
        if missing:
            ax.text(0.99, 0.03, "no trace: " + ", ".join(missing), transform=ax.transAxes,
                    fontsize=7, ha="right", va="bottom", color="#a00000")
        ax.set_title(seq + ("" if first_repeat == 0 else " (repeat %d)" % first_repeat),
                     fontsize=8)
        ax.set_xlabel("time from start (s)", fontsize=7)
        ax.set_ylabel("APE (m)" if kind == "ape" else "angle of g (deg)", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(color="0.92")
        # Errors and gravity angles tend to grow with time: the legend goes top left.
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="upper left")
    for idx in range(len(sequences), nrows * ncols):
        axes[idx // ncols][idx % ncols].axis("off")
    what = "APE over time" if kind == "ape" else "gravity state: angle from its initial direction"
    fig.suptitle("%s, modifier %s" % (what, modifier), fontsize=10)
    fig.tight_layout()
    if drew:
        fig.savefig(out_path, dpi=100)
    plt.close(fig)
    return drew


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
    effects = read_rows(os.path.join(out_dir, "effects.csv"))
    ratios = read_rows(os.path.join(out_dir, "ate_ratios.csv"))
    runtime = read_rows(os.path.join(out_dir, "runtime.csv"))
    runs = read_rows(os.path.join(out_dir, "runs.csv"))
    gaps = {}
    for g in read_rows(os.path.join(out_dir, "gaps.csv")):
        gaps.setdefault(g["id"], []).append(g)
    if effects:
        plot_effects(plt, effects, os.path.join(out_dir, "effects.png"))
    if ratios:
        plot_ratios(plt, ratios, os.path.join(out_dir, "ate_ratios.png"))
    if runtime:
        plot_runtime(plt, runtime, os.path.join(out_dir, "runtime_shares.png"))
    for modifier in unique(r["modifier"] for r in runs):
        for kind in ("ape", "gravity"):
            name = "%s_%s.png" % (kind, safe_name(modifier))
            plot_traces(plt, out_dir, runs, gaps, modifier, kind, os.path.join(out_dir, name))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
