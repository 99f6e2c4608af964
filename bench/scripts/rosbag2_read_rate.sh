#!/usr/bin/env bash
# Read rate of one simulated VLP-16 drive from each storage plumb reads: the ROS1 bag, the rosbag2
# sqlite3 folder and the MCAP file of the same seed (`plumb sim --format bag|db3|mcap`). For each:
# `plumb bag info --read` (every message read and decoded once: MB/s of serialized messages and
# x real time), then `plumb replay` wall and CPU time of the ROS1 bag and of the MCAP,
# interleaved (issue 14: MCAP replay must not be slower than the ROS1 bag path) and whether
# their trajectories are identical. Each measurement runs REPS times; the tables have medians.
# `uptime` is printed first and each replay notes the load average before it: on a shared
# machine the numbers move with the load. The MCAP reader decompresses on a read-ahead thread
# only with three cores or more; PLUMB_MCAP_READ_AHEAD=0|1 in the environment picks it for
# every run here (read_rate.md says which was in effect).
#
# usage: bench/scripts/rosbag2_read_rate.sh BUILD OUT [DURATION_S=120] [REPS=3]
#   BUILD  build folder with bench/plumb
#   OUT    folder for the three recordings (kept and reused when present), runs and read_rate.md
set -euo pipefail

if [[ $# -lt 2 ]]; then
    sed -n '2,16p' "$0"
    exit 2
fi
BUILD=$(realpath "$1")
OUT=$(realpath -m "$2")
DURATION_S=${3:-120}
REPS=${4:-3}
SRC=$(realpath "$(dirname "$0")/../..")
PLUMB=$BUILD/bench/plumb
CONFIG=$SRC/config/vlp16.yaml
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
    echo "cores: $(nproc); PLUMB_MCAP_READ_AHEAD=${PLUMB_MCAP_READ_AHEAD:-(unset: read-ahead iff 3+ cores)}"
    echo
    echo "| storage | file MB | read MB | read s | MB/s | x real time |"
    echo "|---|---:|---:|---:|---:|---:|"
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
    printf "| %s | %s | %.1f | %.3f | %.1f | %.1f |\n" "$f" "$size_mb" "$read_mb" "$read_s" \
        "$mbps" "$xrt" >> read_rate.md
done
# Replays of the bag and the MCAP, interleaved (bag, mcap, bag, mcap, ...) so that a change of
# the machine's load falls on both; wall time and CPU time (user + system, all threads).
: > replay_bag.txt
: > replay_mcap.txt
for ((i = 0; i < REPS; i++)); do
    for f in bag mcap; do
        rm -rf "run_$f"
        load=$(awk '{print $1}' /proc/loadavg)
        /usr/bin/time -f "%e %U %S" -o "time_$f.txt" "$PLUMB" replay "drive.$f" --config "$CONFIG" \
            --out "run_$f" --no-progress --no-timing > "replay_$f.log" 2>&1
        echo "$(cat "time_$f.txt") $load" >> "replay_$f.txt"
    done
done
{
    echo
    echo "| replay | wall s (median) | CPU s (median) | runs: wall/CPU (1-min load before) |"
    echo "|---|---:|---:|---|"
    for f in bag mcap; do
        wall=$(awk '{print $1}' "replay_$f.txt" | median)
        cpu=$(awk '{print $2 + $3}' "replay_$f.txt" | median)
        runs=$(awk '{printf "%s/%.2f (%s) ", $1, $2 + $3, $4}' "replay_$f.txt")
        echo "| $f | $wall | $cpu | $runs |"
    done
} >> read_rate.md
if cmp -s run_bag/trajectory.tum run_mcap/trajectory.tum; then
    echo -e "\nreplay trajectories of bag and mcap: identical" >> read_rate.md
else
    echo -e "\nreplay trajectories of bag and mcap: DIFFER" >> read_rate.md
fi
echo "load after: $(uptime)" >> read_rate.md
cat read_rate.md
