# Weak geometry (DESIGN.md §1): a 20 m range cap and a +-60 deg field of view keep the update
# rhythm; the study found no FixG penalty. Clean runs are the within-layout reference.
#   plumb study bench/campaigns/range_fov.yaml && plumb report results/range_fov
name: range_fov
suite: sim/core
output: results/range_fov
layouts: [online, fix_g]
modifiers:
  clean: ""
  range_20: "--range-cap 20"     # keep |p| < 20 m in the sensor frame
  fov_60: "--fov-deg 60"         # keep |azimuth| < 60 deg
contrasts:                       # the cost of the weak geometry within each layout
  - {name: range_20_vs_clean, baseline: clean, treatment: range_20}
  - {name: fov_60_vs_clean, baseline: clean, treatment: fov_60}
replay_args: "--no-timing"
workers: 2
