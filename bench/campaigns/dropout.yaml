# Periodic LiDAR dropouts (DESIGN.md §1): whole scans removed G s every 20 s (IMU and ground
# truth untouched). The study saw FixG costs appear at 2-5 s gaps (vehicle 3 s: +93% RMSE_z,
# +120% ATE; handheld 5 s: +28% / +35%). The per-modifier tables compare fix_g with online.
#   plumb study bench/campaigns/dropout.yaml && plumb report results/dropout
name: dropout
suite: sim/core
output: results/dropout
layouts: [online, fix_g]
modifiers:
  clean: ""
  dropout_1_20: "--dropout 1/20"
  dropout_2_20: "--dropout 2/20"
  dropout_3_20: "--dropout 3/20"
  dropout_5_20: "--dropout 5/20"
contrasts:                       # how each gap length costs within a layout
  - {name: dropout_3_vs_clean, baseline: clean, treatment: dropout_3_20}
  - {name: dropout_5_vs_clean, baseline: clean, treatment: dropout_5_20}
replay_args: "--no-timing"
workers: 2
