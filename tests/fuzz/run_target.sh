#!/usr/bin/env bash
# One fuzz target's ctest entry: replay every committed seed, then fuzz for SECONDS from them.
# New inputs go to a scratch folder, never into the committed corpus. Fails on any crash, leak,
# timeout or sanitizer report; the reproducer is left in the scratch folder and named.
# Usage: run_target.sh FUZZER CORPUS_DIR SECONDS
set -euo pipefail
fuzzer="$1" corpus="$2" seconds="$3"
name="$(basename "$fuzzer")"
work="$(mktemp -d "/tmp/plumb_${name}_XXXXXX")"
[ -d "$corpus" ] && [ -n "$(ls -A "$corpus")" ] || { echo "no seed corpus in $corpus"; exit 1; }
echo "$name: $(ls "$corpus" | wc -l) seeds, then ${seconds} s of fuzzing (scratch $work)"
cd "$work"
if ! "$fuzzer" -runs=0 "$corpus" > replay.log 2>&1; then
  tail -40 replay.log; echo "$name: a committed seed fails"; exit 1
fi
if ! "$fuzzer" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 -max_len=262144 \
      -print_final_stats=1 -artifact_prefix="$work/" "$work" "$corpus" > fuzz.log 2>&1; then
  tail -60 fuzz.log; echo "$name: FAILED, reproducer in $work"; exit 1
fi
grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|cov: " fuzz.log | tail -3
rm -rf "$work"
