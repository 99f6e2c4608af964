# The gravity-direction factor in the keyframe smoother (issue 20; docs/design.md 5.8, 5.9): the
# same design as direction_factor.yaml (sigma 0.5 / 2 / 5 deg, 5 s LiDAR dropouts every 20 s,
# gravity online and fixed), with estimator.kind: smoother in every cell. In the smoother the
# factor is B(d)^T R_k^T g / |g| against the AHRS down direction at each keyframe of the window;
# its residual after each keyframe solve is scans.csv's dir_after_deg.
# The reference `last_5_20` carries the same flags without the factor, so the report's
# direction-factor table gives each sigma against it within each layout.
# Run from the repository root after `plumb sim --suite core --out sim/core`:
#   plumb study bench/campaigns/direction_factor_smoother.yaml \
#     && plumb report results/direction_factor_smoother
name: direction_factor_smoother
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static]
output: results/direction_factor_smoother
layouts: [online, fix_g]
modifiers:
  last_5_20: "--set estimator.kind=smoother --set smoother.max_solve_time_s=1 --dropout 5/20 --dropout-legacy"
  dirfac_0.5_last5_20: "--set estimator.kind=smoother --set smoother.max_solve_time_s=1 --dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=0.5"
  dirfac_2_last5_20: "--set estimator.kind=smoother --set smoother.max_solve_time_s=1 --dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=2"
  dirfac_5_last5_20: "--set estimator.kind=smoother --set smoother.max_solve_time_s=1 --dropout 5/20 --dropout-legacy --set estimator.direction_factor.enabled=true --set estimator.direction_factor.sigma_deg=5"
replay_args: "--no-timing"
workers: 2
