#!/usr/bin/env bash
# Install test of the amd64 package in a clean Debian 12 root (the debootstrap tarball of
# scripts/setup_deb_root.sh, unpacked fresh for each run; a private mount namespace for /proc,
# /dev and /sys): dpkg -i; the plumb user exists; every /etc/plumb file is a conffile;
# `plumbd --demo` runs from /usr/bin and finds /etc/plumb; `systemd-analyze verify` accepts the
# installed unit; a reinstall over itself keeps an edited conffile; purge leaves no file behind.
# Needs root (dpkg, chroot, mounts): fails, not skips, without it.
# Usage: packaging/package_install_test.sh (--deb FILE | --build DIR) [--root-tar FILE]
#   --build DIR: build the package first with scripts/package.sh amd64 DIR
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
deb="" build="" root_tar="${PLUMB_DEB_ROOT_CACHE:-/var/cache/plumb/deb_root}/root.tar"
while [ $# -gt 0 ]; do
    case "$1" in
    --deb) deb="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --root-tar) root_tar="$2"; shift 2 ;;
    *) echo "usage: $0 (--deb FILE | --build DIR) [--root-tar FILE]" >&2; exit 2 ;;
    esac
done
fail() { echo "FAIL: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || fail "needs root (dpkg into a chroot, mounts); run as root"
[ -s "$root_tar" ] || fail "no clean root $root_tar: run scripts/setup_deb_root.sh (scripts/setup.sh does)"
if [ -n "$build" ]; then deb="$("$here/scripts/package.sh" amd64 "$build" | tail -n 1)"; fi
[ -s "$deb" ] || fail "no package '$deb'"

work="$(mktemp -d /tmp/plumb_pkg_test.XXXXXX)"
trap 'rm -rf "$work"' EXIT
root="$work/root"
mkdir "$root"
tar -C "$root" -xf "$root_tar"
cp "$deb" "$root/tmp/plumb.deb"
# The same edit the upgrade must keep.
marker="# plumb package test: local edit $$"

cat >"$root/tmp/steps.sh" <<EOF
#!/bin/sh
set -eu
export PATH=/usr/sbin:/usr/bin:/sbin:/bin LC_ALL=C.UTF-8
step() { echo "--- \$*"; }
die() { echo "FAIL: \$*" >&2; exit 1; }
snapshot() {
    find / -xdev \\( -path /proc -o -path /sys -o -path /dev -o -path /tmp -o -path /run \\
        -o -path /var/lib/dpkg -o -path /var/log -o -path /var/cache \\) -prune -o -print | sort
}
snapshot >/tmp/before.txt

step "dpkg -i"
dpkg -i /tmp/plumb.deb </dev/null
dpkg-query -W -f='\${Status}\n' plumb | grep -qx 'install ok installed' || die "plumb not installed"
getent passwd plumb >/dev/null || die "postinst created no plumb user"
step "the plumb user: \$(getent passwd plumb)"
test "\$(getent passwd plumb | cut -d: -f7)" = /usr/sbin/nologin || die "plumb has a login shell"

step "conffiles"
dpkg-query -W -f='\${Conffiles}\n' plumb | awk 'NF { print \$1 }' | sort >/tmp/conffiles.txt
find /etc/plumb -type f | sort >/tmp/etc_files.txt
diff /tmp/conffiles.txt /tmp/etc_files.txt || die "conffiles and /etc/plumb differ"
test "\$(wc -l </tmp/conffiles.txt)" -ge 10 || die "too few conffiles"

step "plumbd --demo from /usr/bin"
test -x /usr/bin/plumbd && test -x /usr/bin/plumb || die "binaries missing"
env -u PLUMB_CONFIG_DIR timeout 60 /usr/bin/plumbd --demo --duration-s 3 >/tmp/demo.log 2>&1 ||
    { cat /tmp/demo.log; die "plumbd --demo failed"; }
grep -q "/etc/plumb/sim.yaml" /tmp/demo.log || { cat /tmp/demo.log; die "demo did not read /etc/plumb/sim.yaml"; }
tail -n 3 /tmp/demo.log
/usr/bin/plumb --help >/dev/null 2>&1 || /usr/bin/plumb help >/dev/null 2>&1 || die "plumb does not run"

step "systemd-analyze verify"
systemd-analyze verify /usr/lib/systemd/system/plumbd.service
grep -q '^ExecStart=/usr/bin/plumbd --config /etc/plumb/plumbd.yaml\$' /usr/lib/systemd/system/plumbd.service ||
    die "unit does not run the installed binary on the installed config"

step "reinstall over itself keeps an edited conffile"
echo "$marker" >>/etc/plumb/plumbd.yaml
dpkg -i /tmp/plumb.deb </dev/null
grep -qx "$marker" /etc/plumb/plumbd.yaml || die "upgrade lost the local edit of /etc/plumb/plumbd.yaml"
dpkg-query -W -f='\${Status}\n' plumb | grep -qx 'install ok installed' || die "plumb not installed after upgrade"
env -u PLUMB_CONFIG_DIR timeout 60 /usr/bin/plumbd --demo --duration-s 1 >/tmp/demo2.log 2>&1 ||
    { cat /tmp/demo2.log; die "plumbd --demo failed after the upgrade"; }

step "purge"
dpkg --purge plumb </dev/null
dpkg-query -W -f='\${Status}\n' plumb 2>/dev/null | grep -q 'installed' && die "plumb still installed"
snapshot >/tmp/after.txt
# Everything the package or its scripts created must be gone. The plumb user stays in
# /etc/passwd (Debian policy), so the account files' backups (passwd-, group-, ...) may appear.
comm -13 /tmp/before.txt /tmp/after.txt | grep -vxE '/etc/(passwd|group|shadow|gshadow)-' >/tmp/left.txt || true
if [ -s /tmp/left.txt ]; then cat /tmp/left.txt; die "purge left files behind"; fi
test ! -e /etc/plumb || die "/etc/plumb still there"
echo "--- all steps passed"
EOF
chmod +x "$root/tmp/steps.sh"

# A private mount namespace: /proc, /sys and /dev for the chroot, gone when it exits.
unshare --mount --propagation private /bin/sh -c "
    mount -t proc proc '$root/proc' &&
    mount --rbind /sys '$root/sys' &&
    mount --rbind /dev '$root/dev' &&
    chroot '$root' /tmp/steps.sh" || fail "a step failed in the clean root (see above)"
echo "PASS: $deb installs, runs, verifies, upgrades and purges in a clean Debian 12 root"
