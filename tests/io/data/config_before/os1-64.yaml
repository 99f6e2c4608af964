# plumb config for the simulated OS1-64 rig (bench/ simulator, DESIGN.md §6).
# Keys are grouped like FAST-LIO2's files; plumb's own settings live under `estimator`.
# Extrinsic convention (FAST-LIO2's): p_imu = R_imu_lidar * p_lidar + t_imu_lidar.

common:
    lid_topic: "/os_cloud_node/points" # PointCloud2 with Ouster fields (t uint32 ns, ring)
    imu_topic: "/imu/data"             # sensor_msgs/Imu at 200 Hz
    gt_topic: "/ground_truth"          # PoseStamped of the IMU frame in the simulator world, IMU rate
    time_sync_en: false                # clocks are common in the simulator; plumb has no software sync
    time_offset_lidar_to_imu: 0.0      # s; the simulator stamps both sensors on one clock

preprocess:
    lidar_type: 3                      # 3 = Ouster PointCloud2 layout
    scan_line: 64                      # rings, -16.6..+16.6 deg uniform
    scan_rate: 10                      # Hz; one 0.1 s sweep of 1024 columns
    timestamp_unit: 3                  # per-point `t` is uint32 nanoseconds from the scan start
    blind: 0.8                         # m; the simulated sensor's minimum range
    point_filter_num: 3                # keep every 3rd return, FAST-LIO2's Ouster launch value
    filter_size_surf: 0.5              # m; input voxel leaf, FAST-LIO2's Ouster launch value
    det_range: 120.0                   # m; the simulated sensor's maximum range

mapping:
    acc_cov: 0.1                       # (m/s^2)^2; FAST-LIO2 default, well above the sim's 2.8e-2 m/s^2 per-sample sigma
    gyr_cov: 0.1                       # (rad/s)^2; FAST-LIO2 default, well above the sim's 2.8e-3 rad/s per-sample sigma
    b_acc_cov: 0.0001                  # acc bias walk; FAST-LIO2 default, covers the sim's 3e-4 m/s^3/sqrt(Hz)
    b_gyr_cov: 0.0001                  # gyro bias walk; FAST-LIO2 default, covers the sim's 2e-5 rad/s^2/sqrt(Hz)
    fov_degree: 360                    # deg; accepted for FAST-LIO2 files, unused by plumb
    extrinsic_est_en: false            # extrinsic is known exactly in the simulator
    extrinsic_T: [0.02, 0.01, 0.25]    # m; t_imu_lidar of the simulated rig
    extrinsic_R: [-1, 0, 0,            # R_imu_lidar row 1; Rz(180deg), Ouster's x points backwards
                  0, -1, 0,            # row 2
                  0, 0, 1]             # row 3
    filter_size_map: 0.5               # m; on-map downsampling, FAST-LIO2's launch value
    max_iteration: 3                   # IEKF iterations, FAST-LIO2's launch value

estimator:
    layout: online                     # the study's recommendation: g and b_a stay in the state
    gravity_mps2: 9.809                # m/s^2; |g| the simulator uses (the study's value)
    bias_acc0: [0.0, 0.0, 0.0]         # m/s^2; b_a used only by the fix_ba layouts
    max_scan_points: 200000            # points; buffer capacity, above 64 x 1024 raw returns
    deskew_yaw_fallback: false         # the rig has per-point time, so no fallback is needed
    init:
        window_s: 1.0                  # s; the simulated static start lasts longer than this
        gravity_aligned_world: true    # world z against g0, like the simulator's world
        rescale_acc: false             # no FAST-LIO2 hidden acc scale; the sim's acc is in m/s^2
    map:
        voxel_size: 1.0                # m; hash cell edge, 2x filter_size_map (8 sub-voxels per cell)
        max_points_per_voxel: 20       # points kept per cell
        capacity_voxels: 200000        # cells; bounds memory, LRU eviction beyond
        nearby: 19                     # cells searched: the cell, 6 faces, 12 edges (covers sqrt(5) m)
