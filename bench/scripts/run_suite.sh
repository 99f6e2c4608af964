#!/usr/bin/env bash
# Replays every sequence of a `plumb sim --suite` directory with its rig config and one layout,
# then prints the accuracy/timing table (sequence, path, RMSE_z, ATE, ATE % of path, core p50/p99,
# real-time factor, outcome; for the smoother its keyframe solve p50/p99) and writes it to
# OUT/table.csv. Arguments after the layout go to every replay, e.g. the keyframe smoother:
#   bench/scripts/run_suite.sh build/bench/plumb sim/core out/smoother fix_g \
#       --set estimator.kind=smoother
# Usage: bench/scripts/run_suite.sh PLUMB_BINARY SUITE_DIR OUT_DIR [layout [replay args...]]
set -euo pipefail
plumb="$1"; suite="$2"; out="$3"; layout="${4:-online}"
shift $(( $# < 4 ? $# : 4 ))
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$out"
tail -n +2 "$suite/suite.csv" | while IFS=, read -r name bag gt lidar config rest; do
    "$plumb" replay "$suite/$bag" --config "$here/$config" --layout "$layout" \
        --gt "$suite/$gt" --out "$out/$name" --no-progress "$@" > "$out/$name.log" 2>&1 || true
done
/usr/bin/python3 - "$suite" "$out" <<'PY'
import csv, json, os, sys
suite, out = sys.argv[1], sys.argv[2]
rows = list(csv.DictReader(open(os.path.join(suite, "suite.csv"))))
table = []
print("%-34s %9s %9s %9s %7s %8s %8s %7s %9s %9s %s" % ("sequence", "path_m", "rmse_z_m", "ate_m",
      "ate_%", "p50_ms", "p99_ms", "x_rt", "kf_p50_ms", "kf_p99_ms", "outcome"))
for r in rows:
    m = os.path.join(out, r["name"], "manifest.json")
    if not os.path.exists(m):
        print("%-34s (no manifest)" % r["name"]); continue
    j = json.load(open(m)); e = j.get("eval", {}); t = j["timing"]
    path = e.get("gt_path_length_m", float("nan")); ate = e.get("ate_rmse_m", float("nan"))
    row = dict(sequence=r["name"], path_m=path, rmse_z_m=e.get("rmse_z_m", float("nan")),
               ate_m=ate, ate_pct=100.0 * ate / path if path else float("nan"),
               core_p50_ms=t["core_ms_p50"], core_p99_ms=t["core_ms_p99"],
               realtime=t["realtime_factor"], solve_p50_ms=t.get("solve_ms_p50", float("nan")),
               solve_p99_ms=t.get("solve_ms_p99", float("nan")), outcome=j["outcome"])
    table.append(row)
    print("%-34s %9.1f %9.3f %9.3f %7.2f %8.2f %8.2f %7.1f %9.2f %9.2f %s" % tuple(row.values()))
with open(os.path.join(out, "table.csv"), "w") as f:
    w = csv.DictWriter(f, fieldnames=list(table[0].keys())); w.writeheader(); w.writerows(table)
PY
