// The config loader (DESIGN.md §4): one table of key -> kind, range, destination. Walking the
// YAML document against the table gives unknown-key, type and range errors with the key path and
// the file line; adding a section is adding rows.
#include "plumb/io/config.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>
#include <variant>

#include "config_schema.hpp"

namespace plumb::io {
namespace config_detail {

int CrossCheck::line(std::string_view path) const {
    const auto it = lines_.find(std::string(path));
    return it == lines_.end() ? -1 : it->second.line;
}

bool CrossCheck::fail(std::initializer_list<const char*> paths, std::string message,
                      ConfigError* err) const {
    // Blame the key written last in the file; if none was written, the first one named.
    std::pair<int, std::string> best{-1, *paths.begin()};
    for (const char* p : paths) {
        if (line(p) > best.first) best = {line(p), p};
    }
    const auto it = lines_.find(best.second);
    *err = {best.first, best.second, std::move(message),
            it == lines_.end() ? std::string() : it->second.origin};
    return false;
}

}  // namespace config_detail

namespace {

using namespace config_detail;  // NOLINT(google-build-using-namespace): this file's own schema

// extrinsic_R must be a rotation: |R R^T - I|_max and |det R - 1| within this.
constexpr double kRotationTolerance = 1e-6;
// Smallest non-zero input leaf: PCL's VoxelGrid indexes voxels with int32.
constexpr double kMinLeafM = 1e-3;

// FAST-LIO2's keys: its launch parameters (top level), common, mapping and preprocess, and the
// publish / pcd_save switches plumb accepts unused. They come first, so that where plumb's own
// keys share a destination, plumb's override (rows apply in table order).
void append_fastlio_rows(std::vector<KeySpec>* rows) {
    rows->insert(
        rows->end(),
        {
            // FAST-LIO2 launch parameters, accepted at the top level.
            {"point_filter_num", Kind::kInt, closed(1, 1000),
             PLUMB_FIELD(preprocess.point_filter_num), Role::kAlias,
             "FAST-LIO2 launch parameter; same as preprocess.point_filter_num"},
            {"max_iteration", Kind::kInt, closed(0, 100),
             PLUMB_FIELD(estimator.update.max_iteration), Role::kAlias,
             "FAST-LIO2 launch parameter; same as estimator.update.max_iteration"},
            {"filter_size_surf", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(preprocess.filter_size_surf_m), Role::kAlias,
             "m; FAST-LIO2 launch parameter; same as preprocess.filter_size_surf"},
            {"filter_size_map", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(estimator.map.filter_size_map_m), Role::kAlias,
             "m; FAST-LIO2 launch parameter; same as estimator.map.filter_size_map"},
            {"cube_side_length", Kind::kDouble, kPositive, std::monostate{}, Role::kUnused,
             "m; unused: plumb's map is bounded by estimator.map.capacity_voxels instead"},
            {"runtime_pos_log_enable", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused: timings go to the per-scan CSV"},
            {"feature_extract_enable", Kind::kFalseOnly, kAnyValue, std::monostate{}, Role::kUnused,
             "plumb matches raw downsampled points; it has no feature extraction"},

            {"common.lid_topic", Kind::kString, kAnyValue, PLUMB_FIELD(common.lid_topic),
             Role::kCanonical, "LiDAR topic"},
            {"common.imu_topic", Kind::kString, kAnyValue, PLUMB_FIELD(common.imu_topic),
             Role::kCanonical, "IMU topic"},
            {"common.gt_topic", Kind::kString, kAnyValue, PLUMB_FIELD(common.gt_topic),
             Role::kCanonical, "ground truth topic, empty for none"},
            {"common.time_sync_en", Kind::kFalseOnly, kAnyValue, std::monostate{}, Role::kUnused,
             "plumb does not support FAST-LIO2's software time sync; synchronise the clocks (PTP, "
             "hardware trigger) or set common.time_offset_lidar_to_imu"},
            {"common.time_offset_lidar_to_imu", Kind::kDouble, closed(-1e7, 1e7),
             PLUMB_FIELD(common.time_offset_lidar_to_imu_s), Role::kCanonical,
             "s, added to LiDAR stamps (sensor clocks can be days apart: up to 1e7 s)"},
            {"common.lid_stamp", Kind::kChoice, kAnyValue, PLUMB_FIELD(common.lid_stamp),
             Role::kCanonical,
             "where a recorded scan's stamp comes from: header, or record_time (the bag's record "
             "time, for drivers that leave header stamps zero or not increasing)",
             "header|record_time"},
            {"common.imu_stamp", Kind::kChoice, kAnyValue, PLUMB_FIELD(common.imu_stamp),
             Role::kCanonical,
             "where a recorded IMU sample's stamp comes from: header, or record_time (the bag's "
             "record time)",
             "header|record_time"},

            {"mapping.point_filter_num", Kind::kInt, closed(1, 1000),
             PLUMB_FIELD(preprocess.point_filter_num), Role::kAlias,
             "same as preprocess.point_filter_num"},
            {"mapping.max_iteration", Kind::kInt, closed(0, 100),
             PLUMB_FIELD(estimator.update.max_iteration), Role::kAlias,
             "same as estimator.update.max_iteration"},
            {"mapping.filter_size_surf", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(preprocess.filter_size_surf_m), Role::kAlias,
             "m; same as preprocess.filter_size_surf"},
            {"mapping.filter_size_map", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(estimator.map.filter_size_map_m), Role::kAlias,
             "m; same as estimator.map.filter_size_map"},
            {"mapping.cube_side_length", Kind::kDouble, kPositive, std::monostate{}, Role::kUnused,
             "m; unused: plumb's map is bounded by estimator.map.capacity_voxels instead"},
            {"mapping.det_range", Kind::kDouble, left_open(0, 1000),
             PLUMB_FIELD(preprocess.det_range_m), Role::kAlias,
             "m; FAST-LIO2's local-map range; plumb uses it as the point range cap "
             "(preprocess.det_range wins when both are given)"},
            {"mapping.acc_cov", Kind::kDouble, kNonNegative, PLUMB_FIELD(estimator.noise.acc_cov),
             Role::kCanonical, "(m/s^2)^2 per sample, accelerometer white noise"},
            {"mapping.gyr_cov", Kind::kDouble, kNonNegative, PLUMB_FIELD(estimator.noise.gyr_cov),
             Role::kCanonical, "(rad/s)^2 per sample, gyro white noise"},
            {"mapping.b_acc_cov", Kind::kDouble, kNonNegative,
             PLUMB_FIELD(estimator.noise.b_acc_cov), Role::kCanonical,
             "accelerometer bias random walk"},
            {"mapping.b_gyr_cov", Kind::kDouble, kNonNegative,
             PLUMB_FIELD(estimator.noise.b_gyr_cov), Role::kCanonical, "gyro bias random walk"},
            {"mapping.fov_degree", Kind::kDouble, left_open(0, 360), std::monostate{},
             Role::kUnused, "deg; unused, as in FAST-LIO2 (the FoV is whatever the points cover)"},
            {"mapping.extrinsic_est_en", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.update.estimate_extrinsic), Role::kCanonical,
             "online LiDAR-IMU extrinsic estimation (layouts with extrinsic only)"},
            {"mapping.extrinsic_T", Kind::kVec3, kAnyValue, PLUMB_FIELD(estimator.t_imu_lidar_m),
             Role::kCanonical, "m, t_imu_lidar: p_imu = R_imu_lidar p_lidar + t_imu_lidar"},
            {"mapping.extrinsic_R", Kind::kRotation, kAnyValue, PLUMB_FIELD(estimator.R_imu_lidar),
             Role::kCanonical, "R_imu_lidar, row-major"},

            {"preprocess.lidar_type", Kind::kLidarType, kAnyValue,
             PLUMB_FIELD(preprocess.lidar_type), Role::kCanonical,
             "1 Livox, 2 Velodyne, 3 Ouster, 4 Hesai, 5 generic"},
            {"preprocess.scan_line", Kind::kInt, closed(1, 256), PLUMB_FIELD(preprocess.scan_line),
             Role::kCanonical, "rings"},
            {"preprocess.scan_rate", Kind::kDouble, left_open(0, 100),
             PLUMB_FIELD(preprocess.scan_rate_hz), Role::kCanonical, "Hz, sweeps per second"},
            {"preprocess.timestamp_unit", Kind::kTimeUnit, kAnyValue,
             PLUMB_FIELD(preprocess.timestamp_unit), Role::kCanonical,
             "per-point time unit: 0 s, 1 ms, 2 us, 3 ns"},
            {"preprocess.blind", Kind::kDouble, closed(0, 100), PLUMB_FIELD(preprocess.blind_m),
             Role::kCanonical, "m, closer points are dropped"},
            {"preprocess.time_field", Kind::kString, kAnyValue, PLUMB_FIELD(preprocess.time_field),
             Role::kCanonical,
             "per-point time field name; empty: the type's default, or when the cloud lacks it "
             "the first of time, t, offset_time, timestamp, time_sec+time_nsec (unit from its "
             "type)"},
            {"preprocess.time_absolute", Kind::kBool, kAnyValue,
             PLUMB_FIELD(preprocess.time_absolute), Role::kCanonical,
             "per-point time is absolute rather than an offset from the scan start"},
            {"preprocess.time_field_nsec", Kind::kString, kAnyValue,
             PLUMB_FIELD(preprocess.time_field_nsec), Role::kCanonical,
             "nanosecond field of a split absolute time (time_field holds the seconds), e.g. "
             "time_nsec; empty: found by name when time_field ends in _sec"},
            {"preprocess.scan_stamp", Kind::kChoice, kAnyValue, PLUMB_FIELD(preprocess.scan_stamp),
             Role::kCanonical,
             "how the header stamp relates to the points: auto (per-point times from the header "
             "stamp), first_point, last_point, absolute (scan starts at the earliest absolute "
             "point time, header not used)",
             "auto|first_point|last_point|absolute"},
            {"preprocess.point_filter_num", Kind::kInt, closed(1, 1000),
             PLUMB_FIELD(preprocess.point_filter_num), Role::kCanonical, "keep every n-th point"},
            {"preprocess.filter_size_surf", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(preprocess.filter_size_surf_m), Role::kCanonical,
             "m, input voxel leaf; 0 disables downsampling"},
            {"preprocess.voxel_impl", Kind::kChoice, kAnyValue, PLUMB_FIELD(preprocess.voxel_impl),
             Role::kCanonical,
             "who downsamples: plumb (own grid) or pcl (PCL's VoxelGrid); same output bits",
             "plumb|pcl"},
            {"preprocess.det_range", Kind::kDouble, left_open(0, 1000),
             PLUMB_FIELD(preprocess.det_range_m), Role::kCanonical,
             "m, farther points are dropped"},

            {"publish.path_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused: outputs are configured in plumb's dds section"},
            {"publish.scan_publish_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused"},
            {"publish.dense_publish_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused"},
            {"publish.scan_bodyframe_pub_en", Kind::kBool, kAnyValue, std::monostate{},
             Role::kUnused, "unused"},
            {"publish.effect_map_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused"},
            {"publish.map_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused, "unused"},
            {"pcd_save.pcd_save_en", Kind::kBool, kAnyValue, std::monostate{}, Role::kUnused,
             "unused: plumb writes no PCD maps"},
            {"pcd_save.interval", Kind::kInt, closed(-1, 1e9), std::monostate{}, Role::kUnused,
             "unused"},
        });
}

// plumb's `estimator` section: core::EstimatorConfig.
void append_estimator_rows(std::vector<KeySpec>* rows) {
    rows->insert(
        rows->end(),
        {
            {"estimator.layout", Kind::kLayout, kAnyValue, PLUMB_FIELD(estimator.layout),
             Role::kCanonical, "state layout (DESIGN.md §2)"},
            {"estimator.gravity_mps2", Kind::kDouble, left_open(0, 20),
             PLUMB_FIELD(estimator.init.gravity_magnitude_mps2), Role::kCanonical, "m/s^2, |g|"},
            {"estimator.bias_acc0", Kind::kVec3, kAnyValue, PLUMB_FIELD(estimator.bias_acc0_mps2),
             Role::kCanonical, "m/s^2, b_a used by the fix_ba layouts"},
            {"estimator.max_scan_points", Kind::kSize, closed(1000, 1e7),
             PLUMB_FIELD(estimator.max_scan_points), Role::kCanonical,
             "capacity of the per-scan buffers"},
            {"estimator.threads", Kind::kInt, closed(1, 16), PLUMB_FIELD(estimator.threads),
             Role::kCanonical,
             "threads matching a scan, the estimator's included (same result for any value)"},
            {"estimator.imu_buffer_capacity", Kind::kSize, closed(16, 1e7),
             PLUMB_FIELD(estimator.imu_buffer_capacity), Role::kCanonical,
             "IMU samples held between two polls"},
            {"estimator.imu_max_gyr_radps", Kind::kDouble, left_open(0, 1e4),
             PLUMB_FIELD(estimator.imu_max_gyr_radps), Role::kCanonical,
             "rad/s, a gyro axis beyond this refuses the sample (imu_out_of_range)"},
            {"estimator.imu_max_acc_mps2", Kind::kDouble, left_open(0, 1e5),
             PLUMB_FIELD(estimator.imu_max_acc_mps2), Role::kCanonical,
             "m/s^2, an accelerometer axis beyond this refuses the sample"},
            {"estimator.deskew_yaw_fallback", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.deskew_yaw_fallback), Role::kCanonical,
             "accept scans without per-point time (time from the azimuth)"},
            {"estimator.init.window_s", Kind::kDouble, left_open(0, 60),
             PLUMB_FIELD(estimator.init.window_s), Role::kCanonical, "s, static averaging window"},
            {"estimator.init.max_acc_std", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init.max_acc_std_mps2), Role::kCanonical,
             "m/s^2, above: the window counts as moving"},
            {"estimator.init.max_gyr_std", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init.max_gyr_std_radps), Role::kCanonical,
             "rad/s, above: the window counts as moving"},
            {"estimator.init.give_up_s", Kind::kDouble, closed(-1e6, 1e6),
             PLUMB_FIELD(estimator.init.give_up_s), Role::kCanonical,
             "s, initialise anyway after this long moving (<= 0: never)"},
            {"estimator.init.gravity_aligned_world", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.init.gravity_aligned_world), Role::kCanonical,
             "world z against g0"},
            {"estimator.init.rescale_acc", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.init.rescale_acc), Role::kCanonical,
             "FAST-LIO2's 9.81/|mean acc| scale"},
            {"estimator.init.acc_scale_detect_tolerance", Kind::kDouble, closed(0, 0.9),
             PLUMB_FIELD(estimator.init.acc_scale_detect_tolerance), Role::kCanonical,
             "|mean acc| within 1 +- this means g units"},
            {"estimator.map.voxel_size", Kind::kDouble, left_open(0, 100),
             PLUMB_FIELD(estimator.map.voxel_size_m), Role::kCanonical, "m, hash cell edge"},
            {"estimator.map.max_points_per_voxel", Kind::kInt, closed(1, 1000),
             PLUMB_FIELD(estimator.map.max_points_per_voxel), Role::kCanonical, "points per cell"},
            {"estimator.map.capacity_voxels", Kind::kSize, closed(1, 1e8),
             PLUMB_FIELD(estimator.map.capacity_voxels), Role::kCanonical,
             "cells held, least recently used evicted beyond"},
            {"estimator.map.nearby", Kind::kNearby, kAnyValue, PLUMB_FIELD(estimator.map.nearby),
             Role::kCanonical, "neighbour cells searched"},
            {"estimator.map.filter_size_map", Kind::kDouble, closed(0, 100),
             PLUMB_FIELD(estimator.map.filter_size_map_m), Role::kCanonical,
             "m, on-map downsampling grid"},
            {"estimator.map.matcher", Kind::kChoice, kAnyValue, PLUMB_FIELD(estimator.map.matcher),
             Role::kCanonical,
             "point-to-plane correspondence: knn (k-NN + fit per query), voxel_plane (the "
             "plane each cell maintains), voxel_plane_knn (that plane, else k-NN)",
             "knn|voxel_plane|voxel_plane_knn"},
            {"estimator.map.plane_min_points", Kind::kInt, closed(3, 1e6),
             PLUMB_FIELD(estimator.map.plane_min_points), Role::kCanonical,
             "points a cell must have seen before it has a plane (voxel_plane)"},
            {"estimator.map.plane_max_points", Kind::kInt, closed(3, 1e6),
             PLUMB_FIELD(estimator.map.plane_max_points), Role::kCanonical,
             "points whose moments define a cell's plane; later ones leave it (voxel_plane)"},
            {"estimator.map.plane_threshold", Kind::kDouble, left_open(0, 10),
             PLUMB_FIELD(estimator.map.plane_threshold_m), Role::kCanonical,
             "m, a stored point of a cell farther from its plane: no plane (voxel_plane)"},
            {"estimator.update.max_iteration", Kind::kInt, closed(0, 100),
             PLUMB_FIELD(estimator.update.max_iteration), Role::kCanonical,
             "IEKF iterates up to max_iteration + 1 times"},
            {"estimator.update.converge_limit", Kind::kDouble, left_open(0, 1),
             PLUMB_FIELD(estimator.update.converge_limit), Role::kCanonical,
             "every |dx_i| below: converged"},
            {"estimator.update.lidar_meas_cov", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.update.lidar_meas_cov_m2), Role::kCanonical,
             "m^2, point-to-plane residual noise"},
            {"estimator.update.num_match_points", Kind::kInt, closed(3, 32),
             PLUMB_FIELD(estimator.update.num_match_points), Role::kCanonical,
             "k of k-NN (a plane needs 3)"},
            {"estimator.update.max_match_dist", Kind::kDouble, left_open(0, 100),
             PLUMB_FIELD(estimator.update.max_match_dist_m), Role::kCanonical,
             "m, k-th neighbour farther: reject"},
            {"estimator.update.plane_threshold", Kind::kDouble, left_open(0, 10),
             PLUMB_FIELD(estimator.update.plane_threshold_m), Role::kCanonical,
             "m, neighbour farther from the plane: reject"},
            {"estimator.update.min_score", Kind::kDouble, closed(0, 1),
             PLUMB_FIELD(estimator.update.min_score), Role::kCanonical,
             "s = 1 - 0.9|d|/sqrt(|p|) must exceed this"},
            {"estimator.update.min_effective_points", Kind::kInt, closed(1, 1e7),
             PLUMB_FIELD(estimator.update.min_effective_points), Role::kCanonical,
             "fewer: the scan is a rejection"},
            {"estimator.proxy.enabled", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.proxy.enabled), Role::kCanonical,
             "correction nulling in 23D (not a state removal)"},
            {"estimator.proxy.null_gravity", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.proxy.null_gravity), Role::kCanonical, "zero the g correction"},
            {"estimator.proxy.null_bias_acc", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.proxy.null_bias_acc), Role::kCanonical,
             "zero the b_a correction"},
            {"estimator.initial_cov.pos", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_pos_cov), Role::kCanonical, "m^2"},
            {"estimator.initial_cov.rot", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_rot_cov), Role::kCanonical, "rad^2"},
            {"estimator.initial_cov.ext_rot", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_ext_rot_cov), Role::kCanonical, "rad^2"},
            {"estimator.initial_cov.ext_pos", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_ext_pos_cov), Role::kCanonical, "m^2"},
            {"estimator.initial_cov.vel", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_vel_cov), Role::kCanonical, "(m/s)^2"},
            {"estimator.initial_cov.bias_gyr", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_bias_gyr_cov), Role::kCanonical, "(rad/s)^2"},
            {"estimator.initial_cov.bias_acc", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_bias_acc_cov), Role::kCanonical, "(m/s^2)^2"},
            {"estimator.initial_cov.moving_vel", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_moving_vel_cov), Role::kCanonical,
             "(m/s)^2; instead of vel when the init window was moving (dynamic start)"},
            {"estimator.initial_cov.moving_bias_acc", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_moving_bias_acc_cov), Role::kCanonical,
             "(m/s^2)^2; instead of bias_acc when the init window was moving"},
            {"estimator.initial_cov.gravity", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.init_gravity_cov), Role::kCanonical,
             "(m/s^2)^2 on the S2 tangent"},
            {"estimator.init.gravity_error_deg", Kind::kDouble, closed(-90, 90),
             PLUMB_FIELD(estimator.init.gravity_error_deg), Role::kCanonical,
             "deg; study perturbation: tilt g0 by this after initialisation (0: none)"},
            {"estimator.init.gravity_error_axis", Kind::kVec3, kAnyValue,
             PLUMB_FIELD(estimator.init.gravity_error_axis), Role::kCanonical,
             "world-frame tilt axis (normalised; its part along g0 is ignored)"},
            {"estimator.init.coupled_bias_acc", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.init.coupled_bias_acc), Role::kCanonical,
             "with the tilt also set b_a1 = b_a0 + R0^T (g1 - g0), so g - R b_a is preserved"},
            {"estimator.noise.imu_scale", Kind::kDouble, left_open(0, 1e6),
             PLUMB_FIELD(estimator.imu_noise_scale), Role::kCanonical,
             "multiplies acc_cov and gyr_cov (study IMU weighting)"},
            {"estimator.noise.bias_walk_scale", Kind::kDouble, left_open(0, 1e6),
             PLUMB_FIELD(estimator.bias_walk_scale), Role::kCanonical,
             "multiplies b_acc_cov and b_gyr_cov"},
            {"estimator.direction_factor.enabled", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.direction_factor.enabled), Role::kCanonical,
             "gravity-direction factor from the same IMU at each accepted correction"},
            {"estimator.direction_factor.sigma_deg", Kind::kDouble, left_open(0, 90),
             PLUMB_FIELD(estimator.direction_factor.sigma_deg), Role::kCanonical,
             "deg, noise of each of the factor's two residual components"},
            {"estimator.ahrs.source", Kind::kChoice, kAnyValue, PLUMB_FIELD(estimator.ahrs.source),
             Role::kCanonical,
             "down direction for the factor: auto (message orientation when valid, else "
             "complementary), message, complementary",
             "auto|message|complementary"},
            {"estimator.ahrs.gain", Kind::kDouble, closed(0, 1000),
             PLUMB_FIELD(estimator.ahrs.gain_per_s), Role::kCanonical,
             "1/s, complementary filter's tilt correction rate toward the accelerometer"},
            {"estimator.ahrs.acc_gate_mps2", Kind::kDouble, kNonNegative,
             PLUMB_FIELD(estimator.ahrs.acc_gate_mps2), Role::kCanonical,
             "m/s^2, tilt corrected only while | |a| - |g| | is below this"},
            {"estimator.yaw_fallback.fixed_start", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.yaw_fallback.fixed_start), Role::kCanonical,
             "sweep start at yaw_fallback.start_deg instead of the first point's azimuth"},
            {"estimator.yaw_fallback.start_deg", Kind::kDouble, closed(-360, 360),
             PLUMB_FIELD(estimator.yaw_fallback.start_deg), Role::kCanonical,
             "deg, azimuth of the sweep's first point (KITTI: 180, behind the car)"},
            {"estimator.yaw_fallback.clockwise", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.yaw_fallback.clockwise), Role::kCanonical,
             "time grows as the azimuth decreases (Velodyne)"},
            {"estimator.yaw_fallback.deskew", Kind::kBool, kAnyValue,
             PLUMB_FIELD(estimator.yaw_fallback.deskew), Role::kCanonical,
             "false: points without time are taken at the scan end (no motion correction)"},
            {"estimator.motion_prior.acc_psd", Kind::kDouble, kNonNegative,
             PLUMB_FIELD(estimator.motion_prior.acc_psd), Role::kCanonical,
             "m^2/s^3, lidar_only: white linear acceleration of the constant-velocity prior"},
            {"estimator.motion_prior.ang_acc_psd", Kind::kDouble, kNonNegative,
             PLUMB_FIELD(estimator.motion_prior.ang_acc_psd), Role::kCanonical,
             "rad^2/s^3, lidar_only: white angular acceleration"},
            {"estimator.motion_prior.init_vel_cov", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.motion_prior.init_vel_cov), Role::kCanonical,
             "(m/s)^2, lidar_only: prior of the initial v = 0"},
            {"estimator.motion_prior.init_angvel_cov", Kind::kDouble, kPositive,
             PLUMB_FIELD(estimator.motion_prior.init_angvel_cov), Role::kCanonical,
             "(rad/s)^2, lidar_only: prior of the initial w = 0"},
        });
}

// Order matters where rows share a destination: rows are applied in table order, so FAST-LIO2's
// launch-file spellings (top level, then mapping.*) come first and plumb's own keys override.
const std::vector<KeySpec>& schema() {
    static const std::vector<KeySpec> kRows = [] {
        std::vector<KeySpec> rows;
        append_fastlio_rows(&rows);
        append_estimator_rows(&rows);
        append_smoother_rows(&rows);
        append_health_rows(&rows);
        append_dds_rows(&rows);
        append_service_rows(&rows);
        append_can_rows(&rows);
        return rows;
    }();
    return kRows;
}

#undef PLUMB_FIELD

std::string format_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", v);
    return buf;
}

// The shortest text that reads back to the same double, so a dumped config round-trips.
std::string shortest(double v) {
    char buf[32];
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
    return ec == std::errc() ? std::string(buf, ptr) : format_number(v);
}

std::string layout_names() {
    std::string names;
    for (int i = 0; i < core::kNumLayouts; ++i) {
        if (i > 0) names += ", ";
        names += core::layout_name(static_cast<core::LayoutId>(i));
    }
    return names;
}

std::string describe_number(const char* what, const Limits& l) {
    const bool has_lo = std::isfinite(l.lo);
    const bool has_hi = std::isfinite(l.hi);
    std::string s = what;
    if (has_lo && has_hi) {
        s += " in " + std::string(l.lo_open ? "(" : "[") + format_number(l.lo) + ", " +
             format_number(l.hi) + "]";
    } else if (has_lo) {
        s += std::string(l.lo_open ? " > " : " >= ") + format_number(l.lo);
    } else if (has_hi) {
        s += " <= " + format_number(l.hi);
    }
    return s;
}

std::string describe(const KeySpec& row) {
    switch (row.kind) {
        case Kind::kDouble:
            return describe_number("a number", row.limits);
        case Kind::kInt:
        case Kind::kSize:
            return describe_number("an integer", row.limits);
        case Kind::kBool:
            return "true or false";
        case Kind::kFalseOnly:
            return "false";
        case Kind::kString:
            return "a string";
        case Kind::kChoice: {
            std::string list(row.choices);
            std::replace(list.begin(), list.end(), '|', ',');
            return "one of " + list;
        }
        case Kind::kVec3:
            return "a sequence of 3 numbers";
        case Kind::kRotation:
            return "a sequence of 9 numbers (row-major rotation matrix, orthonormal within 1e-6, "
                   "det +1)";
        case Kind::kLayout:
            return "one of " + layout_names();
        case Kind::kLidarType:
            return "1 (Livox), 2 (Velodyne), 3 (Ouster), 4 (Hesai) or 5 (generic)";
        case Kind::kTimeUnit:
            return "0 (s), 1 (ms), 2 (us) or 3 (ns)";
        case Kind::kNearby:
            return "1, 7, 19 or 27";
    }
    return "";
}

std::string render(const ConfigError& e, const std::string& origin) {
    std::string s = e.origin.empty() ? origin : e.origin;
    if (e.line > 0) s += ":" + std::to_string(e.line);
    s += ": error: ";
    if (!e.key.empty()) s += e.key + ": ";
    return s + e.message;
}

int line_of(const YAML::Node& node) {
    const YAML::Mark mark = node.Mark();
    return mark.is_null() ? -1 : mark.line + 1;  // yaml-cpp counts from 0
}

std::string node_text(const YAML::Node& node) {
    switch (node.Type()) {
        case YAML::NodeType::Scalar:
            return (node.Tag() == "!" ? "string \"" : "'") + node.Scalar() +
                   (node.Tag() == "!" ? "\"" : "'");
        case YAML::NodeType::Sequence:
            return "a sequence of " + std::to_string(node.size());
        case YAML::NodeType::Map:
            return "a mapping";
        case YAML::NodeType::Null:
        case YAML::NodeType::Undefined:
            break;
    }
    return "nothing";
}

// A plain (unquoted) scalar: quoted numbers are strings, as they are to ROS parameters.
bool plain_scalar(const YAML::Node& node) { return node.IsScalar() && node.Tag() != "!"; }

bool to_double(const YAML::Node& node, double* out) {
    if (!plain_scalar(node)) return false;
    std::string_view text = node.Scalar();
    if (!text.empty() && text.front() == '+') text.remove_prefix(1);
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v)) return false;
    *out = v;
    return true;
}

bool to_integer(const YAML::Node& node, long long* out) {
    if (!plain_scalar(node)) return false;
    std::string_view text = node.Scalar();
    if (!text.empty() && text.front() == '+') text.remove_prefix(1);
    // Hexadecimal as YAML 1.2 writes it (0x1A0): CAN ids are given that way.
    int base = 10;
    if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
        text.remove_prefix(2);
        base = 16;
    }
    long long v = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v, base);
    if (ec != std::errc() || ptr != text.data() + text.size()) return false;
    *out = v;
    return true;
}

// YAML 1.1 spellings (as yaml-cpp and ROS read them), plus 0/1 that FAST-LIO2's files use.
bool to_bool(const YAML::Node& node, bool* out) {
    if (!plain_scalar(node)) return false;
    std::string text = node.Scalar();
    std::transform(text.begin(), text.end(), text.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    static const std::set<std::string> kTrue = {"true", "yes", "on", "y", "1"};
    static const std::set<std::string> kFalse = {"false", "no", "off", "n", "0"};
    if (kTrue.count(text) != 0) {
        *out = true;
        return true;
    }
    if (kFalse.count(text) != 0) {
        *out = false;
        return true;
    }
    return false;
}

bool in_limits(double v, const Limits& l) {
    if (l.lo_open ? !(v > l.lo) : !(v >= l.lo)) return false;
    return v <= l.hi;
}

// Reads `n` finite numbers of a sequence; on failure `bad` is the offending node.
bool to_numbers(const YAML::Node& node, std::size_t n, double* out, YAML::Node* bad) {
    if (!node.IsSequence() || node.size() != n) {
        *bad = node;
        return false;
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!to_double(node[i], &out[i])) {
            *bad = node[i];
            return false;
        }
    }
    return true;
}

template <class T>
void assign(const Dest& dest, PlumbConfig* config, const T& value) {
    if (const auto* field = std::get_if<Field<T>>(&dest)) (*field)(*config) = value;
}

// Parses one value against its row and writes it to the row's destination.
bool apply(const KeySpec& row, const YAML::Node& value, PlumbConfig* config, ConfigError* err) {
    err->key = std::string(row.path);
    err->line = line_of(value);
    const auto fail = [&](const YAML::Node& where, const std::string& extra) {
        if (line_of(where) > 0) err->line = line_of(where);
        err->message = "expected " + describe(row) + ", got " + node_text(where) + extra;
        return false;
    };
    switch (row.kind) {
        case Kind::kDouble: {
            double v = 0.0;
            if (!to_double(value, &v) || !in_limits(v, row.limits)) return fail(value, "");
            assign(row.dest, config, v);
            return true;
        }
        case Kind::kInt:
        case Kind::kSize: {
            long long v = 0;
            if (!to_integer(value, &v) || !in_limits(static_cast<double>(v), row.limits)) {
                return fail(value, "");
            }
            if (row.kind == Kind::kInt) {
                assign(row.dest, config, static_cast<int>(v));
            } else {
                assign(row.dest, config, static_cast<std::size_t>(v));
            }
            return true;
        }
        case Kind::kBool: {
            bool v = false;
            if (!to_bool(value, &v)) return fail(value, "");
            assign(row.dest, config, v);
            return true;
        }
        case Kind::kFalseOnly: {
            bool v = false;
            if (!to_bool(value, &v)) return fail(value, "");
            if (v) return fail(value, " (" + std::string(row.note) + ")");
            return true;
        }
        case Kind::kString:
            if (!value.IsScalar()) return fail(value, "");
            assign(row.dest, config, value.Scalar());
            return true;
        case Kind::kChoice: {
            if (!plain_scalar(value)) return fail(value, "");
            const std::string v = value.Scalar();
            std::string_view rest = row.choices;
            for (;;) {
                const std::size_t bar = rest.find('|');
                if (rest.substr(0, bar) == v) {
                    assign(row.dest, config, v);
                    return true;
                }
                if (bar == std::string_view::npos) return fail(value, "");
                rest.remove_prefix(bar + 1);
            }
        }
        case Kind::kVec3: {
            double v[3];
            YAML::Node bad;
            if (!to_numbers(value, 3, v, &bad)) return fail(bad, "");
            assign(row.dest, config, Eigen::Vector3d(v[0], v[1], v[2]));
            return true;
        }
        case Kind::kRotation: {
            double v[9];
            YAML::Node bad;
            if (!to_numbers(value, 9, v, &bad)) return fail(bad, "");
            const Eigen::Matrix3d R =
                Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v);
            const double ortho_err =
                (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
            const double det = R.determinant();
            if (ortho_err > kRotationTolerance || std::abs(det - 1.0) > kRotationTolerance) {
                return fail(value, " with |R R^T - I|_max = " + format_number(ortho_err) +
                                       " and det = " + format_number(det));
            }
            assign(row.dest, config, R);
            return true;
        }
        case Kind::kLayout: {
            core::LayoutId id{};
            if (!value.IsScalar() || !core::parse_layout(value.Scalar(), &id)) {
                return fail(value, "");
            }
            assign(row.dest, config, id);
            return true;
        }
        case Kind::kLidarType: {
            long long v = 0;
            if (!to_integer(value, &v) || v < 1 || v > 5) return fail(value, "");
            assign(row.dest, config, static_cast<LidarType>(v));
            return true;
        }
        case Kind::kTimeUnit: {
            long long v = 0;
            if (!to_integer(value, &v) || v < 0 || v > 3) return fail(value, "");
            assign(row.dest, config, static_cast<TimeUnit>(v));
            return true;
        }
        case Kind::kNearby: {
            long long v = 0;
            if (!to_integer(value, &v) || (v != 1 && v != 7 && v != 19 && v != 27)) {
                return fail(value, "");
            }
            assign(row.dest, config, static_cast<int>(v));
            return true;
        }
    }
    return fail(value, "");
}

const KeySpec* find_row(std::string_view path) {
    for (const auto& row : schema()) {
        if (row.path == path) return &row;
    }
    return nullptr;
}

bool is_section(std::string_view path) {
    for (const auto& row : schema()) {
        if (row.path.size() > path.size() && row.path.substr(0, path.size()) == path &&
            row.path[path.size()] == '.') {
            return true;
        }
    }
    return false;
}

// The names directly under `prefix` ("" for the top level), for unknown-key messages.
std::string names_under(std::string_view prefix, bool sections) {
    std::vector<std::string> names;
    for (const auto& row : schema()) {
        std::string_view rest = row.path;
        if (!prefix.empty()) {
            if (rest.size() <= prefix.size() || rest.substr(0, prefix.size()) != prefix ||
                rest[prefix.size()] != '.') {
                continue;
            }
            rest.remove_prefix(prefix.size() + 1);
        }
        const std::size_t dot = rest.find('.');
        if ((dot != std::string_view::npos) != sections) continue;
        std::string name(rest.substr(0, dot));
        if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
    }
    std::string joined;
    for (const auto& n : names) joined += (joined.empty() ? "" : ", ") + n;
    return joined;
}

struct Assignment {
    const KeySpec* row;
    YAML::Node value;
};

// Walks one mapping, recursing into sections and collecting leaf assignments.
bool walk(const YAML::Node& map, const std::string& prefix, std::vector<Assignment>* out,
          ConfigError* err) {
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
        // yaml-cpp iterators yield temporaries: hold the nodes by value, not by reference.
        const YAML::Node key = it->first;
        const YAML::Node value = it->second;
        if (!key.IsScalar()) {
            *err = {line_of(key), prefix, "keys must be plain names"};
            return false;
        }
        const std::string path = prefix.empty() ? key.Scalar() : prefix + "." + key.Scalar();
        if (!seen.insert(key.Scalar()).second) {
            *err = {line_of(key), path, "duplicate key"};
            return false;
        }
        if (const KeySpec* row = find_row(path)) {
            if (value.IsNull()) {
                *err = {line_of(key), path, "expected " + describe(*row) + ", got nothing"};
                return false;
            }
            out->push_back({row, value});
            continue;
        }
        if (is_section(path)) {
            if (value.IsNull()) continue;  // `publish:` with nothing under it
            if (!value.IsMap()) {
                *err = {line_of(value), path,
                        "expected a section (keys: " + names_under(path, false) + "), got " +
                            node_text(value)};
                return false;
            }
            if (!walk(value, path, out, err)) return false;
            continue;
        }
        if (prefix.empty()) {
            *err = {line_of(key), "",
                    "unknown section '" + path + "'; known sections: " + names_under("", true) +
                        "; known top-level keys (FAST-LIO2 launch parameters): " +
                        names_under("", false)};
        } else {
            std::string known = names_under(prefix, false);
            const std::string sub = names_under(prefix, true);
            if (!sub.empty()) known += "; subsections: " + sub;
            *err = {line_of(key), path, "unknown key; known keys in '" + prefix + "': " + known};
        }
        return false;
    }
    return true;
}

// Rules that tie several keys together, checked after every key is applied.
bool check_cross(const PlumbConfig& c, const std::map<std::string, KeyLocation>& lines,
                 ConfigError* err) {
    const CrossCheck cc(lines);
    const PreprocessConfig& pre = c.preprocess;
    if (pre.det_range_m <= pre.blind_m) {
        return cc.fail({"preprocess.det_range", "mapping.det_range", "preprocess.blind"},
                       "det_range (" + format_number(pre.det_range_m) + " m) must exceed blind (" +
                           format_number(pre.blind_m) + " m)",
                       err);
    }
    if (pre.filter_size_surf_m > 0.0 && pre.filter_size_surf_m < kMinLeafM) {
        return cc.fail(
            {"preprocess.filter_size_surf", "mapping.filter_size_surf", "filter_size_surf"},
            "expected 0 (no downsampling) or a leaf >= " + format_number(kMinLeafM) + " m, got " +
                format_number(pre.filter_size_surf_m),
            err);
    }
    if (!pre.time_field_nsec.empty() && pre.time_field.empty()) {
        return cc.fail({"preprocess.time_field_nsec", "preprocess.time_field"},
                       "a split time needs preprocess.time_field too (the seconds field, e.g. "
                       "time_sec)",
                       err);
    }
    const core::EstimatorConfig& est = c.estimator;
    if (!est.proxy.enabled && (est.proxy.null_gravity || est.proxy.null_bias_acc)) {
        return cc.fail({"estimator.proxy.null_gravity", "estimator.proxy.null_bias_acc"},
                       "correction nulling needs estimator.proxy.enabled: true", err);
    }
    if (est.proxy.enabled && est.layout != core::LayoutId::kOnline) {
        return cc.fail({"estimator.proxy.enabled", "estimator.layout"},
                       "the proxy mode keeps the 23D online layout; got layout " +
                           std::string(core::layout_name(est.layout)),
                       err);
    }
    // The IMU-free layout and the IMU topic go together (a LiDAR-only rig says so twice).
    if (!core::layout_uses_imu(est.layout) && !c.common.imu_topic.empty()) {
        return cc.fail({"common.imu_topic", "estimator.layout"},
                       "layout lidar_only reads no IMU; set common.imu_topic: \"\" (got \"" +
                           c.common.imu_topic + "\")",
                       err);
    }
    if (core::layout_uses_imu(est.layout) && c.common.imu_topic.empty() && !c.can.enabled) {
        return cc.fail({"common.imu_topic", "estimator.layout"},
                       "layout " + std::string(core::layout_name(est.layout)) +
                           " needs an IMU topic; set common.imu_topic, or estimator.layout: "
                           "lidar_only for a rig without IMU",
                       err);
    }
    if (!core::layout_uses_imu(est.layout) && (est.direction_factor.enabled || c.can.enabled)) {
        return cc.fail({"estimator.layout", "estimator.direction_factor.enabled", "can.enabled"},
                       "layout lidar_only uses no IMU: the direction factor and the CAN IMU "
                       "input need one",
                       err);
    }
    const bool has_ext =
        est.layout == core::LayoutId::kOnline || est.layout == core::LayoutId::kFixG ||
        est.layout == core::LayoutId::kFixBa || est.layout == core::LayoutId::kFixGBa;
    if (est.update.estimate_extrinsic && !has_ext) {
        return cc.fail({"mapping.extrinsic_est_en", "estimator.layout"},
                       "online extrinsic estimation needs a layout that carries the extrinsic; " +
                           std::string(core::layout_name(est.layout)) + " does not",
                       err);
    }
    const Eigen::Vector3d& axis = est.init.gravity_error_axis;
    if (!(axis.norm() > 1e-9)) {
        return cc.fail({"estimator.init.gravity_error_axis"},
                       "the tilt axis must not be zero (default [1, 0, 0])", err);
    }
    // In the gravity-aligned world g0 is vertical: a vertical axis cannot tilt it. (Without the
    // alignment g0 is only known at run time; the core then picks a tangent axis and says so.)
    if (est.init.gravity_error_deg != 0.0 && est.init.gravity_aligned_world &&
        std::hypot(axis.x(), axis.y()) < 1e-3 * axis.norm()) {
        return cc.fail({"estimator.init.gravity_error_axis", "estimator.init.gravity_error_deg",
                        "estimator.init.gravity_aligned_world"},
                       "the tilt axis is vertical, along g0 in the gravity-aligned world; give a "
                       "horizontal axis such as [1, 0, 0]",
                       err);
    }
    return check_health(c, cc, err) && check_dds(c, cc, err) && check_service(c, cc, err) &&
           check_can(c, cc, err) && check_smoother(c, cc, err);
}

// Sections in first-appearance order (the table's), for dump_config.
struct DumpTree {
    std::vector<std::pair<std::string, DumpTree>> children;
    YAML::Node leaf;

    DumpTree& child(std::string_view name) {
        for (auto& [n, c] : children) {
            if (n == name) return c;
        }
        children.emplace_back(std::string(name), DumpTree{});
        return children.back().second;
    }
    void emit(YAML::Emitter* out) const {
        *out << YAML::BeginMap;
        for (const auto& [name, c] : children) {
            *out << YAML::Key << name << YAML::Value;
            if (c.children.empty()) {
                *out << c.leaf;
            } else {
                c.emit(out);
            }
        }
        *out << YAML::EndMap;
    }
};

// Turns "a.b.c=VALUE" into the document {a: {b: {c: VALUE}}}. Returns the dotted path, or an
// error message.
Expected<std::string> apply_override(YAML::Node* doc, const std::string& text) {
    const std::size_t eq = text.find('=');
    if (eq == std::string::npos || eq == 0) {
        return Error{"--set '" + text + "': expected KEY=VALUE, e.g. mapping.acc_cov=0.2"};
    }
    const std::string path = text.substr(0, eq);
    std::vector<std::string> parts;
    for (std::size_t start = 0;;) {
        const std::size_t dot = path.find('.', start);
        parts.push_back(path.substr(start, dot == std::string::npos ? dot : dot - start));
        if (parts.back().empty()) return Error{"--set '" + text + "': empty key in '" + path + "'"};
        if (dot == std::string::npos) break;
        start = dot + 1;
    }
    YAML::Node value;
    try {
        value = YAML::Load(text.substr(eq + 1));
    } catch (const YAML::Exception& e) {
        return Error{"--set '" + text + "': the value is not YAML: " + e.msg};
    }
    if (value.IsNull()) return Error{"--set '" + text + "': no value"};
    for (std::size_t i = parts.size(); i-- > 0;) {
        YAML::Node map(YAML::NodeType::Map);
        map[parts[i]] = value;
        value = map;
    }
    *doc = value;
    return path;
}

// One YAML document of the configuration: the file being loaded, a file it includes, or one
// --set override. Layers apply in order, so a later layer's keys win.
struct Layer {
    std::string origin;  // for messages: the file, or "FILE (--set KEY=VALUE)"
    YAML::Node root;
    bool is_override = false;  // its lines are not a file's: messages name none
};

// How deep includes nest (a file, its base, the base's base, ...) before it is an error.
constexpr std::size_t kMaxIncludeDepth = 8;
constexpr const char* kIncludeKey = "include";

bool read_text(const std::string& path, std::string* text) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::ostringstream out;
    out << in.rdbuf();
    *text = out.str();
    return !in.bad();
}

bool parse_yaml(const std::string& text, YAML::Node* root, ConfigError* err) {
    try {
        *root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        err->line = e.mark.is_null() ? -1 : e.mark.line + 1;
        err->key.clear();
        err->message = "YAML syntax error: " + e.msg;
        return false;
    }
    if (!root->IsNull() && !root->IsMap()) {
        *err = {line_of(*root), "",
                "expected a mapping of sections (" + names_under("", true) + "), got " +
                    node_text(*root)};
        return false;
    }
    return true;
}

// The files a document's top-level `include:` names (one name or a sequence), resolved against
// the directory of `origin`; the key is removed from the document.
bool take_includes(YAML::Node* root, const std::string& origin, std::vector<std::string>* paths,
                   int* line, ConfigError* err) {
    paths->clear();
    const YAML::Node& doc = *root;  // const: looking a key up must not add it
    if (!doc.IsMap() || !doc[kIncludeKey]) return true;
    const YAML::Node node = doc[kIncludeKey];
    *line = line_of(node);
    std::vector<YAML::Node> names;
    if (node.IsSequence()) {
        for (std::size_t i = 0; i < node.size(); ++i) names.push_back(node[i]);
    } else {
        names.push_back(node);
    }
    const std::filesystem::path dir = std::filesystem::path(origin).parent_path();
    for (const YAML::Node& name : names) {
        if (!name.IsScalar() || name.Scalar().empty()) {
            *err = {line_of(name), kIncludeKey,
                    "expected a file name or a sequence of file names, got " + node_text(name)};
            return false;
        }
        const std::filesystem::path p(name.Scalar());
        paths->push_back((p.is_absolute() ? p : dir / p).lexically_normal().string());
    }
    root->remove(kIncludeKey);
    return true;
}

// Appends the layers of `text` (read from `origin`): first, depth first, those of the files it
// includes, then its own, so the including file's keys override its bases'. `chain` holds the
// files being included, outermost first, for the cycle and depth checks.
bool collect_layers(const std::string& text, const std::string& origin,
                    std::vector<std::string>* chain, std::vector<Layer>* layers, ConfigError* err) {
    Layer layer{origin, YAML::Node(), false};
    std::vector<std::string> includes;
    int line = -1;
    if (!parse_yaml(text, &layer.root, err) ||
        !take_includes(&layer.root, origin, &includes, &line, err)) {
        err->origin = origin;
        return false;
    }
    for (const std::string& path : includes) {
        const auto fail = [&](const std::string& message) {
            *err = {line, kIncludeKey, message, origin};
            return false;
        };
        std::error_code ec;
        const std::string id = std::filesystem::weakly_canonical(path, ec).string();
        if (std::find(chain->begin(), chain->end(), id) != chain->end()) {
            std::string cycle;
            for (const std::string& f : *chain) cycle += f + " -> ";
            return fail("include cycle: " + cycle + id);
        }
        if (chain->size() >= kMaxIncludeDepth) {
            return fail("'" + path + "': includes nest deeper than " +
                        std::to_string(kMaxIncludeDepth) + " files");
        }
        std::string included;
        if (!read_text(path, &included)) {
            return fail("cannot read included file '" + path + "': " + std::strerror(errno));
        }
        chain->push_back(id);
        if (!collect_layers(included, path, chain, layers, err)) return false;
        chain->pop_back();
    }
    layers->push_back(std::move(layer));
    return true;
}

// The --set overrides as layers after the files, in command-line order.
bool override_layers(const std::vector<std::string>& overrides, const std::string& origin,
                     std::vector<Layer>* layers, std::string* error) {
    for (const std::string& o : overrides) {
        YAML::Node doc;
        auto path = apply_override(&doc, o);
        if (!path) {
            *error = origin + ": error: " + path.error();
            return false;
        }
        layers->push_back({origin + " (--set " + o + ")", doc, true});
    }
    return true;
}

// Walks every layer against the table. A file's own keys apply in table order, so that plumb's
// keys override FAST-LIO2's aliases of the same field; an override's in its own order, after
// every file, so that one always wins, alias or not.
bool collect_assignments(const std::vector<Layer>& layers, std::vector<Assignment>* out,
                         std::vector<std::size_t>* layer_of, ConfigError* err) {
    for (std::size_t l = 0; l < layers.size(); ++l) {
        const Layer& layer = layers[l];
        std::vector<Assignment> mine;
        if (layer.root.IsMap() && !walk(layer.root, "", &mine, err)) {
            err->origin = layer.origin;
            if (layer.is_override) err->line = -1;
            return false;
        }
        if (!layer.is_override) {
            // Indices are sorted, not the nodes: assigning a YAML::Node rebinds the document.
            std::vector<std::size_t> order(mine.size());
            for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
            std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
                return mine[a].row < mine[b].row;
            });
            for (const std::size_t i : order) out->push_back(mine[i]);
        } else {
            out->insert(out->end(), mine.begin(), mine.end());
        }
        layer_of->resize(out->size(), l);
    }
    return true;
}

}  // namespace

Expected<PlumbConfig> parse_config(const std::string& yaml_text, const std::string& origin,
                                   const std::vector<std::string>& overrides) {
    PlumbConfig config;
    config.source_file = origin;
    ConfigError err;
    std::vector<Layer> layers;
    std::string override_error;
    try {
        std::vector<std::string> chain;
        std::error_code ec;
        chain.push_back(std::filesystem::weakly_canonical(origin, ec).string());
        if (!collect_layers(yaml_text, origin, &chain, &layers, &err)) {
            return Error{render(err, origin)};
        }
        if (!override_layers(overrides, origin, &layers, &override_error)) {
            return Error{override_error};
        }
        std::vector<Assignment> assignments;
        std::vector<std::size_t> layer_of;
        if (!collect_assignments(layers, &assignments, &layer_of, &err)) {
            return Error{render(err, origin)};
        }
        std::map<std::string, KeyLocation> lines;
        for (std::size_t k = 0; k < assignments.size(); ++k) {
            const Assignment& a = assignments[k];
            const Layer& layer = layers[layer_of[k]];
            if (!apply(*a.row, a.value, &config, &err)) {
                err.origin = layer.origin;
                if (layer.is_override) err.line = -1;
                return Error{render(err, origin)};
            }
            lines[std::string(a.row->path)] =
                layer.is_override ? KeyLocation{} : KeyLocation{line_of(a.value), layer.origin};
        }
        err = ConfigError{};
        if (!check_cross(config, lines, &err)) return Error{render(err, origin)};
        // The yaw-based time fallback needs the sweep length; FAST-LIO2 derives it the same way.
        config.estimator.scan_period_s = 1.0 / config.preprocess.scan_rate_hz;
    } catch (const YAML::Exception& e) {
        // Not expected from the accessors used above; kept so bad input never escapes as a throw.
        ConfigError bad{e.mark.is_null() ? -1 : e.mark.line + 1, "", e.msg};
        return Error{render(bad, origin)};
    }
    return config;
}

Expected<PlumbConfig> load_config(const std::string& path) { return load_config(path, {}); }

Expected<PlumbConfig> load_config(const std::string& path,
                                  const std::vector<std::string>& overrides) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        return Error{"cannot open config file '" + path + "': " + std::strerror(errno)};
    }
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) return Error{"cannot read config file '" + path + "'"};
    return parse_config(text.str(), path, overrides);
}

std::vector<ConfigKeyInfo> config_keys() {
    std::vector<ConfigKeyInfo> keys;
    for (const auto& row : schema()) {
        std::string note(row.note);
        if (row.role == Role::kUnused && note.rfind("unused", 0) != 0) {
            note = "accepted, unused: " + note;
        }
        keys.push_back({std::string(row.path), describe(row), note});
    }
    return keys;
}

std::string dump_config(const PlumbConfig& config) {
    PlumbConfig copy = config;  // the field accessors take a mutable config
    DumpTree root;
    for (const auto& row : schema()) {
        if (row.role != Role::kCanonical) continue;
        YAML::Node value;
        std::visit(
            [&](auto field) {
                using F = decltype(field);
                if constexpr (std::is_same_v<F, std::monostate>) {
                    return;
                } else {
                    using T = std::remove_reference_t<decltype(field(copy))>;
                    const T& v = field(copy);
                    if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
                        for (int i = 0; i < 3; ++i) value.push_back(shortest(v[i]));
                        value.SetStyle(YAML::EmitterStyle::Flow);
                    } else if constexpr (std::is_same_v<T, Eigen::Matrix3d>) {
                        for (int r = 0; r < 3; ++r) {
                            for (int k = 0; k < 3; ++k) value.push_back(shortest(v(r, k)));
                        }
                        value.SetStyle(YAML::EmitterStyle::Flow);
                    } else if constexpr (std::is_same_v<T, core::LayoutId>) {
                        value = std::string(core::layout_name(v));
                    } else if constexpr (std::is_enum_v<T>) {
                        value = static_cast<int>(v);
                    } else if constexpr (std::is_same_v<T, double>) {
                        value = shortest(v);
                    } else {
                        value = v;
                    }
                }
            },
            row.dest);
        if (value.IsNull()) continue;
        // Descend (creating) along the dotted path, then set the leaf.
        DumpTree* node = &root;
        std::string_view rest = row.path;
        for (std::size_t dot = rest.find('.'); dot != std::string_view::npos;
             dot = rest.find('.')) {
            node = &node->child(rest.substr(0, dot));
            rest.remove_prefix(dot + 1);
        }
        node->child(rest).leaf = value;
    }
    YAML::Emitter out;
    root.emit(&out);
    return std::string(out.c_str()) + "\n";
}

}  // namespace plumb::io
