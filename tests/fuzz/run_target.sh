#!/usr/bin/env bash
# One fuzz target's ctest entry: replay every committed seed and every regression input (the
# crashes found so far), then fuzz for SECONDS from them. New inputs go to a scratch folder,
# never into the committed corpus. Fails on any crash, leak, timeout or sanitizer report; the
# reproducer is left in the scratch folder and named. The mutation seed is fixed
# (PLUMB_FUZZ_SEED, default 1), so runs mostly repeat the same inputs (libFuzzer's comparison
# feedback still varies with address layout); long campaigns (scripts/fuzz.sh run) use random
# seeds.
# Usage: run_target.sh FUZZER CORPUS_DIR REGRESSION_DIR SECONDS
set -euo pipefail
fuzzer="$1" corpus="$2" regressions="$3" seconds="$4"
dirs=("$corpus")
[ -d "$regressions" ] && dirs+=("$regressions")
name="$(basename "$fuzzer")"
work="$(mktemp -d "/tmp/plumb_${name}_XXXXXX")"
[ -d "$corpus" ] && [ -n "$(ls -A "$corpus")" ] || { echo "no seed corpus in $corpus"; exit 1; }
echo "$name: $(ls "${dirs[@]}" | wc -l) seeds and regressions, then ${seconds} s of fuzzing (scratch $work)"
cd "$work"
if ! "$fuzzer" -runs=0 "${dirs[@]}" > replay.log 2>&1; then
  tail -40 replay.log; echo "$name: a committed seed fails"; exit 1
fi
if ! "$fuzzer" -seed="${PLUMB_FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 -max_len=262144 \
      -print_final_stats=1 -artifact_prefix="$work/" "$work" "${dirs[@]}" > fuzz.log 2>&1; then
  tail -60 fuzz.log; echo "$name: FAILED, reproducer in $work"; exit 1
fi
grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|cov: " fuzz.log | tail -3
rm -rf "$work"
