#!/usr/bin/env bash
# Fetches what the SocketCAN VM test (tests/can_vm) boots: Debian's amd64 kernel and its CAN
# modules (can, can-raw, can-dev, vcan). The host kernel may lack AF_CAN, so the socket layer is
# tested under qemu with this kernel instead. Called by scripts/setup.sh; idempotent, and a no-op
# once the cache holds the kernel that linux-image-amd64 currently depends on.
# Usage: scripts/setup_can_vm.sh [cache-dir]
#   cache-dir: default $PLUMB_CAN_VM_CACHE, else /var/cache/plumb/can_vm (the CMake default too).
set -euo pipefail

cache="${1:-${PLUMB_CAN_VM_CACHE:-/var/cache/plumb/can_vm}}"
modules=(can can-raw can-dev vcan)

# linux-image-amd64 is a metapackage: the kernel itself is the versioned package it depends on.
pkg="$(apt-cache depends linux-image-amd64 2>/dev/null |
    awk '$1 == "Depends:" && $2 ~ /^linux-image-[0-9]/ { print $2; exit }')"
if [ -z "$pkg" ]; then
    echo "setup_can_vm: cannot resolve linux-image-amd64 (run apt-get update first)" >&2
    exit 1
fi

have_all() {
    [ -s "$cache/vmlinuz" ] && [ -s "$cache/vmlinux" ] || return 1
    [ "$(cat "$cache/kernel_package" 2>/dev/null)" = "$pkg" ] || return 1
    for m in "${modules[@]}"; do [ -s "$cache/modules/$m.ko" ] || return 1; done
}
if have_all; then
    echo "setup_can_vm: $cache already holds $pkg"
    exit 0
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$cache"
# apt downloads as the unprivileged _apt user when it may write the target folder.
chmod 777 "$work"
(cd "$work" && apt-get download "$pkg" >/dev/null)
dpkg-deb -x "$work"/"$pkg"_*.deb "$work/root"

rm -rf "$cache/modules" "$cache/vmlinuz" "$cache/vmlinux" "$cache/kernel_package"
mkdir -p "$cache/modules"
cp "$work"/root/boot/vmlinuz-* "$cache/vmlinuz"
# The uncompressed ELF kernel boots through its PVH entry point: under qemu's emulation that skips
# the firmware and the in-guest decompression, about 10 of the 17 s a bzImage boot takes.
xz_at="$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$cache/vmlinuz" | head -n 1 | cut -d: -f1 || true)"
if [ -n "$xz_at" ]; then
    tail -c +"$((xz_at + 1))" "$cache/vmlinuz" | xz -dc --single-stream >"$cache/vmlinux" 2>/dev/null || true
fi
if [ "$(head -c 4 "$cache/vmlinux" 2>/dev/null | od -An -tx1 | tr -d ' ')" != "7f454c46" ]; then
    echo "setup_can_vm: no xz-compressed ELF kernel inside vmlinuz" >&2
    exit 1
fi
for m in "${modules[@]}"; do
    src="$(find "$work/root/lib/modules" -name "$m.ko*" | head -n 1)"
    if [ -z "$src" ]; then
        echo "setup_can_vm: $pkg has no module $m" >&2
        exit 1
    fi
    # The test's init loads modules with finit_module and no decompressor: store them plain.
    case "$src" in
        *.ko.xz) xz -dc "$src" >"$cache/modules/$m.ko" ;;
        *.ko.zst) zstd -qdc "$src" >"$cache/modules/$m.ko" ;;
        *.ko.gz) gzip -dc "$src" >"$cache/modules/$m.ko" ;;
        *) cp "$src" "$cache/modules/$m.ko" ;;
    esac
done
# Written last: its presence with the right name marks a complete cache.
echo "$pkg" >"$cache/kernel_package"
echo "setup_can_vm: $pkg -> $cache ($(du -sh "$cache" | cut -f1))"
