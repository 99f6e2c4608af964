// Configuration structs of the core. Defaults are FAST-LIO2's (or the study's where they
// differ); each value carries its unit. The YAML loader (io/) fills these; the core validates
// nothing it cannot act on and never reads files.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>

#include "plumb/core/layout.hpp"

namespace plumb::core {

struct ImuNoiseConfig {
    double gyr_cov = 0.1;       // (rad/s)^2 per sample, FAST-LIO2 mapping.gyr_cov
    double acc_cov = 0.1;       // (m/s^2)^2 per sample, mapping.acc_cov
    double b_gyr_cov = 0.0001;  // gyro bias random walk, mapping.b_gyr_cov
    double b_acc_cov = 0.0001;  // acc bias random walk, mapping.b_acc_cov
};

struct InitConfig {
    double window_s = 1.0;                  // static window averaged for g0 and b_g0
    double gravity_magnitude_mps2 = 9.809;  // |g| used on S2 (the study's value)
    double max_acc_std_mps2 = 0.3;          // above this the window counts as moving
    double max_gyr_std_radps = 0.05;        // idem for gyro
    double give_up_s = 10.0;                // initialise anyway after this long moving (<=0: never)
    bool gravity_aligned_world = true;      // world z against g0 (roll/pitch from g0, yaw 0)
    bool rescale_acc = false;               // FAST-LIO2's hidden 9.81/|mean_acc| scale, off
    double acc_scale_detect_tolerance = 0.3;  // |mean acc| within 1 +- this means g units
    // Study perturbation (issue 6), applied right after initialisation: g0 is tilted by this
    // angle about the part of `gravity_error_axis` (world frame) perpendicular to g0, so the
    // angle between g0 and the initial g is exactly this. 0 leaves the state untouched.
    double gravity_error_deg = 0.0;
    Eigen::Vector3d gravity_error_axis = Eigen::Vector3d::UnitX();  // normalised when applied
    // Also b_a1 = b_a0 + R0^T (g1 - g0): g - R b_a is preserved (the coupled allocation test).
    bool coupled_bias_acc = false;
};

struct MapConfig {
    double voxel_size_m = 1.0;      // hash cell edge: 2x the on-map grid, so a cell holds 8
                                    // sub-voxels and 19 cells cover the sqrt(5) m k-NN radius
    int max_points_per_voxel = 20;  // points kept in one cell
    std::size_t capacity_voxels = 200000;  // cells held; least recently used evicted beyond
    double filter_size_map_m = 0.5;        // on-map downsampling grid (FAST-LIO2 filter_size_map)
    int nearby = 19;                       // neighbour cells searched: 1, 7, 19 or 27
    // How a scan point finds its plane (issue 19), parsed by VoxelMap's constructor:
    // knn: the k nearest map points over `nearby` cells, a plane fitted per query (FAST-LIO2);
    // voxel_plane: the plane of the point's own cell, fitted to the moments of the first
    // plane_max_points points inserted into it and refitted on insert while they change, so a
    // query is one hash probe; voxel_plane_knn: that plane, else k-NN (a cell without one).
    std::string matcher = "knn";
    int plane_min_points = 5;        // points a cell must have seen before it has a plane
    int plane_max_points = 32;       // points whose moments define the plane; later ones don't
    double plane_threshold_m = 0.1;  // a stored point of the cell farther from it: no plane
};

struct UpdateConfig {
    int max_iteration = 3;                         // IEKF iterates up to max_iteration + 1 times
    double converge_limit = 1e-3;                  // every |dx_i| below this means converged
    double lidar_meas_cov_m2 = 0.001;              // point-to-plane residual noise
    int num_match_points = 5;                      // k of k-NN
    double max_match_dist_m = 2.2360679774997896;  // sqrt(5): 5th neighbour farther -> reject
    double plane_threshold_m = 0.1;                // any neighbour farther from the plane -> reject
    double min_score = 0.9;                        // s = 1 - 0.9 |d| / sqrt(|p_L|) must exceed this
    int min_effective_points = 20;    // fewer: the scan is a rejection, not a correction
    bool estimate_extrinsic = false;  // online extrinsic (only in layouts that carry it)
};

// The study's correction-nulling control: stays 23D but zeroes the correction of chosen
// blocks. Not a state removal; the covariance is updated as usual.
struct ProxyConfig {
    bool enabled = false;
    bool null_gravity = false;
    bool null_bias_acc = false;
};

// The gravity-direction factor (DESIGN.md §2, last paragraph): at each accepted LiDAR
// correction the 2D residual B(d)^T (R^T g / |g|) against the AHRS down direction d.
struct DirectionFactorConfig {
    bool enabled = false;    // off by default: the study found it no z-drift remedy
    double sigma_deg = 2.0;  // deg, noise of each residual component
};

// The attitude source of the direction factor: the body-frame down direction from the same IMU.
struct AhrsConfig {
    // auto | message | complementary. auto: the IMU message's orientation when valid, otherwise
    // the built-in complementary filter. Kept as the YAML spells it (the loader checks it against
    // the row's list); the estimator parses it once at construction.
    std::string source = "auto";
    // 1/s, tilt correction rate toward the accelerometer direction; a fraction min(1, gain dt) of
    // the tilt error is removed per sample. 0.1 /s is a 10 s time constant: a gyro bias residual
    // of 1e-3 rad/s leaves ~0.6 deg, a 0.3 m/s^2 manoeuvre leaks in slowly.
    double gain_per_s = 0.1;
    // m/s^2: the tilt is corrected only while | |a| - |g| | is below this (quasi-static).
    double acc_gate_mps2 = 0.3;
};

// The constant-velocity prior of the IMU-free layout (lidar_only): v and w are constant over a
// step up to white linear and angular acceleration (continuous-time spectral densities).
struct MotionPriorConfig {
    // (m/s^2)^2 s = m^2/s^3, per world axis: sigma_v grows by sqrt(psd dt), 0.32 m/s per 0.1 s.
    double acc_psd = 1.0;
    // (rad/s^2)^2 s = rad^2/s^3, per body axis: sigma_w grows 0.1 rad/s per 0.1 s.
    double ang_acc_psd = 0.1;
    // Initial v = 0 and w = 0 are guesses (no IMU says whether the platform moves): wide priors,
    // so the first correction puts the motion seen into v and w. (m/s)^2, sigma 10 m/s.
    double init_vel_cov = 100.0;
    double init_angvel_cov = 1.0;  // (rad/s)^2, sigma 1 rad/s
};

// Per-point time of scans that carry none (deskew_yaw_fallback): the azimuth's fraction of one
// scan_period_s sweep.
struct YawFallbackConfig {
    // The sweep's start azimuth: the first finite point's (false) or start_deg (true). A
    // downsampled or re-ordered scan has no meaningful first point; KITTI's HDL-64E sweeps start
    // behind the car (180 deg).
    bool fixed_start = false;
    double start_deg = 180.0;
    bool clockwise = true;  // Velodyne: time grows as the azimuth decreases
    bool deskew = true;     // false: every point of such a scan is taken at the scan end
};

struct EstimatorConfig {
    LayoutId layout = LayoutId::kOnline;
    ImuNoiseConfig noise;
    InitConfig init;
    MapConfig map;
    UpdateConfig update;
    ProxyConfig proxy;
    DirectionFactorConfig direction_factor;
    AhrsConfig ahrs;
    // Study IMU weighting (issue 6): the estimator multiplies acc_cov and gyr_cov by the first,
    // b_acc_cov and b_gyr_cov by the second, before they reach the filter's Q.
    double imu_noise_scale = 1.0;
    double bias_walk_scale = 1.0;
    Eigen::Matrix3d R_imu_lidar = Eigen::Matrix3d::Identity();  // extrinsic (LiDAR to IMU)
    Eigen::Vector3d t_imu_lidar_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_acc0_mps2 = Eigen::Vector3d::Zero();  // b_a0 for fix_ba layouts
    double init_pos_cov = 1e-6;  // initial P diagonal blocks (FAST-LIO2-like)
    double init_rot_cov = 1e-4;  // ~0.6 deg: tilt from a biased mean acc is this good
    double init_ext_rot_cov = 1e-5;
    double init_ext_pos_cov = 1e-5;
    double init_vel_cov = 1.0;
    double init_bias_gyr_cov = 1e-4;
    double init_bias_acc_cov = 1e-3;
    double init_gravity_cov = 1e-5;
    // Used instead when the init window never came to rest (give_up_s, a dynamic start): v0 = 0
    // may be off by the platform's speed, and without these the first corrections push that
    // error into b_a (seen: |b_a| 4.4 m/s^2 and a reset 0.5 s after a 10 m/s vehicle start).
    double init_moving_vel_cov = 100.0;      // (m/s)^2: sigma 10 m/s
    double init_moving_bias_acc_cov = 1e-4;  // (m/s^2)^2: sigma 0.01 m/s^2
    std::size_t max_scan_points = 200000;    // capacity of per-scan work buffers
    // Threads that run the matching (issue 19), the estimator thread included. The core owns
    // none: the driver lends it an executor with threads - 1 workers (core/parallel.hpp).
    // Results are the same bits for any value.
    int threads = 1;
    std::size_t imu_buffer_capacity = 4096;  // IMU samples held between two polls
    // An IMU axis beyond these (after the g-unit scale) is refused as a corrupt sample: one
    // such sample propagated into P can grow it past what double precision keeps positive
    // definite (a fuzzed 1e30 m/s^2 gave |P| 2e54). The defaults are far above the range of
    // navigation IMUs (+-2000 deg/s, +-16..50 g), so they never refuse a real measurement; a
    // burst below them (the tests' 2000 m/s^2) is the speed divergence's to catch.
    double imu_max_gyr_radps = 70.0;
    double imu_max_acc_mps2 = 2500.0;
    double scan_period_s = 0.1;        // sweep length, for the yaw-based time fallback
    bool deskew_yaw_fallback = false;  // allow scans without per-point time (yaw-based)
    YawFallbackConfig yaw_fallback;
    MotionPriorConfig motion_prior;  // lidar_only only
};

}  // namespace plumb::core
