#!/usr/bin/env bash
# Replay throughput benchmark (issue "Recorded streams", DESIGN.md §7): simulates a 120 s VLP-16
# vehicle drive and a 60 s OS1-64 handheld walk, replays each REPEATS times as fast as the CPU
# allows (one estimator thread; bag reading on its own thread) and prints x real time and the
# per-scan core time p50/p99 of every run. Run it on an idle machine: the numbers are wall time.
# Usage: bench/scripts/throughput.sh PLUMB_BINARY WORK_DIR [REPEATS]
set -euo pipefail
plumb="$1"; work="$2"; repeats="${3:-3}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$work"
declare -A cfg=([vehicle_vlp16]=vlp16 [handheld_os1-64]=os1-64)
"$plumb" sim --scene urban --motion vehicle --lidar vlp16 --duration-s 120 --seed 7 \
    --out "$work/vehicle_vlp16.bag" > /dev/null
"$plumb" sim --scene campus --motion handheld --lidar os1-64 --duration-s 60 --seed 7 \
    --out "$work/handheld_os1-64.bag" > /dev/null
printf "%-18s %3s %9s %8s %8s %8s\n" sequence run x_rt wall_s p50_ms p99_ms
for name in vehicle_vlp16 handheld_os1-64; do
    for ((r = 1; r <= repeats; ++r)); do
        "$plumb" replay "$work/$name.bag" --config "$here/config/${cfg[$name]}.yaml" \
            --out "$work/${name}_run$r" --no-progress > /dev/null
        /usr/bin/python3 - "$work/${name}_run$r/manifest.json" "$name" "$r" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["timing"]
print("%-18s %3s %9.1f %8.2f %8.2f %8.2f" % (sys.argv[2], sys.argv[3], t["realtime_factor"],
      t["wall_s"], t["core_ms_p50"], t["core_ms_p99"]))
PY
    done
done
