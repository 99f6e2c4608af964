#!/usr/bin/env bash
# Installs the Debian packages (idempotent), builds plumb with tests in build-test/ and runs the
# whole test suite, then builds the fuzz targets in build-fuzz/ (clang) and runs their ctest
# entries (seed replay plus 10 s of fuzzing each). This is the README's second command and
# exactly what .ci/run calls.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_TEST_BUILD:-$here/build-test}"
"$here/scripts/setup.sh" "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900
PLUMB_FUZZ_BUILD="${PLUMB_TEST_FUZZ_BUILD:-$here/build-fuzz}" "$here/scripts/fuzz.sh" ci
