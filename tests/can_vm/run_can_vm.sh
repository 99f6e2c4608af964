#!/usr/bin/env bash
# The SocketCAN VM test (ctest: can_vm). Packs the static test init and the CAN modules into an
# initramfs, boots Debian's kernel under qemu (TCG, no KVM needed), and reads the result line the
# init prints on the serial console. Fails, never skips, when qemu, cpio or the kernel are
# missing: setup (scripts/setup.sh -> scripts/setup_can_vm.sh) provides them.
# Usage: run_can_vm.sh <can_vm_init binary> <kernel cache dir> <work dir>
set -euo pipefail

bin="$1"
cache="$2"
work="$3"
timeout_s="${PLUMB_CAN_VM_TIMEOUT:-120}"

fail() {
    echo "can_vm: FAIL: $*" >&2
    exit 1
}
command -v qemu-system-x86_64 >/dev/null ||
    fail "qemu-system-x86_64 not found (scripts/setup.sh installs qemu-system-x86)"
command -v cpio >/dev/null || fail "cpio not found (scripts/setup.sh installs it)"
# vmlinux: the uncompressed ELF kernel, booted through its PVH entry (setup_can_vm.sh extracts it).
[ -s "$cache/vmlinux" ] || fail "no kernel at $cache/vmlinux (run scripts/setup_can_vm.sh)"
for m in can can-raw can-dev vcan; do
    [ -s "$cache/modules/$m.ko" ] || fail "no module $cache/modules/$m.ko (run scripts/setup_can_vm.sh)"
done
[ -x "$bin" ] || fail "test init $bin not built"

rm -rf "$work"
mkdir -p "$work/root/dev" "$work/root/lib/can"
cp "$bin" "$work/root/init"
cp "$cache"/modules/*.ko "$work/root/lib/can/"
(cd "$work/root" && find . | cpio -o -H newc -R 0:0 --quiet) >"$work/initramfs.cpio"

log="$work/console.log"
start_ns=$(date +%s%N)
rc=0
# No KVM assumed (TCG). One vCPU: the host has few cores and the tests need no parallelism. No
# NIC: its option ROM alone costs seconds. The boot options skip mitigation patching and timer
# checks that are slow under emulation; panic=-1 with -no-reboot ends qemu if init dies.
timeout "$timeout_s" qemu-system-x86_64 -accel tcg -m 256M -smp 1 -nographic -nic none \
    -no-reboot -kernel "$cache/vmlinux" -initrd "$work/initramfs.cpio" \
    -append "console=ttyS0 panic=-1 quiet loglevel=3 mitigations=off no_timer_check tsc=reliable" \
    </dev/null >"$log" 2>&1 || rc=$?
wall_ms=$((($(date +%s%N) - start_ns) / 1000000))
# The serial console ends lines with CR LF.
tr -d '\r' <"$log" >"$log.txt"

result="$(grep -a '^CAN_VM_RESULT' "$log.txt" | tail -n 1 || true)"
echo "can_vm: kernel $(cat "$cache/kernel_package" 2>/dev/null || echo '?'), VM wall time ${wall_ms} ms"
if [ "$rc" -eq 124 ]; then
    cat "$log.txt"
    fail "the VM did not power off within ${timeout_s} s"
fi
if [[ "$result" =~ ^CAN_VM_RESULT\ rc=0\ passed=([0-9]+)\ failed=0$ ]] && [ "${BASH_REMATCH[1]}" -gt 0 ]; then
    grep -a -E '^(can_vm: |\[ +OK \])' "$log.txt" || true
    echo "can_vm: ${BASH_REMATCH[1]} VM tests passed"
    exit 0
fi
cat "$log.txt"
fail "no passing result line from the VM (qemu exit $rc): ${result:-none}"
