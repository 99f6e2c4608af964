#!/usr/bin/env bash
# The embedded default, end to end: simulate a 60 s VLP-16 vehicle drive with ground truth,
# replay it through the estimator as fast as the CPU allows, and score the trajectory; then run
# the daemon as it runs on a vehicle, with the built-in simulator publishing over DDS into its
# readers (loopback only), and show its live status line.
# Usage: scripts/demo.sh [build-dir] [out-dir]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$here/out/demo}"
plumb="$build/bench/plumb"
mkdir -p "$out"
"$plumb" sim --scene urban --motion vehicle --lidar vlp16 --duration-s 60 --seed 1 \
    --out "$out/vehicle_urban_vlp16.bag"
"$plumb" replay "$out/vehicle_urban_vlp16.bag" --config "$here/config/vlp16.yaml" \
    --out "$out/run"
"$plumb" eval --gt "$out/vehicle_urban_vlp16.gt.tum" --est "$out/run/trajectory.tum"
# The same trajectory aligned on all poses (evo's convention), for comparison with the study's
# prefix alignment above.
"$plumb" eval --gt "$out/vehicle_urban_vlp16.gt.tum" --est "$out/run/trajectory.tum" --align all
# The daemon on the embedded default: sensors in over DDS, odometry/health/tf out over DDS.
# The loopback-only Cyclone profile keeps the demo off the real network.
export CYCLONEDDS_URI="file://$here/config/cyclonedds-loopback.xml"
"$build/service/plumbd" --demo --config "$here/config/sim.yaml" --duration-s "${PLUMB_DEMO_DAEMON_S:-20}"
