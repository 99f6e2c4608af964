# The study's nominal experiment (DESIGN.md §1): the 2x2 state-layout factorial (gravity and
# accelerometer bias each online or fixed) under continuous LiDAR correction.
# Run from the repository root after `plumb sim --suite core --out sim/core`:
#   plumb study bench/campaigns/factorial.yaml && plumb report results/factorial
# The report gives TOST of each layout against online on ATE and RMSE_z (5% and 2% margins)
# and the interaction I = FixG+Ba - FixG - FixBa + Online (Wilcoxon signed-rank).
name: factorial
suite: sim/core                  # directory with suite.csv (configs in it are repo-relative)
output: results/factorial
layouts: [online, fix_g, fix_ba, fix_g_ba]
modifiers:
  clean: ""                      # continuous correction: every scan delivered
replay_args: "--no-timing"       # accuracy only; byte-identical scans.csv across re-runs
repeats: 1                       # the replay is deterministic; repeats only cost time
workers: 2
mode: parallel
