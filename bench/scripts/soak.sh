#!/usr/bin/env bash
# Soak: plumbd --demo (the simulator's drive over loopback DDS, in a private network namespace)
# for MINUTES, sampling its memory and CPU time every 5 s, to show that RSS stays flat once the
# map has filled (DESIGN.md §7: memory bounded by config, flat over a long run).
#
# usage: bench/scripts/soak.sh BUILD OUT [MINUTES=10]
#   OUT/soak.csv: t_s, vm_rss_kb, vm_hwm_kb, cpu_s (utime + stime of /proc/PID/stat)
#   prints RSS at 1, 2, 5 and 10 min (those within the run) and the mean CPU %.
set -euo pipefail

if [[ $# -lt 2 ]]; then
    sed -n '2,10p' "$0"
    exit 2
fi
BUILD=$(realpath "$1")
OUT=$(realpath -m "$2")
MINUTES=${3:-10}
PLUMBD=$BUILD/service/plumbd
[[ -x $PLUMBD ]] || { echo "soak.sh: $PLUMBD not built" >&2; exit 1; }
if [[ -z ${PLUMB_SOAK_IN_NETNS:-} ]]; then
    exec unshare -n env PLUMB_SOAK_IN_NETNS=1 "$0" "$@"
fi
ip link set lo up
mkdir -p "$OUT"
DURATION_S=$((MINUTES * 60))
PERIOD_S=5
TICK=$(getconf CLK_TCK)

echo "soak.sh: ${MINUTES} min, load before: $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$OUT/load.txt"
# A few seconds beyond the sampling window, so the last sample sees the daemon still running.
"$PLUMBD" --demo --duration-s $((DURATION_S + 10)) > "$OUT/plumbd.log" 2>&1 &
PID=$!
echo "t_s,vm_rss_kb,vm_hwm_kb,cpu_s" > "$OUT/soak.csv"
START=$(date +%s.%N)
for ((i = 0; i * PERIOD_S <= DURATION_S; i++)); do
    # Sleep to the next 5 s mark on the wall clock (sampling does not drift).
    NOW=$(date +%s.%N)
    WAIT=$(/usr/bin/python3 -c "print(max(0.0, $START + $i * $PERIOD_S - $NOW))")
    sleep "$WAIT"
    [[ -r /proc/$PID/status ]] || { echo "soak.sh: plumbd exited early" >&2; tail "$OUT/plumbd.log" >&2; exit 1; }
    RSS=$(awk '/^VmRSS:/ {print $2}' "/proc/$PID/status")
    HWM=$(awk '/^VmHWM:/ {print $2}' "/proc/$PID/status")
    # Fields 14 and 15 of /proc/PID/stat (after the parenthesised name): utime, stime in ticks.
    CPU=$(sed 's/^.*) //' "/proc/$PID/stat" | awk -v t="$TICK" '{printf "%.2f", ($12 + $13) / t}')
    echo "$((i * PERIOD_S)),$RSS,$HWM,$CPU" >> "$OUT/soak.csv"
done
kill -TERM "$PID"
wait "$PID" || true
echo "soak.sh: load after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/load.txt"

/usr/bin/python3 - "$OUT/soak.csv" <<'PY' | tee "$OUT/soak.txt"
import csv, sys
rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(sys.argv[1]))]
by_t = {int(r["t_s"]): r for r in rows}
print("| t | VmRSS MB | VmHWM MB |")
print("|---|---|---|")
for m in (1, 2, 5, 10):
    r = by_t.get(60 * m)
    if r:
        print(f"| {m} min | {r['vm_rss_kb'] / 1024:.1f} | {r['vm_hwm_kb'] / 1024:.1f} |")
first, last = rows[0], rows[-1]
cpu = 100.0 * (last["cpu_s"] - first["cpu_s"]) / max(1e-9, last["t_s"] - first["t_s"])
late = [r["vm_rss_kb"] for r in rows if r["t_s"] >= 120]
if late:
    print(f"RSS from 2 min to the end: {min(late) / 1024:.1f} .. {max(late) / 1024:.1f} MB "
          f"(growth {(late[-1] - late[0]) / 1024:.2f} MB)")
print(f"mean CPU {cpu:.1f} % of one core over {last['t_s']:.0f} s")
PY
