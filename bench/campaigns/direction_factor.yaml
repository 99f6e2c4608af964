# The gravity-direction factor (DESIGN.md §1, §2): a same-IMU measurement of the gravity
# direction at each accepted correction, sigma 0.5 / 2 / 5 deg, under 5 s LiDAR dropouts every
# 20 s, with gravity online and fixed. The study found it is not a z-drift remedy. The report's
# direction-factor table gives each sigma against `last_5_20` (same flags, no factor) within
# each layout; each modifier's own table gives fix_g against online.
# One vehicle and one handheld sequence (suite_sequences) keep it short; drop the filter for
# the whole population. Run from the repository root after `plumb sim --suite core --out sim/core`:
#   plumb study bench/campaigns/direction_factor.yaml && plumb report results/direction_factor
name: direction_factor
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static]
output: results/direction_factor
layouts: [online, fix_g]
modifiers:
  last_5_20: "--dropout 5/20 --dropout-legacy"   # the reference: the same dropouts without the factor
  dirfac_0.5_last5_20: "--dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=0.5"
  dirfac_2_last5_20: "--dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=2"
  dirfac_5_last5_20: "--dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=5"
replay_args: "--no-timing"
workers: 2
