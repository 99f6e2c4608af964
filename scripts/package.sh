#!/usr/bin/env bash
# Builds the Debian package plumb_VERSION_ARCH.deb with cpack -G DEB.
# Usage: scripts/package.sh amd64|arm64 [build-dir]
#   amd64: configures build-dir (default build-pkg; tests off when new) natively with prefix
#          /usr, builds plumbd and plumb and packs them.
#   arm64: packs the cross build (default build-arm64, made by scripts/cross_arm64.sh with prefix
#          /usr); dpkg-shlibdeps reads the arm64 libraries' package names from the multiarch
#          paths (/usr/lib/aarch64-linux-gnu), hence DEB_HOST_ARCH=arm64.
# Prints the .deb's path as its last line.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
arch="${1:?usage: scripts/package.sh amd64|arm64 [build-dir]}"
case "$arch" in
amd64)
    build="${2:-$here/build-pkg}"
    if [ -f "$build/CMakeCache.txt" ]; then
        # An existing build: only its prefix changes (plumbd's compiled-in config folder and the
        # unit's paths), so the rest of the build stays as it is.
        cmake "$build" -DCMAKE_INSTALL_PREFIX=/usr >"$build/plumb-configure.log" 2>&1 ||
            { cat "$build/plumb-configure.log" >&2; exit 1; }
    else
        mkdir -p "$build"
        cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
            -DPLUMB_BUILD_TESTS=OFF -DPLUMB_BUILD_BENCHMARKS=OFF \
            -DPython3_EXECUTABLE=/usr/bin/python3 >"$build/plumb-configure.log" 2>&1 ||
            { cat "$build/plumb-configure.log" >&2; exit 1; }
    fi
    cmake --build "$build" --parallel "$(nproc)" --target plumbd plumb
    ;;
arm64)
    build="${2:-$here/build-arm64}"
    [ -f "$build/CMakeCache.txt" ] ||
        { echo "package.sh: no cross build in $build (run scripts/cross_arm64.sh first)" >&2; exit 1; }
    grep -q '^CMAKE_INSTALL_PREFIX:PATH=/usr$' "$build/CMakeCache.txt" ||
        { echo "package.sh: $build is not configured with prefix /usr" >&2; exit 1; }
    cmake --build "$build" --parallel "$(nproc)" --target plumbd plumb
    export DEB_HOST_ARCH=arm64
    ;;
*)
    echo "package.sh: architecture must be amd64 or arm64, not '$arch'" >&2
    exit 2
    ;;
esac
build="$(realpath -m "$build")"
# cpack installs every install() rule (plumbd, plumb, configs, unit, drop-in, sysusers entry).
(cd "$build" && cpack -G DEB -B "$build/deb" >"$build/cpack.log" 2>&1) ||
    { cat "$build/cpack.log" >&2; exit 1; }
ls "$build"/deb/plumb_*_"$arch".deb
