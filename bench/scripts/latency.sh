#!/usr/bin/env bash
# Latency of plumbd from a scan's last point to its pose published (DESIGN.md §7), with the
# time each pipeline stage takes, for a 60 s VLP-16 vehicle drive and a 60 s OS1-64 handheld
# walk simulated by `plumb sim`, played over loopback DDS inside a private network namespace.
#
# usage: bench/scripts/latency.sh BUILD OUT [DURATION_S=60]
#   BUILD  build folder with bench/plumb and service/plumbd
#   OUT    folder for the bags, configs, logs, per-scan timing CSVs and latency.md
#   PLUMB_LATENCY_KEYSTORE=DIR  run with DDS Security: plumbd on DIR/enclaves/plumbd, the player
#          on DIR/enclaves/player (a keystore from scripts/make_keystore.sh)
# Besides latency, latency.md has plumbd's CPU time (user + system) over the run.
#
# Clocks. Everything is on the host's CLOCK_MONOTONIC (std::chrono::steady_clock), which every
# process reads alike. `plumb play --clouds-at-end --clock-out` publishes each IMU sample at its
# bag time and each cloud at the time of its last point (header stamp + largest point time),
# the way a driver does, and writes the mapping steady_t0_ns <-> bag_t0_ns. (The simulator's
# bags record a cloud at its header stamp, the scan START; played at record time a cloud would
# reach plumbd 100 ms before its last point exists.) The scan end in steady time is then
#   end_ns = steady_t0_ns + (stamp_ns - bag_t0_ns) / rate,  stamp_ns = the pose's stamp
# (the state time is the scan end), and latency = sent_ns - end_ns, where sent_ns is when the
# DDS writers returned from the odometry, tf and health writes (plumbd's service.timing_path).
set -euo pipefail

if [[ $# -lt 2 ]]; then
    sed -n '2,20p' "$0"
    exit 2
fi
BUILD=$(realpath "$1")
OUT=$(realpath -m "$2")
DURATION_S=${3:-60}
SRC=$(realpath "$(dirname "$0")/../..")
PLUMB=$BUILD/bench/plumb
PLUMBD=$BUILD/service/plumbd
for exe in "$PLUMB" "$PLUMBD"; do
    [[ -x $exe ]] || { echo "latency.sh: $exe not built" >&2; exit 1; }
done

# Own network namespace with only loopback, so the benchmark never touches a real network.
if [[ -z ${PLUMB_LATENCY_IN_NETNS:-} ]]; then
    exec unshare -n env PLUMB_LATENCY_IN_NETNS=1 "$0" "$@"
fi
ip link set lo up
export CYCLONEDDS_URI=file://$SRC/config/cyclonedds-loopback.xml
mkdir -p "$OUT"

echo "latency.sh: load before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) CPUs," \
    "net.core.rmem_max $(cat /proc/sys/net/core/rmem_max) B" | tee "$OUT/load.txt"

run_rig() {
    local name=$1 lidar=$2 motion=$3 scene=$4
    local bag=$OUT/$name.bag cfg=$OUT/$name.yaml
    if [[ ! -f $bag ]]; then
        "$PLUMB" sim --lidar "$lidar" --motion "$motion" --scene "$scene" \
            --duration-s "$DURATION_S" --seed 11 --out "$bag" > "$OUT/$name.sim.log"
    fi
    # The rig's shipped config in field mode, with the per-scan timing CSV (included, not
    # copied: the shipped configs include their parts by relative paths).
    {
        printf 'include: %s\n' "$SRC/config/$lidar.yaml"
        printf 'dds:\n    config_xml: %s\n    input_best_effort: false\n' \
            "$SRC/config/cyclonedds-loopback.xml"
        printf 'service:\n    status_period_s: 0\n    timing_path: %s\n' "$OUT/$name.timing.csv"
    } > "$cfg"
    local player=()
    if [[ -n ${PLUMB_LATENCY_KEYSTORE:-} ]]; then
        # Appended under the dds section above (the last section of the file).
        sed -i "/^dds:/a\\    security:\\n        enclave: $PLUMB_LATENCY_KEYSTORE/enclaves/plumbd" "$cfg"
        player=(--enclave "$PLUMB_LATENCY_KEYSTORE/enclaves/player")
    fi
    "$PLUMBD" --config "$cfg" > "$OUT/$name.plumbd.log" 2>&1 &
    local pid=$!
    local t0_s=$SECONDS
    "$PLUMB" play "$bag" --config "$cfg" "${player[@]}" --rate 1 --wait-readers 1 --wait-s 20 \
        --clouds-at-end --clock-out "$OUT/$name.clock" > "$OUT/$name.play.log" 2>&1
    sleep 1
    # plumbd's CPU seconds (utime + stime, fields 14 and 15 of /proc/PID/stat) and the wall time.
    awk -v hz="$(getconf CLK_TCK)" -v wall=$((SECONDS - t0_s)) \
        '{ printf "%.2f %d\n", ($14 + $15) / hz, wall }' "/proc/$pid/stat" > "$OUT/$name.cpu"
    kill -TERM "$pid"
    wait "$pid"
    echo "$name: $(tail -n 1 "$OUT/$name.plumbd.log")"
}

run_rig vlp16_vehicle vlp16 vehicle urban
run_rig os1-64_handheld os1-64 handheld campus

echo "latency.sh: load after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/load.txt"

/usr/bin/python3 - "$OUT" vlp16_vehicle os1-64_handheld <<'PY'
import csv, sys
out, names = sys.argv[1], sys.argv[2:]

def pct(v, q):
    v = sorted(v)
    if not v:
        return float("nan")
    pos = q * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (pos - lo) * (v[hi] - v[lo])

lines = []
# The target read two ways: the latency's p99 against 1.5 x the core time's p99 + 2 ms, and
# scan by scan, the share of scans whose latency is within 1.5 x their own core time + 2 ms.
lines.append("| rig | scans | latency p50 / p99 / max ms | core p50 / p99 ms | target 1.5 x core p99 + 2 ms | p99 within | scans within 1.5 x own core + 2 ms | plumbd CPU s / wall s |")
lines.append("|---|---|---|---|---|---|---|---|")
stage_lines = ["| rig | stage | p50 ms | p99 ms |", "|---|---|---|---|"]
for name in names:
    clock = dict(l.split() for l in open(f"{out}/{name}.clock"))
    t0, b0, rate = int(clock["steady_t0_ns"]), int(clock["bag_t0_ns"]), float(clock["rate"])
    rows = list(csv.DictReader(open(f"{out}/{name}.timing.csv")))
    # The first 100 scans are warm-up (DESIGN.md §6's runtime audit); corrected scans only.
    rows = [r for r in rows if r["status"] == "corrected"][100:]
    lat, core, own = [], [], 0
    stages = {k: [] for k in ["end -> reader receipt (the player's write and DDS delivery)",
                              "receipt -> decoded (decoding on the reader thread)",
                              "decoded -> in ring (preprocessing on the reader thread)",
                              "in ring -> taken by the estimator thread",
                              "end -> covering IMU received",
                              "taken/IMU -> estimator start (wait for the later of the two)",
                              "estimator (core time and the result's copy)",
                              "done -> publisher takes it",
                              "publisher -> DDS writes returned"]}
    for r in rows:
        # A plumbd older than the decoded_ns column stamped its receipt after decoding.
        r.setdefault("decoded_ns", r["arrival_ns"])
        end = t0 + (int(r["stamp_ns"]) - b0) / rate
        g = {k: int(r[k]) for k in ["arrival_ns", "decoded_ns", "queued_ns", "popped_ns",
                                    "trigger_arrival_ns", "trigger_ns", "done_ns", "publish_ns",
                                    "sent_ns"]}
        lat.append((g["sent_ns"] - end) * 1e-6)
        core.append(float(r["core_ms"]))
        own += lat[-1] <= 1.5 * core[-1] + 2.0
        start = max(g["popped_ns"], g["trigger_ns"])
        v = list(stages.values())
        v[0].append((g["arrival_ns"] - end) * 1e-6)
        v[1].append((g["decoded_ns"] - g["arrival_ns"]) * 1e-6)
        v[2].append((g["queued_ns"] - g["decoded_ns"]) * 1e-6)
        v[3].append((g["popped_ns"] - g["queued_ns"]) * 1e-6)
        v[4].append((g["trigger_arrival_ns"] - end) * 1e-6)
        v[5].append((start - max(g["popped_ns"], g["trigger_arrival_ns"])) * 1e-6)
        v[6].append((g["done_ns"] - start) * 1e-6)
        v[7].append((g["publish_ns"] - g["done_ns"]) * 1e-6)
        v[8].append((g["sent_ns"] - g["publish_ns"]) * 1e-6)
    target = 1.5 * pct(core, 0.99) + 2.0
    p99 = pct(lat, 0.99)
    lines.append(f"| {name} | {len(rows)} | {pct(lat,.5):.2f} / {p99:.2f} / {max(lat):.2f} | "
                 f"{pct(core,.5):.2f} / {pct(core,.99):.2f} | {target:.2f} | "
                 f"{'yes' if p99 <= target else 'no'} | {100.0 * own / max(len(rows), 1):.1f}% | "
                 f"{' / '.join(open(f'{out}/{name}.cpu').read().split())} |")
    for k, v in stages.items():
        stage_lines.append(f"| {name} | {k} | {pct(v,.5):.2f} | {pct(v,.99):.2f} |")
text = "\n".join(lines + [""] + stage_lines) + "\n"
open(f"{out}/latency.md", "w").write(text)
print(text)
PY
