#!/usr/bin/env bash
# Cross-builds plumb for arm64 (cmake/aarch64-linux-gnu.cmake) and runs its tests under qemu's
# user emulation (CMAKE_CROSSCOMPILING_EMULATOR: every ctest entry of the cross build runs as
# qemu-aarch64-static BINARY). Needs scripts/setup.sh run with PLUMB_ARM64=1 (the :arm64
# packages and the overlay of scripts/setup_arm64_overlay.sh).
# Usage: scripts/cross_arm64.sh [all|ci] [build-dir]   (default: ci, build-arm64)
#   ci:  builds only the fixed subset below (plus plumbd and plumb, for the arm64 package and the
#        trajectory comparison) and runs its tests; this is what scripts/test.sh runs.
#   all: builds every target and runs every test of core, io and service.
# Extra CMake options (e.g. -DCMAKE_CXX_FLAGS=-ffp-contract=off) come from $PLUMB_ARM64_CMAKE_ARGS.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode="${1:-ci}"
build="${2:-$here/build-arm64}"
# The CI subset: core (manifold, IMU propagation, voxel map, the estimator), the decoders
# (PointCloud2/Livox/Imu), the rings (SPSC), and one replay (the trajectory comparison of
# scripts/compare_arm64.sh replays a simulated bag with this build's `plumb`).
ci_tests=(manifold_test imu_propagation_test voxel_map_test estimator_test decode_test spsc_ring_test)
command -v aarch64-linux-gnu-g++ >/dev/null ||
    { echo "cross_arm64: aarch64-linux-gnu-g++ missing (PLUMB_ARM64=1 scripts/setup.sh)" >&2; exit 1; }
command -v qemu-aarch64-static >/dev/null ||
    { echo "cross_arm64: qemu-aarch64-static missing (PLUMB_ARM64=1 scripts/setup.sh)" >&2; exit 1; }
# The emulated tests run with the loader of libc6:arm64 (the multiarch root), never the one of
# libc6-arm64-cross: see cmake/aarch64-linux-gnu.cmake for why a mixed pair hangs.
[ -e "${PLUMB_ARM64_QEMU_LD_PREFIX:-}/lib/ld-linux-aarch64.so.1" ] ||
    { echo "cross_arm64: ${PLUMB_ARM64_QEMU_LD_PREFIX:-}/lib/ld-linux-aarch64.so.1 missing (libc6:arm64; PLUMB_ARM64=1 scripts/setup.sh)" >&2; exit 1; }

mkdir -p "$build"
# shellcheck disable=SC2086
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_TOOLCHAIN_FILE="$here/cmake/aarch64-linux-gnu.cmake" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr -DPLUMB_BUILD_BENCHMARKS=OFF -DPLUMB_BUILD_SMOOTHER=OFF \
    -DPython3_EXECUTABLE=/usr/bin/python3 -DPLUMB_ARM64_QEMU_LD_PREFIX="${PLUMB_ARM64_QEMU_LD_PREFIX:-/}" \
    ${PLUMB_ARM64_CMAKE_ARGS:-} >"$build/plumb-configure.log" 2>&1 ||
    { cat "$build/plumb-configure.log" >&2; exit 1; }
jobs="${PLUMB_ARM64_JOBS:-$(nproc)}"
case "$mode" in
ci)
    cmake --build "$build" --parallel "$jobs" --target "${ci_tests[@]}" plumbd plumb
    # Each gtest binary's tests carry its name as a label (tests/CMakeLists.txt).
    labels="^($(IFS='|'; echo "${ci_tests[*]}"))\$"
    # estimator_test's two closed-loop tests run for each of the eight state layouts; under qemu
    # each instance takes 25-150 s (measured on the loaded 2-core machine), so the CI subset runs
    # the default layout (online) and leaves the other seven to `all`. 104 tests remain.
    ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 600 -L "$labels" \
        -E 'AllLayouts/.*/(fix_|online_noext)'
    ;;
all)
    cmake --build "$build" --parallel "$jobs"
    ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900 -E '^(slurm_cluster|can_vm)'
    ;;
*)
    echo "cross_arm64: mode must be ci or all, not '$mode'" >&2
    exit 2
    ;;
esac
