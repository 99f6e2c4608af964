#!/usr/bin/env bash
# Installs the Debian packages (idempotent), builds plumb with tests in build-test/ and runs the
# whole test suite. This is the README's second command and exactly what .ci/run calls.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_TEST_BUILD:-$here/build-test}"
"$here/scripts/setup.sh" "$build"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900
