// The smoother's own settings (the `smoother.*` config keys), apart from the Smoother so the
// config loader (plumb_io) can hold them without linking the smoother or Ceres: this header is
// plain C++ (target plumb_smoother_config). Every other setting the smoother reads is the
// filter's (core::EstimatorConfig: layout, noise, init, map, update, AHRS, direction factor).
#pragma once

namespace plumb::smoother {

struct SmootherConfig {
    int window_keyframes = 10;             // keyframes kept in the fixed-lag window
    double keyframe_dist_m = 1.0;          // LIO-SAM surroundingkeyframeAddingDistThreshold
    double keyframe_angle_rad = 0.2;       // LIO-SAM surroundingkeyframeAddingAngleThreshold
    double keyframe_max_interval_s = 1.0;  // a keyframe at least this often (bounded preint.)
    int max_iterations = 10;               // Ceres iterations per keyframe solve
    double max_solve_time_s = 0.05;        // Ceres wall-clock limit per keyframe solve
    int registration_iterations = 4;       // Gauss-Newton steps of the scan-to-map registration
    // Prior of the registration toward the IMU prediction, 1/sigma^2: sigma 1 cm and 3.2 mrad,
    // what the IMU predicts over one 0.1 s scan from the window's velocity. It holds the
    // directions the scan does not constrain (a corridor, a narrow-FOV Avia); the observed ones
    // are the LiDAR's (thousands of points at 1/lidar_meas_cov each). The first version's weak
    // 0.3 m / 0.1 rad let those directions wander: 9 cm RMS scan-to-scan error on
    // quadruped_corridor_avia_static against the filter's 1.3 cm (docs/smoother_results.md).
    double registration_prior_pos_info = 1e4;
    double registration_prior_rot_info = 1e5;
    // The relative-pose information is the registration's H^T R^-1 H times this, with its
    // eigenvalues capped at lidar_info_max (a Hessian of 10^4 points claims sub-mm accuracy).
    double lidar_info_scale = 0.01;
    double lidar_info_max = 1e6;
    double max_speed_mps = 30.0;  // LIO-SAM divergence rule
    double max_bias_norm = 1.0;   // LIO-SAM divergence rule (either bias)
    double max_imu_gap_s = 0.5;   // a larger gap before a scan end resets the window
    // Anchor of the first keyframe, sigmas. A start the initialiser gave up on (never at rest)
    // and every reset use the filter's moving-start values for v and b_a instead
    // (estimator.init_moving_vel_cov, init_moving_bias_acc_cov).
    double anchor_pos_sigma_m = 1e-3;
    double anchor_rot_sigma_rad = 1e-3;
    double anchor_vel_sigma_mps = 0.1;
    double anchor_bias_gyr_sigma_radps = 0.01;
    double anchor_bias_acc_sigma_mps2 = 0.1;
    double anchor_gravity_sigma_rad = 0.003;  // sqrt(init_gravity_cov 1e-5), online layouts
};

}  // namespace plumb::smoother
