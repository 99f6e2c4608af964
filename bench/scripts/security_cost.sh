#!/usr/bin/env bash
# The cost of DDS Security on plumbd (issue "Hostile input"): bench/scripts/latency.sh twice on
# the same simulated VLP-16 and OS1-64 streams, without and with security (PKI-DH
# authentication, access control, AES-GCM encryption of every topic: the governance of
# scripts/make_keystore.sh), then both tables. Latency and CPU are wall-clock numbers: run it on
# an idle machine and read the load lines.
# usage: bench/scripts/security_cost.sh BUILD OUT [DURATION_S=60]
set -euo pipefail
if [[ $# -lt 2 ]]; then sed -n '2,7p' "$0"; exit 2; fi
BUILD=$(realpath "$1")
OUT=$(realpath -m "$2")
DURATION_S=${3:-60}
SRC=$(realpath "$(dirname "$0")/../..")
mkdir -p "$OUT"
[[ -d $OUT/keystore/enclaves/plumbd ]] || "$SRC/scripts/make_keystore.sh" "$OUT/keystore" > /dev/null
"$SRC/bench/scripts/latency.sh" "$BUILD" "$OUT/plain" "$DURATION_S" > "$OUT/plain.log"
# The same bags: the secured run reuses the plain run's.
mkdir -p "$OUT/secure"
cp -n "$OUT"/plain/*.bag "$OUT/secure/" 2> /dev/null || true
PLUMB_LATENCY_KEYSTORE="$OUT/keystore" \
    "$SRC/bench/scripts/latency.sh" "$BUILD" "$OUT/secure" "$DURATION_S" > "$OUT/secure.log"
{
    echo "## without DDS Security"; cat "$OUT/plain/load.txt"; echo
    sed -n '1,4p' "$OUT/plain/latency.md"; echo
    echo "## with DDS Security (authentication, access control, AES-GCM on every topic)"
    cat "$OUT/secure/load.txt"; echo
    sed -n '1,4p' "$OUT/secure/latency.md"
} | tee "$OUT/security_cost.md"
