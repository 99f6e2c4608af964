#!/usr/bin/env bash
# Instructions per scan on this machine (valgrind's callgrind: a count, so independent of load and
# clock), the basis for estimating the cost on arm64, where timings under qemu mean nothing.
# Replays two simulated drives (urban, vehicle, VLP-16, seed 1) of 5 s and 10 s with
# config/vlp16.yaml and divides the difference in instructions by the difference in scans, so
# start-up (bag open, config, allocation) cancels. Prints the whole replay's and the estimator's
# (core::Estimator::process, inclusive) instructions per scan.
# Usage: scripts/instructions_per_scan.sh [build-dir]   (default build; needs valgrind)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
plumb="$build/bench/plumb"
command -v valgrind >/dev/null || { echo "instructions_per_scan: valgrind missing" >&2; exit 1; }
[ -x "$plumb" ] || { echo "instructions_per_scan: $plumb not built" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for d in 5 10; do
    "$plumb" sim --scene urban --motion vehicle --lidar vlp16 --duration-s "$d" --seed 1 \
        --out "$work/sim$d.bag" >/dev/null 2>&1
    valgrind --tool=callgrind --callgrind-out-file="$work/cg$d.out" "$plumb" replay \
        "$work/sim$d.bag" --config "$here/config/vlp16.yaml" --out "$work/run$d" >"$work/cg$d.log" 2>&1
    scans[$d]="$(grep -vc '^#' "$work/run$d/trajectory.tum")"
    total[$d]="$(awk '/Collected :/ { print $NF }' "$work/cg$d.log")"
    core[$d]="$(callgrind_annotate --inclusive=yes "$work/cg$d.out" 2>/dev/null |
        awk '/plumb::core::Estimator::process\(/ { gsub(",", "", $1); print $1; exit }')"
    echo "instructions_per_scan: ${d} s: ${scans[$d]} scans, ${total[$d]} instructions, estimator ${core[$d]}"
done
ds=$((scans[10] - scans[5]))
echo "instructions_per_scan: per scan (10 s minus 5 s, $ds scans): replay" \
    "$(((total[10] - total[5]) / ds)), estimator $(((core[10] - core[5]) / ds))"
