# KITTI odometry (Velodyne HDL-64E on a car, no IMU, no per-point time): the IMU-free layout
# with the azimuth-based per-point time. tests/bench/lidar_only_kitti_test.cpp runs it on the
# real KITTI 00 frames 0-5 (../shared/testdata/real/kitti00).
include: [base/estimator.yaml]     # the study's map and update settings

common:
    lid_topic: "/velodyne_points"      # PointCloud2 x y z intensity (a bag made from the .bin files)
    imu_topic: ""                      # no IMU: lidar_only reads none and the daemon opens no IMU reader

preprocess:
    lidar_type: 2                      # 2 = Velodyne PointCloud2 layout
    scan_line: 64                      # HDL-64E
    scan_rate: 9.64                    # Hz; KITTI 00's frames are 0.1037 s apart, one sweep each
    blind: 2.5                         # m; drops the returns off the car's own roof
    point_filter_num: 2                # keep every 2nd of about 124k returns
    filter_size_surf: 0.5              # m; input voxel leaf
    det_range: 100.0                   # m; beyond, HDL-64E returns are sparse and noisy

estimator:
    layout: lidar_only                 # constant-velocity prior; p, R, v, w (12D)
    max_scan_points: 200000            # points; above 124k raw returns
    deskew_yaw_fallback: true          # KITTI scans carry no per-point time
    yaw_fallback:
        fixed_start: true              # downsampled scans have no meaningful first point
        start_deg: 180.0               # deg; KITTI's sweep starts and ends behind the car
        clockwise: true                # the HDL-64E turns clockwise seen from above
        deskew: false                  # KITTI odometry's scans are already motion-compensated: a
                                       # deskew from the predicted motion distorts them (the KITTI
                                       # test measures it); true for raw sweeps
    motion_prior:
        acc_psd: 1.0                   # m^2/s^3; a car's accelerations, sigma_v 0.3 m/s per scan
        ang_acc_psd: 0.1               # rad^2/s^3; sigma_w 0.1 rad/s per scan
        init_vel_cov: 100.0            # (m/s)^2; the car may already drive at the first scan
        init_angvel_cov: 1.0           # (rad/s)^2
