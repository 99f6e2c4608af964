# The Livox Avia-like rig (bench/ simulator, DESIGN.md §6): a non-repetitive Livox pattern and a
# 200 Hz IMU, with the simulated rig's mounting. avia.yaml includes this file.
# Extrinsic convention (FAST-LIO2's): p_imu = R_imu_lidar * p_lidar + t_imu_lidar.

common:
    lid_topic: "/livox/lidar"          # livox_ros_driver/CustomMsg
    imu_topic: "/livox/imu"            # sensor_msgs/Imu at 200 Hz

preprocess:
    lidar_type: 1                      # 1 = Livox CustomMsg
    scan_line: 6                       # lines of the rosette pattern
    scan_rate: 10                      # Hz; one 0.1 s frame of ~24,000 points
    timestamp_unit: 3                  # CustomMsg offset_time is nanoseconds from the frame start
    blind: 1.0                         # m; the simulated sensor's minimum range
    point_filter_num: 3                # keep every 3rd return, FAST-LIO2's Avia launch value
    filter_size_surf: 0.5              # m; input voxel leaf, FAST-LIO2's Avia launch value
    det_range: 190.0                   # m; the simulated sensor's maximum range

mapping:
    acc_cov: 0.1                       # (m/s^2)^2; FAST-LIO2 default, well above the sim's 2.8e-2 m/s^2 per-sample sigma
    gyr_cov: 0.1                       # (rad/s)^2; FAST-LIO2 default, well above the sim's 2.8e-3 rad/s per-sample sigma
    b_acc_cov: 0.0001                  # acc bias walk; FAST-LIO2 default, covers the sim's 3e-4 m/s^3/sqrt(Hz)
    b_gyr_cov: 0.0001                  # gyro bias walk; FAST-LIO2 default, covers the sim's 2e-5 rad/s^2/sqrt(Hz)
    fov_degree: 90                     # deg; accepted for FAST-LIO2 files, unused (the FoV is 70.4 x 77.2 deg)
    extrinsic_T: [0.04165, 0.02326, -0.0284]   # m; t_imu_lidar of the simulated rig (the Avia's built-in IMU offset)
    extrinsic_R: [0.998477438639, -0.017452406437, -0.052327985223,   # R_imu_lidar row 1; Rz(1deg)Ry(-3deg)
                  0.017428488521, 0.999847695156, -0.000913388380,    # row 2
                  0.052335956243, 0.0, 0.998629534755]                # row 3

estimator:
    max_scan_points: 200000            # points; buffer capacity, above ~24,000 returns per frame
