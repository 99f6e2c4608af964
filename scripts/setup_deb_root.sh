#!/usr/bin/env bash
# Builds the clean Debian 12 root that the package test (packaging/package_install_test.sh)
# installs plumb's amd64 package into: a debootstrap minbase chroot from Debian's registry with
# systemd (for systemd-sysusers and systemd-analyze inside the root) and the runtime libraries
# the package's dpkg-shlibdeps Depends names, so the test needs no network. Kept as a tarball so
# every test run unpacks a fresh root in seconds. Called by scripts/setup.sh; idempotent, and a
# no-op once the cache holds a root built from this same package list.
# Usage: scripts/setup_deb_root.sh [cache-dir]   (run as root)
#   cache-dir: default $PLUMB_DEB_ROOT_CACHE, else /var/cache/plumb/deb_root (the CMake default).
set -euo pipefail

cache="${1:-${PLUMB_DEB_ROOT_CACHE:-/var/cache/plumb/deb_root}}"
suite=bookworm
mirror=http://deb.debian.org/debian
# The shared libraries plumbd and plumb link (what dpkg-shlibdeps puts into Depends), plus
# systemd. A library missing here makes the test's dpkg -i fail and name it.
include=(
    systemd
    libspdlog1.10 libfmt9 libyaml-cpp0.7 libddsc0debian libssl3
    libpcl-common1.13 libpcl-filters1.13 libpcl-kdtree1.13 libpcl-octree1.13
    libpcl-sample-consensus1.13 libpcl-search1.13
    librosbag-storage4d libroslz4-1d librostime1d libcpp-common0d libroscpp-serialization0d
    libconsole-bridge1.0 libboost-filesystem1.74.0 libboost-program-options1.74.0
    # the smoother (Ceres) behind the driver; ATLAS is the lapack the build machine links
    libceres3 libatlas3-base
)
stamp="$suite $(printf '%s,' "${include[@]}")"

if [ -s "$cache/root.tar" ] && [ "$(cat "$cache/stamp" 2>/dev/null)" = "$stamp" ]; then
    echo "setup_deb_root: $cache already holds the $suite root"
    exit 0
fi
command -v debootstrap >/dev/null || { echo "setup_deb_root: debootstrap missing" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || { echo "setup_deb_root: needs root (debootstrap)" >&2; exit 1; }

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
debootstrap --variant=minbase --include="$(IFS=,; echo "${include[*]}")" \
    "$suite" "$work/root" "$mirror" >"$work/debootstrap.log" 2>&1 ||
    { tail -n 30 "$work/debootstrap.log" >&2; exit 1; }
# Downloaded .debs are not part of a clean root.
rm -rf "$work"/root/var/cache/apt/archives/*.deb "$work"/root/var/lib/apt/lists/*
mkdir -p "$cache"
tar -C "$work/root" -cf "$cache/root.tar.tmp" .
mv "$cache/root.tar.tmp" "$cache/root.tar"
echo "$stamp" >"$cache/stamp"
echo "setup_deb_root: $cache/root.tar ($(du -h "$cache/root.tar" | cut -f1))"
