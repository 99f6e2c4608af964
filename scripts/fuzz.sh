#!/usr/bin/env bash
# libFuzzer targets (tests/fuzz): build them, regenerate the seed corpus, run a campaign.
#   scripts/fuzz.sh build              configure and build build-fuzz/ (clang, ASan, UBSan)
#   scripts/fuzz.sh ci                 build, then ctest: each target replays its committed
#                                      seeds and fuzzes for PLUMB_FUZZ_TEST_SECONDS (10 s)
#   scripts/fuzz.sh corpus             rewrite tests/fuzz/corpus/ with make_corpus
#   scripts/fuzz.sh run SECONDS [T..]  fuzz each target (all by default) for SECONDS, as many
#                                      at once as there are CPUs, keeping each target's corpus
#                                      in build-fuzz/campaign/T between runs; prints a table
#                                      of executions, coverage (edges), features and crashes
#   scripts/fuzz.sh run-cpu CPU_SECONDS [T..]
#                                      the same, but each target runs at nice 19 until its
#                                      process has used CPU_SECONDS of CPU time (user + system),
#                                      so a campaign can share the machine and still count
#                                      CPU-hours; each run appends a line to
#                                      build-fuzz/campaign/T/ledger.tsv. Stop it with
#                                      `scripts/fuzz.sh stop`, never pause it (SIGSTOP):
#                                      libFuzzer's -timeout is wall clock, and a paused unit
#                                      comes back as a false timeout
#   scripts/fuzz.sh stop               ends a run-cpu campaign within seconds: each running
#                                      target stops as if its budget were spent and its CPU
#                                      time so far goes into its ledger; no target starts
#                                      until build-fuzz/campaign/STOP is removed
#   scripts/fuzz.sh ledger [T..]       per target: runs, CPU seconds, executions and crashes
#                                      summed over its ledger, and its latest coverage
# PLUMB_FUZZ_BUILD overrides the build folder; PLUMB_FUZZ_SKIP_BUILD=1 uses the targets already
# built there (a copy of the binaries, so that a rebuild cannot replace them mid-campaign).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_FUZZ_BUILD:-$here/build-fuzz}"
targets_all=(pointcloud2 livox imu can bag mcap config dds trajectory estimator)

# The build has debug info (for ASan's stack traces), and ccache then hashes the build folder
# by default; without that, clones at the same depth share the cache (a cached object's debug
# info then names the folder it was first compiled in; file and line are still right).
export CCACHE_NOHASHDIR=true

configure_and_build() {
  if [ "${PLUMB_FUZZ_SKIP_BUILD:-0}" = 1 ]; then return 0; fi
  # -O1: what libFuzzer recommends, and Eigen-heavy files compile in a fraction of -O2 time.
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DPLUMB_BUILD_FUZZ=ON \
    -DPLUMB_BUILD_TESTS=OFF -DPLUMB_BUILD_BENCH=OFF -DPLUMB_BUILD_BENCHMARKS=OFF \
    -DPython3_EXECUTABLE=/usr/bin/python3 > /dev/null
  # Only the fuzz targets and what they link: not plumbd or the tools.
  cmake --build "$build" --parallel "$(nproc)" --target plumb_fuzz
}

# FUZZ_ARGS: the options and corpus folders of target $1 whose campaign folder is $2 (its own
# corpus first, where new units go, then the committed seeds and regressions).
fuzz_args() {
  local t="$1" dir="$2"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  FUZZ_ARGS=(-timeout=20 -rss_limit_mb=2560 -max_len=262144 -print_final_stats=1
    -artifact_prefix="$dir/artifacts/" "$dir/corpus" "$here/tests/fuzz/corpus/$t")
  if [ -d "$here/tests/fuzz/regressions/$t" ]; then
    FUZZ_ARGS+=("$here/tests/fuzz/regressions/$t")
  fi
}

# EXECS, RATE, COV, FT: executions, executions per second, edges and features in libFuzzer log $1.
# Empty where the log has none (a target that failed to start): never an error under set -e.
log_stats() {
  EXECS=$(grep -m1 '^stat::number_of_executed_units' "$1" | awk '{print $2}' || true)
  RATE=$(grep -m1 '^stat::average_exec_per_sec' "$1" | awk '{print $2}' || true)
  COV=$(grep -oE 'cov: [0-9]+' "$1" | tail -1 | awk '{print $2}' || true)
  FT=$(grep -oE 'ft: [0-9]+' "$1" | tail -1 | awk '{print $2}' || true)
}

case "${1:-}" in
  build) configure_and_build ;;
  ci)
    configure_and_build
    ctest --test-dir "$build" --output-on-failure -j "$(nproc)" -L fuzz
    ;;
  corpus)
    configure_and_build
    rm -rf "$here/tests/fuzz/corpus"
    "$build/fuzz/make_corpus" "$here/tests/fuzz/corpus"
    ;;
  run)
    seconds="${2:?usage: scripts/fuzz.sh run SECONDS [TARGET...]}"
    shift 2
    targets=("$@")
    [ ${#targets[@]} -gt 0 ] || targets=("${targets_all[@]}")
    configure_and_build
    mkdir -p "$build/campaign"
    run_one() {
      local t="$1" dir="$build/campaign/$1"
      fuzz_args "$t" "$dir"
      (cd "$dir" && "$build/fuzz/${t}_fuzz" -max_total_time="$seconds" "${FUZZ_ARGS[@]}" \
        > "$dir/last.log" 2>&1) || true
    }
    running=0
    for t in "${targets[@]}"; do
      run_one "$t" &
      running=$((running + 1))
      if [ "$running" -ge "$(nproc)" ]; then wait -n; running=$((running - 1)); fi
    done
    wait
    printf "%-12s %12s %8s %8s %8s %7s\n" target execs exec/s edges features crashes
    for t in "${targets[@]}"; do
      dir="$build/campaign/$t"
      log_stats "$dir/last.log"
      crashes=$(find "$dir/artifacts" -type f | wc -l)
      printf "%-12s %12s %8s %8s %8s %7s\n" "$t" "${EXECS:-?}" "${RATE:-?}" "${COV:-?}" \
        "${FT:-?}" "$crashes"
    done
    ;;
  run-cpu)
    budget="${2:?usage: scripts/fuzz.sh run-cpu CPU_SECONDS [TARGET...]}"
    shift 2
    targets=("$@")
    [ ${#targets[@]} -gt 0 ] || targets=("${targets_all[@]}")
    configure_and_build
    mkdir -p "$build/campaign"
    stop_file="$build/campaign/STOP"
    ticks="$(getconf CLK_TCK)"
    # PLUMB_FUZZ_COMMIT names the commit the targets were built from when it is not HEAD.
    commit="${PLUMB_FUZZ_COMMIT:-$(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo unknown)}"
    run_one_cpu() {
      local t="$1" dir="$build/campaign/$1" pid used=0 start_s
      fuzz_args "$t" "$dir"
      start_s=$(date +%s)
      (cd "$dir" && exec nice -n 19 "$build/fuzz/${t}_fuzz" -max_total_time=1000000 \
        "${FUZZ_ARGS[@]}" > "$dir/last.log" 2>&1) &
      pid=$!
      # The subshell execs the fuzzer, so $pid is the fuzzer itself: fields 14 and 15 of its
      # /proc stat are its user and system time in clock ticks.
      while kill -0 "$pid" 2> /dev/null; do
        used=$(awk -v tck="$ticks" '{print int(($14 + $15) / tck)}' "/proc/$pid/stat" 2> /dev/null \
          || echo "$used")
        if [ "$used" -ge "$budget" ] || [ -e "$stop_file" ]; then
          kill -INT "$pid" 2> /dev/null || true
          break
        fi
        sleep 5
      done
      wait "$pid" 2> /dev/null || true
      local crashes
      log_stats "$dir/last.log"
      crashes=$(grep -cE 'Test unit written to .*/(crash|timeout|oom|leak)-' "$dir/last.log" || true)
      [ -f "$dir/ledger.tsv" ] || printf "date\tcommit\tcpu_s\twall_s\texecs\tcov\tft\tcrashes\n" > "$dir/ledger.tsv"
      printf "%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n" "$(date -u +%FT%TZ)" "$commit" "$used" \
        "$(( $(date +%s) - start_s ))" "${EXECS:-0}" "${COV:-?}" "${FT:-?}" "${crashes:-0}" \
        >> "$dir/ledger.tsv"
    }
    running=0
    for t in "${targets[@]}"; do
      if [ -e "$stop_file" ]; then
        echo "fuzz.sh: stop requested ($stop_file); not starting $t"
        continue
      fi
      run_one_cpu "$t" &
      running=$((running + 1))
      if [ "$running" -ge "$(nproc)" ]; then wait -n; running=$((running - 1)); fi
    done
    wait
    "$0" ledger "${targets[@]}"
    ;;
  stop)
    mkdir -p "$build/campaign"
    touch "$build/campaign/STOP"
    echo "fuzz.sh: running run-cpu targets stop within 5 s and record their CPU time;" \
      "rm $build/campaign/STOP before the next campaign"
    ;;
  ledger)
    shift
    targets=("$@")
    [ ${#targets[@]} -gt 0 ] || targets=("${targets_all[@]}")
    printf "%-12s %5s %9s %8s %13s %8s %8s %7s\n" target runs cpu_s cpu_h execs edges features crashes
    for t in "${targets[@]}"; do
      f="$build/campaign/$t/ledger.tsv"
      [ -f "$f" ] || { printf "%-12s %5s\n" "$t" 0; continue; }
      awk -F'\t' -v t="$t" 'NR > 1 { runs++; cpu += $3; ex += $5; cr += $8; cov = $6; ft = $7 }
        END { printf "%-12s %5d %9d %8.2f %13d %8s %8s %7d\n", t, runs, cpu, cpu / 3600, ex, cov, ft, cr }' "$f"
    done
    ;;
  *)
    sed -n 2,26p "${BASH_SOURCE[0]}"
    exit 2
    ;;
esac
