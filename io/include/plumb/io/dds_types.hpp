// Plain structs for the daemon's DDS outputs (odometry, health, tf, registered cloud) and the
// topic names the adapters use, with no Cyclone DDS dependency: the service fills these and
// plumb::io::DdsWriter (dds.hpp) converts them to the ROS 2 wire types.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "plumb/core/health.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io {

// nav_msgs/Odometry: the bag writer's OdometryMsg is the same struct. header.frame_id is the
// world frame, child_frame_id the body; the twist is in the child frame (ROS convention);
// covariances are row-major 6x6 over (x, y, z, rot x, rot y, rot z).
using OdometrySample = OdometryMsg;

// One geometry_msgs/TransformStamped: T_parent_child. A TFMessage carries one or more.
struct TransformSample {
    std::int64_t stamp_ns = 0;
    std::string parent_frame_id;
    std::string child_frame_id;
    Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

// A scan's points in the world frame, published as a PointCloud2 with float32 x, y, z
// (point_step 12) when `intensity` is empty, or x, y, z, intensity (point_step 16) with one
// intensity per point.
struct RegisteredCloudSample {
    std::int64_t stamp_ns = 0;
    std::string frame_id;
    std::vector<Eigen::Vector3f> points_m;
    std::vector<float> intensity;
};

// The health level is the core's (plumb/core/health.hpp), carried on the wire as its uint8.
using HealthLevel = core::HealthLevel;

// plumb_msgs/Health (io/idl/plumb_msgs.idl), field for field.
struct HealthSample {
    std::int64_t stamp_ns = 0;
    std::string frame_id;
    HealthLevel level = HealthLevel::kOk;
    std::uint32_t status_bits = 0;
    std::string message;  // the worst current condition, one line

    std::string layout;
    std::uint32_t dim = 0;
    Eigen::Vector3d gravity_mps2 = Eigen::Vector3d::Zero();
    double gravity_norm_mps2 = 0.0;
    Eigen::Vector3d bias_acc_mps2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_gyr_radps = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();

    double correction_gap_s = 0.0;
    double correction_gap_longest_s = 0.0;
    std::uint32_t effective_points = 0;
    std::uint64_t corrections = 0;
    std::uint64_t rejections = 0;

    std::uint32_t resets = 0;
    std::string last_reset_reason;
    std::uint32_t switches = 0;
    std::int64_t last_switch_stamp_ns = 0;
    std::string layout_before;
    std::string layout_after;

    std::uint64_t imu_received = 0;
    std::uint64_t scans_received = 0;
    std::uint64_t imu_dropped = 0;       // ring overflow
    std::uint64_t scans_dropped = 0;     // ring overflow or late, dropped whole
    std::uint64_t imu_rejected = 0;      // bad samples
    std::uint64_t scans_rejected = 0;    // bad clouds
    std::uint64_t points_nonfinite = 0;  // NaN / inf points removed from otherwise good clouds

    double core_ms_last = 0.0;
    double core_ms_p50 = 0.0;
    double core_ms_p99 = 0.0;
    double latency_ms_last = 0.0;  // scan's last point time to pose published
    double latency_ms_p50 = 0.0;
    double latency_ms_p99 = 0.0;
    double scan_rate_hz = 0.0;
    bool heartbeat = false;               // sent between scans (no new pose): a sensor outage
    std::uint64_t dds_peers_refused = 0;  // DDS Security refusals of remote participants
};

using core::to_string;  // of a HealthLevel: "OK", "WARN", "ERROR"

// ROS 2's DDS name of a ROS topic: "/velodyne_points" and "velodyne_points" both give
// "rt/velodyne_points" (rmw_cyclonedds' "rt" prefix for topics).
std::string ros2_dds_topic(const std::string& ros_topic);

// Every topic the adapters use, with the empty input topics resolved from `common`.
struct DdsTopics {
    std::string lidar;
    std::string imu;
    std::string odom;
    std::string health;
    std::string tf;
    std::string cloud;
};
DdsTopics resolve_dds_topics(const PlumbConfig& config);

}  // namespace plumb::io
