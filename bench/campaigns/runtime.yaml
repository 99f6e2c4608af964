# Runtime audit (DESIGN.md §1, §6): online (A) against fix_g (B), serial so runs never share
# the machine (an exclusive flock on `lock` also keeps two timing campaigns apart), in
# alternating order (A B, B A, ...) so slow drift of the host hits both layouts alike.
#   plumb study bench/campaigns/runtime.yaml && plumb study audit results/runtime
#   plumb report results/runtime     (the same audit as tables: per run, per layout, per pair)
# The audit excludes the first 100 scans and reports per-scan medians, the matching and algebra
# shares of core time, and the paired median difference B - A.
name: runtime
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static]  # §7's VLP-16 budget
output: results/runtime
layouts: [online, fix_g]
modifiers:
  clean: ""
repeats: 4                       # two A-B and two B-A pairs per sequence
mode: serial
order: alternating
lock: /tmp/plumb-study-timing.lock
