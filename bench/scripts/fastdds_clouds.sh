#!/usr/bin/env bash
# Large clouds over Fast DDS: OS1-64 sweeps (64 x 1024 points of 48 B, 3.1 MB) from a Fast DDS
# publisher with ROS 2's sensor-data QoS (best effort, keep last 5) at 10 Hz into plumb's
# default cloud reader (Cyclone, best effort, the reader plumbd uses), over loopback in a
# private network namespace. Prints sent, received, dropped, torn, and the latency from the
# Fast DDS write to plumb's reader callback (p50, p99, max; CLOCK_REALTIME in one process).
#
# usage: bench/scripts/fastdds_clouds.sh BUILD [DURATION_S=60]
#   BUILD  build folder with tests/fastdds_interop_test (the ctest entry runs the same case
#          for 4 s)
# Socket buffers: the loopback XML asks Cyclone for 4 MiB and the Fast DDS side asks for 4 MiB;
# the kernel grants at most net.core.rmem_max / wmem_max (printed below).
set -euo pipefail

if [[ $# -lt 1 ]]; then
    sed -n '2,13p' "$0"
    exit 2
fi
BUILD=$(realpath "$1")
DURATION_S=${2:-60}
TEST=$BUILD/tests/fastdds_interop_test
if [[ ! -x $TEST ]]; then
    echo "fastdds_clouds: $TEST is not built (needs libfastrtps-dev and fastddsgen;" \
        "cmake --build $BUILD --target fastdds_interop_test)" >&2
    exit 1
fi
echo "net.core.rmem_max $(cat /proc/sys/net/core/rmem_max) wmem_max $(cat /proc/sys/net/core/wmem_max)"
PLUMB_FASTDDS_CLOUD_S=$DURATION_S "$TEST" \
    --gtest_filter='FastDdsInterop.Os164CloudsFromFastDdsArriveWholeAt10Hz' 2>&1 |
    grep -E 'OS1-64 over Fast DDS|OK \]|FAILED|Failure|Expected|Which is|actual'
