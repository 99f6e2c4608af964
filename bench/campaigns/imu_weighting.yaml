# IMU weighting (issue 6): the IMU noise densities and bias random walks scaled together by
# 0.01 / 0.1 / 1 / 10 (estimator.noise.imu_scale), under continuous correction and under 5 s
# dropouts every 20 s. Whether FixG's cost depends on how much the filter trusts the IMU: each
# modifier's table gives fix_g against online, the contrasts each weighting against 1 within a
# layout.
#   plumb study bench/campaigns/imu_weighting.yaml && plumb report results/imu_weighting
name: imu_weighting
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static]
output: results/imu_weighting
layouts: [online, fix_g]
modifiers:
  imu_0.01: "--set estimator.noise.imu_scale=0.01"
  imu_0.1: "--set estimator.noise.imu_scale=0.1"
  imu_1: ""                        # the configured noise: the nominal cell
  imu_10: "--set estimator.noise.imu_scale=10"
  imu_0.01_5_20: "--dropout 5/20 --set estimator.noise.imu_scale=0.01"
  imu_0.1_5_20: "--dropout 5/20 --set estimator.noise.imu_scale=0.1"
  imu_1_5_20: "--dropout 5/20"
  imu_10_5_20: "--dropout 5/20 --set estimator.noise.imu_scale=10"
contrasts:
  - {name: imu_0.01_vs_1, baseline: imu_1, treatment: imu_0.01}
  - {name: imu_10_vs_1, baseline: imu_1, treatment: imu_10}
  - {name: imu_0.01_vs_1_5_20, baseline: imu_1_5_20, treatment: imu_0.01_5_20}
  - {name: imu_10_vs_1_5_20, baseline: imu_1_5_20, treatment: imu_10_5_20}
replay_args: "--no-timing"
workers: 2
