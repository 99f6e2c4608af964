# The LIO-SAM transfer check (issue 20): the study's 2x2 state-layout factorial repeated in the
# second architecture, the keyframe smoother (estimator.kind: smoother, docs/design.md 5.9),
# beside the filter on the same bags, under continuous correction. The accuracy is scored with
# the alignment prefix ended by time only (10 s; --align-prefix-length-m 0), as the study does
# for this check, for both estimators.
# The smoother's solver time limit is lifted to 1 s so a loaded machine (two workers) does not
# change the solution; its iteration limit (10 per keyframe solve) still bounds every solve.
# Run from the repository root after `plumb sim --suite core --out sim/core`:
#   plumb study bench/campaigns/lio_sam_transfer.yaml && plumb report results/lio_sam_transfer
# The report gives, per modifier, TOST of each layout against online (5% and 2% margins) and the
# interaction I = FixG+Ba - FixG - FixBa + Online: `clean` is the filter's 2x2, `smoother` the
# smoother's; the contrast `smoother_vs_filter` compares the two estimators within each layout.
name: lio_sam_transfer
suite: sim/core
output: results/lio_sam_transfer
layouts: [online, fix_g, fix_ba, fix_g_ba]
modifiers:
  clean: ""                      # the filter (estimator.kind: iekf), every scan delivered
  smoother: "--set estimator.kind=smoother --set smoother.max_solve_time_s=1"
contrasts:
  - name: smoother_vs_filter
    baseline: clean
    treatment: smoother
replay_args: "--no-timing --align-prefix-length-m 0"
repeats: 1                       # both estimators are deterministic with the time limit lifted
workers: 2
mode: parallel
