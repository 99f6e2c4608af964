# plumb config for replaying bags of the simulated OS1-64 rig (bench/ simulator, DESIGN.md §6):
# the study's estimator settings, the rig's sensor numbers (rigs/os1-64.yaml), and what only the
# simulator offers.
include: [base/estimator.yaml, rigs/os1-64.yaml]   # the study's estimator, then the rig (it wins)

common:
    gt_topic: "/ground_truth"          # PoseStamped of the IMU frame in the simulator world, IMU rate

mapping:
    extrinsic_est_en: false            # extrinsic is known exactly in the simulator
