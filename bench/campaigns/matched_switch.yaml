# The matched 23D-to-21D switch (DESIGN.md §1, §3): the same run history, only the covariance
# conditioned on gravity at t = 30 s, so any cost is the fixed gravity's, not a different start.
# The study's ATE interaction (switch - online under dropouts) - (switch - online clean) was
# +4.16 m vehicle and +1.01 m handheld. Suite sequences are all longer than 30 s.
#   plumb study bench/campaigns/matched_switch.yaml && plumb report results/matched_switch
name: matched_switch
suite: sim/core
output: results/matched_switch
layouts: [online]
modifiers:
  clean: ""
  switch_clean: "--switch at_time_s=30"
  last_3_20: "--dropout 3/20 --dropout-legacy"
  switch_last_3_20: "--dropout 3/20 --dropout-legacy --switch at_time_s=30"
  last_5_20: "--dropout 5/20 --dropout-legacy"
  switch_last_5_20: "--dropout 5/20 --dropout-legacy --switch at_time_s=30"
contrasts:
  - {name: switch_clean, baseline: clean, treatment: switch_clean}
  - name: switch_under_3_20
    baseline: last_3_20
    treatment: switch_last_3_20
    control_baseline: clean
    control_treatment: switch_clean
  - name: switch_under_5_20
    baseline: last_5_20
    treatment: switch_last_5_20
    control_baseline: clean
    control_treatment: switch_clean
replay_args: "--no-timing"
workers: 2
