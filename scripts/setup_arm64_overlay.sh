#!/usr/bin/env bash
# The arm64 development files that Debian 12 cannot co-install with their amd64 twins, for the
# cross build (cmake/aarch64-linux-gnu.cmake). libpcl-dev, libyaml-cpp-dev and libflann-dev have
# no `Multi-Arch: same`, so their :arm64 package would remove the amd64 one (and libpcl-dev:arm64
# pulls about 900 packages: VTK, Qt, a JDK); librosbag-storage-dev:arm64 depends on pluginlib-dev,
# an Architecture: all package without `Multi-Arch: foreign`, which cannot satisfy an arm64
# dependency. Their arm64 .debs are only unpacked (dpkg-deb -x) into the overlay folder; the
# libraries themselves are the co-installable arm64 runtime packages that scripts/setup.sh
# installs (libpcl-*1.13:arm64, libyaml-cpp0.7:arm64, ...), so the overlay's .so links are
# pointed at /usr/lib/aarch64-linux-gnu. Idempotent; a no-op when the overlay matches the
# installed versions.
# Usage: scripts/setup_arm64_overlay.sh [overlay-dir]   (default /var/cache/plumb/arm64_overlay)
set -euo pipefail
overlay="${1:-${PLUMB_ARM64_OVERLAY:-/var/cache/plumb/arm64_overlay}}"
pkgs=(libpcl-dev libyaml-cpp-dev libflann-dev librosbag-storage-dev)
multiarch=/usr/lib/aarch64-linux-gnu

stamp=""
for p in "${pkgs[@]}"; do
    v="$(apt-cache policy "$p:arm64" | awk '$1 == "Candidate:" { print $2 }')"
    [ -n "$v" ] && [ "$v" != "(none)" ] ||
        { echo "setup_arm64_overlay: no $p:arm64 (dpkg --add-architecture arm64; apt-get update)" >&2; exit 1; }
    stamp+="$p=$v "
done
if [ "$(cat "$overlay/stamp" 2>/dev/null)" = "$stamp" ]; then
    echo "setup_arm64_overlay: $overlay is up to date"
    exit 0
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
chmod 777 "$work"  # apt downloads as the _apt user
(cd "$work" && apt-get download "${pkgs[@]/%/:arm64}" >/dev/null)
rm -rf "$overlay"
mkdir -p "$overlay"
for deb in "$work"/*.deb; do dpkg-deb -x "$deb" "$overlay"; done
# Each lib*.so development link names a versioned library of a runtime package: link every
# installed version of it into the overlay, so the links and the CMake package files (which name
# the versioned files beside themselves) resolve. A library whose runtime package is not
# installed (PCL's modules plumb does not use) loses its link, so nothing can link it by mistake.
find "$overlay$multiarch" -maxdepth 1 -type l -name '*.so' | while read -r link; do
    name="$(basename "$link")"
    if compgen -G "$multiarch/$name.*" >/dev/null; then
        for f in "$multiarch/$name".*; do ln -sfn "$f" "$overlay$multiarch/$(basename "$f")"; done
    else
        rm -f "$link"
    fi
done
echo "$stamp" >"$overlay/stamp"
echo "setup_arm64_overlay: $overlay: $stamp"
