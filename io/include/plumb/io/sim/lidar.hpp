// The three simulated LiDAR rigs: firing patterns, ranges, noise and the LiDAR-IMU extrinsic.
// These values are the ones config/<rig>.yaml states (FAST-LIO2 convention:
// p_imu = R_imu_lidar p_lidar + t_imu_lidar), so a simulated bag replays with that file as is.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::sim {

enum class LidarKind { kVlp16, kOs1_64, kAvia };

const char* to_string(LidarKind l);
io::Expected<LidarKind> parse_lidar(const std::string& name);

struct LidarRig {
    LidarKind kind = LidarKind::kVlp16;
    std::string name;         // "vlp16"
    std::string lidar_topic;  // "/velodyne_points"
    std::string imu_topic;    // "/imu/data"
    std::string lidar_frame;  // header frame_id
    std::string config_file;  // "config/vlp16.yaml", relative to the repository root
    Eigen::Matrix3d R_imu_lidar = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t_imu_lidar_m = Eigen::Vector3d::Zero();
    double min_range_m = 0.5;
    double max_range_m = 100.0;
    double range_sigma_m = 0.02;
    double scan_period_s = 0.1;
    int rings = 16;      // spinning: rings; Livox: lines
    int columns = 1800;  // spinning: firings per sweep; Livox: points per line per frame
};

const LidarRig& lidar_rig(LidarKind kind);

// One ray of a sweep, in the LiDAR frame, at time_s from the sweep start.
struct LidarRay {
    Eigen::Vector3d dir = Eigen::Vector3d::UnitX();  // unit
    float time_s = 0.0F;
    std::uint16_t ring = 0;
};

// Rays of sweep `index` (0-based; sweep k starts k * scan_period_s after the sequence start) in
// firing order, i.e. non-decreasing time_s in [0, scan_period_s). Spinning LiDARs repeat the
// same sweep; the Livox rosette never repeats, so its rays depend on the index.
void sweep_rays(const LidarRig& rig, std::int64_t index, std::vector<LidarRay>* rays);

// Elevation of ring r (spinning rigs), radians.
double ring_elevation_rad(const LidarRig& rig, int ring);

}  // namespace plumb::sim
