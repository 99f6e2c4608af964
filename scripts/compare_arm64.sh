#!/usr/bin/env bash
# The estimator on arm64 against x86-64: simulates one short bag with the x86-64 `plumb sim`,
# replays it with the x86-64 `plumb replay` and with the arm64 one under qemu user emulation,
# and compares the two trajectories pose by pose. Prints the largest position difference and how
# many poses are written identically (to the TUM file's 9 significant digits); fails when the
# largest difference exceeds 1e-6 m or the pose counts differ.
# Usage: scripts/compare_arm64.sh [x86-build] [arm64-build] [out-dir]
#   defaults: build, build-arm64, a temporary folder (kept when out-dir is given)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
x86="${1:-$here/build}"
arm="${2:-$here/build-arm64}"
out="${3:-}"
duration_s="${PLUMB_COMPARE_DURATION_S:-10}"
for b in "$x86/bench/plumb" "$arm/bench/plumb"; do
    [ -x "$b" ] || { echo "compare_arm64: $b not built" >&2; exit 1; }
done
if [ -z "$out" ]; then
    out="$(mktemp -d)"
    trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
"$x86/bench/plumb" sim --scene urban --motion vehicle --lidar vlp16 --duration-s "$duration_s" \
    --seed 1 --out "$out/sim.bag" >"$out/sim.log" 2>&1 || { cat "$out/sim.log" >&2; exit 1; }
"$x86/bench/plumb" replay "$out/sim.bag" --config "$here/config/vlp16.yaml" --out "$out/x86_64" \
    >"$out/x86_64.log" 2>&1 || { cat "$out/x86_64.log" >&2; exit 1; }
# The multiarch root's loader, as the cross build's ctest entries (cmake/aarch64-linux-gnu.cmake).
qemu-aarch64-static -L "${PLUMB_ARM64_QEMU_LD_PREFIX:-/}" "$arm/bench/plumb" replay "$out/sim.bag" \
    --config "$here/config/vlp16.yaml" --out "$out/arm64" >"$out/arm64.log" 2>&1 ||
    { cat "$out/arm64.log" >&2; exit 1; }
/usr/bin/python3 - "$out/x86_64/trajectory.tum" "$out/arm64/trajectory.tum" <<'PY'
import sys
import numpy as np
a = np.loadtxt(sys.argv[1], comments="#", ndmin=2)
b = np.loadtxt(sys.argv[2], comments="#", ndmin=2)
if a.shape != b.shape:
    sys.exit(f"compare_arm64: FAIL: {a.shape[0]} poses on x86-64, {b.shape[0]} on arm64")
with open(sys.argv[1]) as fa, open(sys.argv[2]) as fb:
    # TUM lines carry 9 significant digits: equal lines are equal to that precision, not bits.
    same = sum(1 for la, lb in zip(fa, fb) if la == lb and not la.startswith("#"))
dp = np.linalg.norm(a[:, 1:4] - b[:, 1:4], axis=1)
dq = np.abs(a[:, 4:8] - b[:, 4:8]).max(axis=1)
dt = np.abs(a[:, 0] - b[:, 0]).max()
i = int(dp.argmax())
print(f"compare_arm64: {a.shape[0]} poses, {same} identical lines (9 significant digits); largest position "
      f"difference {dp.max():.3e} m (pose {i}, t={a[i, 0]:.3f}), largest quaternion component "
      f"difference {dq.max():.3e}, largest stamp difference {dt:.3e} s")
if dp.max() > 1e-6:
    sys.exit("compare_arm64: FAIL: positions differ by more than 1e-6 m")
PY
