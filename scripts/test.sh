#!/usr/bin/env bash
# Installs the Debian packages (idempotent), builds plumb with tests in build-test/ and runs the
# whole test suite (with the amd64 package's install test, packaging/), then builds the fuzz
# targets in build-fuzz/ (clang) and runs their ctest entries (seed replay plus 10 s of fuzzing
# each), then cross-builds the fixed arm64 subset in build-arm64/ and runs it under qemu with the
# x86-64/arm64 trajectory comparison (scripts/cross_arm64.sh ci, scripts/compare_arm64.sh). This
# is the README's second command and exactly what .ci/run calls. The arm64 part is opt-in
# (PLUMB_ARM64_CI=1) because cold it leaves no margin in the CI budget: about 190 MB of arm64
# packages to install (3-5 min, estimated), a cold cross build of the CI targets (1031 s wall and
# 1053 CPU-s measured on the shared 2-core machine) and 205 s of emulated tests plus 30 s of
# comparison, 16-26 min on top of the ~26 min the rest takes (limit ~45 min). It passes when run
# (the earlier qemu hang was the loader/libc mismatch fixed in cmake/aarch64-linux-gnu.cmake).
# With PLUMB_ARM64_CI=1 setup.sh also installs the arm64 packages (PLUMB_ARM64=1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_TEST_BUILD:-$here/build-test}"
# Prefix /usr: the package test (ctest package_install_amd64) packs this build's own binaries.
PLUMB_ARM64="${PLUMB_ARM64_CI:-0}" PLUMB_CMAKE_ARGS="-DCMAKE_INSTALL_PREFIX=/usr ${PLUMB_CMAKE_ARGS:-}" \
    "$here/scripts/setup.sh" "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900
PLUMB_FUZZ_BUILD="${PLUMB_TEST_FUZZ_BUILD:-$here/build-fuzz}" "$here/scripts/fuzz.sh" ci
if [ "${PLUMB_ARM64_CI:-0}" = 1 ]; then
    arm64="${PLUMB_TEST_ARM64_BUILD:-$here/build-arm64}"
    "$here/scripts/cross_arm64.sh" ci "$arm64"
    "$here/scripts/compare_arm64.sh" "$build" "$arm64"
fi
