# Initial gravity direction error (DESIGN.md §1, issue 6): g0 rotated by 0.5 / 1 / 2 deg after
# initialisation (estimator.init.gravity_error_deg, default axis), alone or with the coupled
# accelerometer-bias allocation b_a1 = b_a0 + R0^T (g1 - g0) that keeps g - R b_a
# (estimator.init.coupled_bias_acc). Online gravity can recover the tilt, fixed gravity keeps it:
# each modifier's table gives fix_g against online, the contrasts the cost of the tilt within a
# layout. The admission's initial-direction audit compares only runs with the same perturbation.
#   plumb study bench/campaigns/init_error.yaml && plumb report results/init_error
name: init_error
suite: sim/core
suite_sequences: [vehicle_urban_vlp16_static, handheld_hall_vlp16_static]
output: results/init_error
layouts: [online, fix_g]
modifiers:
  clean: ""
  tilt_0.5: "--set estimator.init.gravity_error_deg=0.5"
  tilt_1: "--set estimator.init.gravity_error_deg=1"
  tilt_2: "--set estimator.init.gravity_error_deg=2"
  tilt_0.5_coupled: "--set estimator.init.gravity_error_deg=0.5 --set estimator.init.coupled_bias_acc=true"
  tilt_1_coupled: "--set estimator.init.gravity_error_deg=1 --set estimator.init.coupled_bias_acc=true"
  tilt_2_coupled: "--set estimator.init.gravity_error_deg=2 --set estimator.init.coupled_bias_acc=true"
contrasts:
  - {name: tilt_1_vs_clean, baseline: clean, treatment: tilt_1}
  - {name: tilt_2_vs_clean, baseline: clean, treatment: tilt_2}
  - {name: tilt_2_coupled_vs_tilt_2, baseline: tilt_2, treatment: tilt_2_coupled}
replay_args: "--no-timing"
workers: 2
