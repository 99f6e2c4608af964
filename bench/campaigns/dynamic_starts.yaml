# Dynamic starts (DESIGN.md §1): the replay begins T s into the bag (--start-offset-s), so the
# estimator initialises while the platform moves. The study saw the fixed-bias variants (FixBa,
# FixG+Ba) diverge at some dynamic starts: the outcome tables count the resets (R) per layout,
# and each start's table gives every layout against online.
# One vehicle, one handheld and one quadruped sequence, all longer than the latest start + 60 s.
#   plumb study bench/campaigns/dynamic_starts.yaml && plumb report results/dynamic_starts
name: dynamic_starts
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static, quadruped_campus_vlp16_static]
output: results/dynamic_starts
layouts: [online, fix_g, fix_ba, fix_g_ba]
modifiers:
  start_0: ""                      # the recorded start (static for these sequences)
  start_7: "--start-offset-s 7"
  start_15: "--start-offset-s 15"
  start_30: "--start-offset-s 30"
replay_args: "--no-timing"
workers: 2
