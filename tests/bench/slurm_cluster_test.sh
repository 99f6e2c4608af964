#!/usr/bin/env bash
# A campaign through a real single-node Slurm (munged, slurmctld and slurmd started here by
# scripts/slurm_local.sh, as root, no systemd): 3 short simulated sequences x 2 layouts run as
# a job array, gathered and reported, and compared with the local runner's results
# (trajectories byte-identical, admission identical, report identical but for its results
# path). Then a second submission where one task is cancelled (scancel) and another's replay
# killed mid-run: gather reports both with their first error line, `plumb study resubmit`
# submits only those two, and the campaign completes with the same results. Last, a serial
# (timing) campaign: one exclusive job that waits for the timing lock, runs in order and whose
# audit names the node. Fails, never skips, when the Slurm packages are missing.
#
# usage: slurm_cluster_test.sh PLUMB_BINARY SOURCE_DIR
set -euo pipefail

plumb="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$(cd "$2" && pwd)"
cluster="$src/scripts/slurm_local.sh"
work="$(mktemp -d /tmp/plumb_slurm_test.XXXXXX)"
state="$work/slurm-state"
t0=$(date +%s)

fail() {
    echo "FAIL: $*" >&2
    exit 1
}
step() { echo "[$(($(date +%s) - t0)) s] $*"; }

cleanup() {
    local rc=$?
    if [ $rc -ne 0 ] && [ -f "$state/slurm.conf" ]; then
        echo "---- diagnostics" >&2
        "$cluster" diag "$state" || true
        for f in "$work"/camp/results/*/slurm/*.log; do
            [ -f "$f" ] && { echo "---- $f" >&2; tail -n 20 "$f" >&2; }
        done
    fi
    if [ -f "$state/slurm.conf" ]; then
        SLURM_CONF="$state/slurm.conf" scancel --name=plumb-slurmtest >/dev/null 2>&1 || true
        SLURM_CONF="$state/slurm.conf" scancel --name=plumb-slurmtiming >/dev/null 2>&1 || true
    fi
    "$cluster" stop "$state" || true
    if [ $rc -eq 0 ]; then rm -rf "$work"; else echo "kept $work for inspection" >&2; fi
    exit $rc
}
trap cleanup EXIT
trap 'exit 143' TERM INT  # a ctest timeout still stops the daemons (through the EXIT trap)

# The packages scripts/setup.sh installs; their absence is a failure, not a skip.
for b in munged mungekey slurmctld slurmd sbatch squeue scontrol scancel sinfo flock; do
    command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] ||
        fail "$b not found: apt-get install munge slurmctld slurmd slurm-client (scripts/setup.sh)"
done
[ "$(id -u)" -eq 0 ] || fail "needs root: slurmd runs the jobs (CI runs ctest as root)"
[ -x "$plumb" ] || fail "no plumb binary at $plumb"

# Waits up to $1 s for the command after it; fails with $2 otherwise.
wait_until() {
    local limit="$1" what="$2"
    shift 2
    local n=0
    until "$@"; do
        n=$((n + 1))
        [ $n -le $((limit * 20)) ] || fail "timed out after ${limit} s waiting for $what"
        sleep 0.05
    done
}
# `sbatch SCRIPT` as the README gives it; prints the job id from "Submitted batch job N".
submit() {
    local out
    out=$(sbatch "$1") || fail "sbatch $1: $out"
    echo "$out" >&2
    sed -n 's/^Submitted batch job \([0-9]*\)$/\1/p' <<<"$out"
}
queue_empty() { ! squeue -h -j "$1" 2>/dev/null | grep -q .; }
job_running() { grep -q '"status": "running"' "$1/job.json" 2>/dev/null; }
task_state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }

step "simulating 3 sequences"
mkdir -p "$work/camp"
cd "$work/camp"
"$plumb" sim --scene hall --motion handheld --duration-s 5 --seed 1 --out s1.bag >/dev/null
"$plumb" sim --scene hall --motion handheld --duration-s 5 --seed 2 --out s2.bag >/dev/null
# Long enough (a few seconds of replay) to be cancelled and killed while it runs.
"$plumb" sim --scene urban --motion vehicle --duration-s 25 --seed 3 --out s3.bag >/dev/null
cat >camp.yaml <<YAML
name: slurmtest
output: results/slurm
sequences:
  - {name: s1, bag: s1.bag, gt: s1.gt.tum, config: $src/config/vlp16.yaml}
  - {name: s2, bag: s2.bag, gt: s2.gt.tum, config: $src/config/vlp16.yaml}
  - {name: s3, bag: s3.bag, gt: s3.gt.tum, config: $src/config/vlp16.yaml}
layouts: [online, fix_g]
replay_args: "--no-timing"
workers: 2
YAML

step "local run (the reference)"
"$plumb" study camp.yaml --workers 2 --out results/local >local.log ||
    { cat local.log; fail "local run failed"; }
"$plumb" study report results/local --no-plots >/dev/null

# Same results as the local run: trajectories byte for byte, the admission, the report but
# for the line naming the results directory, and the report's data files.
same_as_local() {
    local dir="$1"
    local n=0
    for f in results/local/*/trajectory.tum; do
        local rel="${f#results/local/}"
        cmp -s "$f" "$dir/$rel" || fail "$dir/$rel differs from the local run's"
        n=$((n + 1))
    done
    [ $n -eq 6 ] || fail "expected 6 local trajectories, found $n"
    cmp -s results/local/admission.json "$dir/admission.json" ||
        { diff results/local/admission.json "$dir/admission.json" >&2 || true; fail "$dir admission differs"; }
    "$plumb" study report "$dir" --no-plots >/dev/null
    diff <(grep -v '^Results: `' results/local/report/report.md) \
        <(grep -v '^Results: `' "$dir/report/report.md") >&2 || fail "$dir report differs"
    for f in results/local/report/*.csv; do
        cmp -s "$f" "$dir/report/$(basename "$f")" || fail "$dir/report/$(basename "$f") differs"
    done
}

step "starting slurm"
"$cluster" start "$state"
export SLURM_CONF="$state/slurm.conf"

step "submission 1: the whole array"
# The README's commands, from another directory: every path in the script is absolute.
"$plumb" study camp.yaml --slurm lab.sh
[ -d results/slurm/slurm ] || fail "the log folder was not made before submission"
grep -q "^#SBATCH --chdir=$work/camp\$" lab.sh || fail "no --chdir to the campaign root"
grep -q '^#SBATCH --array=0-5%2$' lab.sh || fail "array throttle is not --workers/workers"
job=$(cd / && submit "$work/camp/lab.sh")
wait_until 120 "array $job" queue_empty "$job"
"$plumb" study gather results/slurm || fail "gather after a clean array failed"
for i in 0 1 2 3 4 5; do
    [ "$(task_state "${job}_$i")" = COMPLETED ] || fail "task ${job}_$i is $(task_state "${job}_$i")"
done
same_as_local results/slurm
step "submission 1 matches the local run"

step "submission 2: cancel one task, kill another's replay"
"$plumb" study camp.yaml --slurm lab2.sh --out results/slurm2 --workers 1
job=$(submit lab2.sh)
victim_cancel=results/slurm2/s3__clean__online__r0  # index 2
victim_kill=results/slurm2/s3__clean__fix_g__r0     # index 5
wait_until 60 "task 2 to run" job_running "$victim_cancel"
scancel "${job}_2"
wait_until 60 "task 5 to run" job_running "$victim_kill"
pid=$(sed -n 's/.*"pid": \([0-9]*\).*/\1/p' "$victim_kill/job.json")
[ -n "$pid" ] || fail "no replay pid in $victim_kill/job.json"
kill -KILL "$pid"
wait_until 120 "array $job" queue_empty "$job"
[ "$(task_state "${job}_2")" = CANCELLED ] || fail "task 2 is $(task_state "${job}_2"), not CANCELLED"
[ "$(task_state "${job}_5")" = FAILED ] || fail "task 5 is $(task_state "${job}_5"), not FAILED"
for i in 0 1 3 4; do
    [ "$(task_state "${job}_$i")" = COMPLETED ] || fail "task ${job}_$i is $(task_state "${job}_$i")"
done
if "$plumb" study gather results/slurm2 >gather2.log; then
    cat gather2.log
    fail "gather succeeded with two jobs missing"
fi
cat gather2.log
grep -q "4 of 6 jobs done, 2 failed" gather2.log || fail "gather does not count 2 failed jobs"
"$plumb" study report results/slurm2 --no-plots >/dev/null
grep -q "^- s3__clean__online__r0: no manifest (job failed: .*SIGTERM\|^- s3__clean__online__r0: no manifest (job failed: interrupted" \
    results/slurm2/report/report.md || fail "report does not say why task 2 failed"
grep -q "^- s3__clean__fix_g__r0: no manifest (job failed: killed by signal 9" \
    results/slurm2/report/report.md || fail "report does not say task 5 was killed"

step "resubmit: only the two failed jobs"
"$plumb" study resubmit results/slurm2 --workers 2 | tee resubmit.log
grep -q '^#SBATCH --array=2,5%2$' results/slurm2/slurm/resubmit-1.sh ||
    fail "resubmit does not hold exactly jobs 2 and 5"
job=$(sed -n 's/^Submitted batch job \([0-9]*\)$/\1/p' resubmit.log)
[ -n "$job" ] || fail "resubmit did not submit"
wait_until 120 "array $job" queue_empty "$job"
"$plumb" study gather results/slurm2 || fail "gather after the resubmission failed"
# Every attempt keeps its own log.
[ "$(ls "$victim_kill"/replay.*.log | wc -l)" -eq 2 ] || fail "the killed job's first log is gone"
same_as_local results/slurm2
"$plumb" study resubmit results/slurm2 | grep -q "nothing to submit" ||
    fail "resubmit of a complete campaign submitted something"
step "submission 2 completes with identical results"

step "serial (timing) campaign: one node, in order, timing lock"
cat >timing.yaml <<YAML
name: slurmtiming
output: results/timing
sequences:
  - {name: s1, bag: s1.bag, gt: s1.gt.tum, config: $src/config/vlp16.yaml}
  - {name: s3, bag: s3.bag, gt: s3.gt.tum, config: $src/config/vlp16.yaml}
layouts: [online, fix_g]
mode: serial
order: alternating
lock: $work/timing.lock
YAML
"$plumb" study timing.yaml --slurm timing.sh
grep -q '^#SBATCH --exclusive$' timing.sh && grep -q '^#SBATCH --nodes=1$' timing.sh ||
    fail "serial script is not one exclusive node"
grep -q -- '--array' timing.sh && fail "serial script must not be an array"
# Hold the timing lock: the job starts on the node but must not run a replay until released.
flock "$work/timing.lock" sleep 3 &
holder=$!
sleep 0.3
job=$(submit timing.sh)
sleep 2
if ls results/timing/*/job.json >/dev/null 2>&1; then fail "a timing job ran while the lock was held"; fi
wait "$holder"
wait_until 120 "timing job $job" queue_empty "$job"
[ "$(task_state "$job")" = COMPLETED ] || fail "timing job is $(task_state "$job")"
"$plumb" study gather results/timing >/dev/null || fail "gather of the timing campaign failed"
order=$(grep -o '^[a-z0-9_]*__clean__[a-z_]*__r0: running' "results/timing/slurm/$job.log" |
    sed 's/: running//' | tr '\n' ' ')
want=$(cut -d, -f1 results/timing/jobs.csv | tail -n +2 | tr '\n' ' ')
[ "$order" = "$want" ] || fail "timing jobs ran as '$order', planned '$want'"
"$plumb" study audit results/timing >audit.log || { cat audit.log; fail "audit failed"; }
grep -q "^node(s): $(hostname -s)\$" audit.log || { cat audit.log; fail "audit does not name the node"; }
step "serial campaign ran in order on $(hostname -s) under the lock"
step "PASS"
