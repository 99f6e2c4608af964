#!/usr/bin/env bash
# The matched 23D->21D switch experiment of issue 5 (DESIGN.md §1, §3): on a vehicle and a
# handheld simulated sequence (3 seeds each), replay Online and Online-switched-at-T under clean
# input and under dropouts of 3 s and 5 s every 20 s, and report the interaction
#   I = (switched - online | dropout) - (switched - online | clean)
# for RMSE_z and ATE in metres, per seed and as the mean over seeds. A run with a reset (outcome
# R) has no accuracy value and is shown, never dropped.
# Usage: bench/scripts/matched_experiment.sh PLUMB_BINARY OUT_DIR [switch_s=30] [duration_s=120]
#        [seeds="1 2 3"] [conditioning=conditioned]
set -euo pipefail
plumb="$1"; out="$2"; t_switch="${3:-30}"; duration="${4:-120}"; seeds="${5:-1 2 3}"
conditioning="${6:-conditioned}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$out/bags" "$out/runs"
# The first dropout window opens after the switch, so both arms share the history up to T.
offset=$(( t_switch + 5 ))
for seq in vehicle:urban handheld:hall; do
    motion="${seq%%:*}"; scene="${seq##*:}"
    for seed in $seeds; do
        bag="$out/bags/${motion}_${scene}_s${seed}.bag"
        [ -f "$bag" ] || "$plumb" sim --scene "$scene" --motion "$motion" --lidar vlp16 \
            --duration-s "$duration" --seed "$seed" --out "$bag" > "$out/bags/${motion}_s${seed}.log" 2>&1
        for cond in clean 3 5; do
            drop=(); [ "$cond" = clean ] || drop=(--dropout "$cond/20@$offset")
            for arm in online switched; do
                sw=(); [ "$arm" = online ] || sw=(--switch "at_time_s=$t_switch" --conditioning "$conditioning")
                run="$out/runs/${motion}_s${seed}_${cond}_${arm}"
                "$plumb" replay "$bag" --config "$here/config/vlp16.yaml" --out "$run" \
                    --no-progress "${drop[@]}" "${sw[@]}" > "$run.log" 2>&1 || true
            done
        done
    done
done
/usr/bin/python3 - "$out" $seeds <<'PY'
import json, os, sys, math
out, seeds = sys.argv[1], sys.argv[2:]
def metric(run, key):
    m = os.path.join(out, "runs", run, "manifest.json")
    if not os.path.exists(m): return float("nan"), "missing"
    j = json.load(open(m))
    return j.get("eval", {}).get(key, float("nan")), j["outcome"]
rows = []
print("%-9s %-5s %-6s | %9s %9s %9s %9s | %9s %9s %9s %9s" % ("sequence", "seed", "drop",
      "ate_on", "ate_sw", "rz_on", "rz_sw", "d_ate", "d_rmse_z", "I_ate", "I_rmse_z"))
summary = {}
for motion in ("vehicle", "handheld"):
    for seed in seeds:
        base = {}
        for cond in ("clean", "3", "5"):
            r = {}
            for arm in ("online", "switched"):
                run = "%s_s%s_%s_%s" % (motion, seed, cond, arm)
                r[arm] = {k: metric(run, k) for k in ("ate_rmse_m", "rmse_z_m")}
            d = {k: r["switched"][k][0] - r["online"][k][0] for k in ("ate_rmse_m", "rmse_z_m")}
            if cond == "clean": base = d
            inter = {k: d[k] - base[k] for k in d}
            flags = ",".join(sorted({v[1] for a in r.values() for v in a.values()} - {"ok"}))
            print("%-9s %-5s %-6s | %9.3f %9.3f %9.3f %9.3f | %+9.3f %+9.3f %+9.3f %+9.3f %s" % (
                motion, seed, cond, r["online"]["ate_rmse_m"][0], r["switched"]["ate_rmse_m"][0],
                r["online"]["rmse_z_m"][0], r["switched"]["rmse_z_m"][0], d["ate_rmse_m"],
                d["rmse_z_m"], inter["ate_rmse_m"], inter["rmse_z_m"], flags))
            if cond != "clean":
                summary.setdefault((motion, cond), []).append(inter)
            rows.append(dict(sequence=motion, seed=seed, dropout=cond,
                             ate_online=r["online"]["ate_rmse_m"][0],
                             ate_switched=r["switched"]["ate_rmse_m"][0],
                             rmse_z_online=r["online"]["rmse_z_m"][0],
                             rmse_z_switched=r["switched"]["rmse_z_m"][0],
                             interaction_ate=inter["ate_rmse_m"],
                             interaction_rmse_z=inter["rmse_z_m"], flags=flags))
print("\nmean interaction over seeds (m): switched-online under dropout minus under clean")
for (motion, cond), v in summary.items():
    f = [x for x in v if not math.isnan(x["ate_rmse_m"])]
    n = len(f)
    ma = sum(x["ate_rmse_m"] for x in f) / n if n else float("nan")
    mz = sum(x["rmse_z_m"] for x in f) / n if n else float("nan")
    print("  %-9s %s s/20 s: I_ATE %+8.3f m, I_RMSE_z %+8.3f m (n=%d)" % (motion, cond, ma, mz, n))
import csv
with open(os.path.join(out, "matched.csv"), "w") as fh:
    w = csv.DictWriter(fh, fieldnames=list(rows[0].keys())); w.writeheader(); w.writerows(rows)
PY
