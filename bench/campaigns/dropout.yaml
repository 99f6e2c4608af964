# Periodic LiDAR dropouts (DESIGN.md §1): whole scans removed G s every 20 s (IMU and ground
# truth untouched). The study saw FixG costs appear at 2-5 s gaps (vehicle 3 s: +93% RMSE_z,
# +120% ATE; handheld 5 s: +28% / +35%). The per-modifier tables compare fix_g with online.
# The windows are the last G s of each 20 s period (the study's rule, --dropout-legacy), so the
# initialisation and the map's first scans are never removed.
#   plumb study bench/campaigns/dropout.yaml && plumb report results/dropout
name: dropout
suite: sim/core
output: results/dropout
layouts: [online, fix_g]
modifiers:
  clean: ""
  last_1_20: "--dropout 1/20 --dropout-legacy"
  last_2_20: "--dropout 2/20 --dropout-legacy"
  last_3_20: "--dropout 3/20 --dropout-legacy"
  last_5_20: "--dropout 5/20 --dropout-legacy"
contrasts:                       # how each gap length costs within a layout
  - {name: dropout_3_vs_clean, baseline: clean, treatment: last_3_20}
  - {name: dropout_5_vs_clean, baseline: clean, treatment: last_5_20}
replay_args: "--no-timing"
workers: 2
