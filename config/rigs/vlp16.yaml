# The VLP-16 rig (bench/ simulator, DESIGN.md §6): a Velodyne VLP-16 and a 200 Hz IMU, with the
# simulated rig's mounting. Its numbers live here only; vlp16.yaml, sim.yaml and plumbd.yaml
# include this file. Extrinsic convention (FAST-LIO2's): p_imu = R_imu_lidar * p_lidar + t_imu_lidar.

common:
    lid_topic: "/velodyne_points"      # PointCloud2 with Velodyne fields (x y z intensity ring time)
    imu_topic: "/imu/data"             # sensor_msgs/Imu at 200 Hz

preprocess:
    lidar_type: 2                      # 2 = Velodyne PointCloud2 layout
    scan_line: 16                      # rings, -15..+15 deg every 2 deg
    scan_rate: 10                      # Hz; one 0.1 s sweep of 1800 columns
    timestamp_unit: 0                  # per-point `time` is float seconds from the scan start
    blind: 0.5                         # m; the simulated sensor's minimum range
    point_filter_num: 4                # keep every 4th return, FAST-LIO2's Velodyne launch value
    filter_size_surf: 0.5              # m; input voxel leaf, the budget's reference (DESIGN.md §7)
    det_range: 100.0                   # m; the VLP-16's rated range, the simulated sensor's maximum

mapping:
    acc_cov: 0.1                       # (m/s^2)^2; FAST-LIO2 default, well above the sim's 2.8e-2 m/s^2 per-sample sigma
    gyr_cov: 0.1                       # (rad/s)^2; FAST-LIO2 default, well above the sim's 2.8e-3 rad/s per-sample sigma
    b_acc_cov: 0.0001                  # acc bias walk; FAST-LIO2 default, covers the sim's 3e-4 m/s^3/sqrt(Hz)
    b_gyr_cov: 0.0001                  # gyro bias walk; FAST-LIO2 default, covers the sim's 2e-5 rad/s^2/sqrt(Hz)
    fov_degree: 360                    # deg; accepted for FAST-LIO2 files, unused by plumb
    extrinsic_T: [0.25, -0.05, 0.18]   # m; t_imu_lidar of the simulated rig
    extrinsic_R: [0.999048360743, -0.035350753780, -0.025547937370,   # R_imu_lidar row 1; Rz(2deg)Ry(-1.5deg)Rx(1deg)
                  0.034887537517, 0.999222671095, -0.018355198084,    # row 2
                  0.026176948308, 0.017446425933, 0.999505072323]     # row 3

estimator:
    max_scan_points: 200000            # points; buffer capacity, above 16 x 1800 raw returns
