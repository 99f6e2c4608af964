#!/usr/bin/env bash
# Replay throughput benchmark (issue "Recorded streams" and issue 19, DESIGN.md §7): simulates a
# 120 s VLP-16 vehicle drive, a 60 s OS1-64 handheld walk and a 60 s Avia vehicle drive, replays
# each REPEATS times as fast as the CPU allows (one estimator thread; bag reading on its own
# thread) and prints, per run, x real time and the per-scan times over the corrected scans after
# the first 100: core p50/p99, preprocessing p50 and core + preprocessing p50/p99, and the ATE.
#
# A/B: with a second binary (or the same binary and other B_ARGS) the A and B runs alternate
# (A1 B1 A2 B2 ...), so a load change on the machine hits both alike; the summary gives, per
# sequence and variant, the median over the repeats of every column. Run it on an idle machine:
# the times are wall time.
#
# Usage: bench/scripts/throughput.sh PLUMB_A WORK_DIR [REPEATS=3] [PLUMB_B]
#   A_ARGS, B_ARGS  extra `plumb replay` arguments of each variant, e.g.
#                   B_ARGS="--set estimator.map.matcher=voxel_plane"
#   SEQUENCES       subset to run (default "vehicle_vlp16 handheld_os1-64 vehicle_avia")
#   SKIP_FROM       corrected scans skipped before the statistics (default 100)
#   DURATION_S      simulate every sequence this long instead (a quick check, not the benchmark)
set -euo pipefail
if [[ $# -lt 2 ]]; then
    sed -n '2,19p' "$0"
    exit 2
fi
plumb_a="$1"; work="$2"; repeats="${3:-3}"; plumb_b="${4:-}"
if [[ -z "$plumb_b" && -n "${B_ARGS:-}" ]]; then plumb_b="$plumb_a"; fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
skip="${SKIP_FROM:-100}"
sequences="${SEQUENCES:-vehicle_vlp16 handheld_os1-64 vehicle_avia}"
mkdir -p "$work"
declare -A cfg=([vehicle_vlp16]=vlp16 [handheld_os1-64]=os1-64 [vehicle_avia]=avia)
declare -A sim=(
    [vehicle_vlp16]="--scene urban --motion vehicle --lidar vlp16 --seed 7"
    [handheld_os1-64]="--scene campus --motion handheld --lidar os1-64 --seed 7"
    [vehicle_avia]="--scene urban --motion vehicle --lidar avia --seed 7")
declare -A dur=([vehicle_vlp16]=120 [handheld_os1-64]=60 [vehicle_avia]=60)
for name in $sequences; do
    opts="${sim[$name]} --duration-s ${DURATION_S:-${dur[$name]}}"
    # A bag is simulated once per option set and reused by later runs in the same WORK_DIR.
    if [[ ! -f "$work/$name.bag" || "$(cat "$work/$name.sim" 2>/dev/null)" != "$opts" ]]; then
        # shellcheck disable=SC2086  # the simulator options are words on purpose
        "$plumb_a" sim $opts --out "$work/$name.bag" > /dev/null
        echo "$opts" > "$work/$name.sim"
    fi
done
variants=(A)
[[ -n "$plumb_b" ]] && variants+=(B)
echo "A: $plumb_a ${A_ARGS:-}"
[[ -n "$plumb_b" ]] && echo "B: $plumb_b ${B_ARGS:-}"
echo "statistics over the corrected scans after the first $skip"
rows="$work/throughput.csv"
echo "sequence,variant,run,x_rt,wall_s,scans,core_p50_ms,core_p99_ms,pre_p50_ms,total_p50_ms,total_p99_ms,ate_m" \
    > "$rows"
printf "%-16s %2s %3s %7s %7s %5s %8s %8s %8s %9s %9s %8s\n" sequence v run x_rt wall_s scans \
    core_p50 core_p99 pre_p50 total_p50 total_p99 ate_m
for name in $sequences; do
    for ((r = 1; r <= repeats; ++r)); do
        for v in "${variants[@]}"; do
            if [[ $v == A ]]; then bin="$plumb_a"; args="${A_ARGS:-}"; else bin="$plumb_b"; args="${B_ARGS:-}"; fi
            run="$work/${name}_${v}$r"
            rm -rf "$run"
            # shellcheck disable=SC2086
            "$bin" replay "$work/$name.bag" --config "$here/config/${cfg[$name]}.yaml" $args \
                --out "$run" --no-progress > "$run.log" 2>&1
            /usr/bin/python3 - "$run" "$name" "$v" "$r" "$skip" >> "$rows" <<'PY'
import csv, json, sys
run, name, v, r, skip = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
m = json.load(open(run + "/manifest.json"))
t = m["timing"]
rows = [x for x in csv.DictReader(open(run + "/scans.csv")) if x["status"] == "corrected"][skip:]
def pct(xs, q):
    xs = sorted(xs)
    if not xs: return float("nan")
    i = q * (len(xs) - 1); lo = int(i); hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (i - lo)
core = [float(x["core_ms"]) for x in rows]
pre = [float(x["pre_ms"]) for x in rows]
tot = [a + b for a, b in zip(core, pre)]
ate = m.get("eval", {}).get("ate_rmse_m", float("nan"))
print("%s,%s,%s,%.2f,%.3f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.6f" % (name, v, r, t["realtime_factor"],
      t["wall_s"], len(rows), pct(core, 0.5), pct(core, 0.99), pct(pre, 0.5), pct(tot, 0.5),
      pct(tot, 0.99), ate))
PY
            tail -1 "$rows" | awk -F, '{printf "%-16s %2s %3s %7.1f %7.2f %5d %8.3f %8.3f %8.3f %9.3f %9.3f %8.4f\n", $1,$2,$3,$4,$5,$6,$7,$8,$9,$10,$11,$12}'
        done
    done
done
echo
echo "median over the repeats"
/usr/bin/python3 - "$rows" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cols = ["x_rt", "core_p50_ms", "core_p99_ms", "pre_p50_ms", "total_p50_ms", "total_p99_ms", "ate_m"]
print("%-16s %2s %7s %8s %8s %8s %9s %9s %8s" % ("sequence", "v", "x_rt", "core_p50", "core_p99",
      "pre_p50", "total_p50", "total_p99", "ate_m"))
seen = []
for r in rows:
    if (r["sequence"], r["variant"]) not in seen: seen.append((r["sequence"], r["variant"]))
for s, v in seen:
    sel = [r for r in rows if r["sequence"] == s and r["variant"] == v]
    med = [statistics.median(float(r[c]) for r in sel) for c in cols]
    print("%-16s %2s %7.1f %8.3f %8.3f %8.3f %9.3f %9.3f %8.4f" % ((s, v) + tuple(med)))
PY
