#!/usr/bin/env bash
# Installs the Debian packages (idempotent), builds plumb with tests in build-test/ and runs the
# whole test suite (with the amd64 package's install test, packaging/), then builds the fuzz
# targets in build-fuzz/ (clang) and runs their ctest entries (seed replay plus 10 s of fuzzing
# each), then cross-builds the fixed arm64 subset in build-arm64/ and runs it under qemu with the
# x86-64/arm64 trajectory comparison (scripts/cross_arm64.sh ci, scripts/compare_arm64.sh). This
# is the README's second command and exactly what .ci/run calls. PLUMB_ARM64_CI=0 leaves the arm64
# part out (and setup.sh then skips the arm64 packages). Its cold cost on 2 cores: about 190 MB
# of arm64 packages (3-5 min, estimated from the download size), a cold cross build of the CI
# targets (1031 s wall, 1053 CPU-s, measured with CCACHE_DISABLE=1 on the shared machine at load
# 4-5; about 9 min on two free cores) and about 4 min of emulated tests and comparison: 16-20
# min on top of the ~26 min the rest takes cold, so a cold CI run stays within ~45 min.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_TEST_BUILD:-$here/build-test}"
# Prefix /usr: the package test (ctest package_install_amd64) packs this build's own binaries.
PLUMB_ARM64="${PLUMB_ARM64_CI:-1}" PLUMB_CMAKE_ARGS="-DCMAKE_INSTALL_PREFIX=/usr ${PLUMB_CMAKE_ARGS:-}" \
    "$here/scripts/setup.sh" "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900
PLUMB_FUZZ_BUILD="${PLUMB_TEST_FUZZ_BUILD:-$here/build-fuzz}" "$here/scripts/fuzz.sh" ci
if [ "${PLUMB_ARM64_CI:-1}" = 1 ]; then
    arm64="${PLUMB_TEST_ARM64_BUILD:-$here/build-arm64}"
    "$here/scripts/cross_arm64.sh" ci "$arm64"
    "$here/scripts/compare_arm64.sh" "$build" "$arm64"
fi
