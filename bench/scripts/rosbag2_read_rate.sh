#!/usr/bin/env bash
# Read rate of one simulated VLP-16 drive from each storage plumb reads: the ROS1 bag, the rosbag2
# sqlite3 folder and the MCAP file of the same seed (`plumb sim --format bag|db3|mcap`). For each:
# `plumb bag info --read` (every message read and decoded once: MB/s of serialized messages and
# x real time), then `plumb replay` wall time of the ROS1 bag and of the MCAP (issue 14: MCAP
# replay must not be slower than the ROS1 bag path) and whether their trajectories are identical.
# Each measurement runs REPS times; the table has the median. `uptime` is printed first: on a
# shared machine the numbers move with the load.
#
# usage: bench/scripts/rosbag2_read_rate.sh BUILD OUT [DURATION_S=120] [REPS=3]
#   BUILD  build folder with bench/plumb
#   OUT    folder for the three recordings (kept and reused when present), runs and read_rate.md
set -euo pipefail

if [[ $# -lt 2 ]]; then
    sed -n '2,13p' "$0"
    exit 2
fi
BUILD=$(realpath "$1")
OUT=$(realpath -m "$2")
DURATION_S=${3:-120}
REPS=${4:-3}
SRC=$(realpath "$(dirname "$0")/../..")
PLUMB=$BUILD/bench/plumb
CONFIG=$SRC/config/vlp16.yaml
# The CDR codec's DDS participant stays on loopback.
export CYCLONEDDS_URI=file://$SRC/config/cyclonedds-loopback.xml
mkdir -p "$OUT"
cd "$OUT"

echo "load before: $(uptime)"
for f in bag db3 mcap; do
    out=drive.$f
    [[ $f == db3 ]] && out=drive_db3
    if [[ ! -e $out ]]; then
        t0=$(date +%s.%N)
        "$PLUMB" sim --lidar vlp16 --motion vehicle --duration-s "$DURATION_S" --seed 1 \
            --format "$f" --out "$out" > "sim_$f.log"
        echo "wrote $out in $(echo "$(date +%s.%N) - $t0" | bc) s"
    fi
done

median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
field() { /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['$1'])"; }

{
    echo "# rosbag2 read rate: ${DURATION_S} s VLP-16 vehicle drive, seed 1, median of ${REPS}"
    echo
    echo "load: $(uptime)"
    echo
    echo "| storage | file MB | read MB | read s | MB/s | x real time | replay s |"
    echo "|---|---:|---:|---:|---:|---:|---:|"
} > read_rate.md
for f in bag db3 mcap; do
    out=drive.$f
    [[ $f == db3 ]] && out=drive_db3
    size_mb=$(du -sb "$out" | awk '{printf "%.1f", $1 / 1e6}')
    : > "read_$f.txt"
    for ((i = 0; i < REPS; i++)); do "$PLUMB" bag info "$out" --json --read > "info_$f.json"
        field read_s < "info_$f.json" >> "read_$f.txt"; done
    read_s=$(median < "read_$f.txt")
    read_mb=$(field read_mb < "info_$f.json")
    mbps=$(echo "$read_mb / $read_s" | bc -l)
    xrt=$(echo "$(field duration_s < "info_$f.json") / $read_s" | bc -l)
    replay="-"
    if [[ $f != db3 ]]; then
        : > "replay_$f.txt"
        for ((i = 0; i < REPS; i++)); do
            rm -rf "run_$f"
            t0=$(date +%s.%N)
            "$PLUMB" replay "$out" --config "$CONFIG" --out "run_$f" --no-progress --no-timing \
                > "replay_$f.log" 2>&1
            echo "$(date +%s.%N) - $t0" | bc >> "replay_$f.txt"
        done
        replay=$(median < "replay_$f.txt")
    fi
    printf "| %s | %s | %.1f | %.3f | %.1f | %.1f | %s |\n" "$f" "$size_mb" "$read_mb" "$read_s" \
        "$mbps" "$xrt" "$replay" >> read_rate.md
done
if cmp -s run_bag/trajectory.tum run_mcap/trajectory.tum; then
    echo -e "\nreplay trajectories of bag and mcap: identical" >> read_rate.md
else
    echo -e "\nreplay trajectories of bag and mcap: DIFFER" >> read_rate.md
fi
echo "load after: $(uptime)" >> read_rate.md
cat read_rate.md
