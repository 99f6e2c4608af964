// Plain data types that cross the core's boundary. Fixed layout, trivially copyable where the
// service rings need it; every field carries its unit and frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace plumb::core {

// One IMU sample in the IMU frame. Accelerations are specific force in m/s^2 (the loader
// converts g units before they reach the core; see Initializer for the detection).
struct ImuSample {
    double stamp_s = 0.0;
    Eigen::Vector3d gyr_radps = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_mps2 = Eigen::Vector3d::Zero();
    // The attitude the IMU itself reported (sensor_msgs/Imu orientation), when it sent a valid
    // one: the IMU frame in the sensor's own z-up world frame (REP-103/145). The decoder sets it
    // only for orientation_covariance[0] != -1 and a unit quaternion; simulated streams carry
    // none, and the AHRS then runs its complementary filter.
    bool has_orientation = false;
    Eigen::Quaterniond q_world_imu = Eigen::Quaterniond::Identity();
};

// One LiDAR return in the LiDAR frame. `time_s` is the offset from the scan's start stamp.
struct LidarPoint {
    float x_m = 0.0F;
    float y_m = 0.0F;
    float z_m = 0.0F;
    float intensity = 0.0F;
    float time_s = 0.0F;
    std::uint16_t ring = 0;
    std::uint16_t reserved = 0;
};
static_assert(sizeof(LidarPoint) == 24, "LidarPoint is a wire-stable 24-byte record");

// A scan: the points of one sweep, with the absolute start stamp. The owner reserves `points`
// once (capacity from config); the core only reads it.
struct Scan {
    double start_stamp_s = 0.0;
    // Largest per-point offset; scan end = start_stamp_s + duration_s.
    double duration_s = 0.0;
    // False when the source had no per-point time field (deskew is then refused unless the
    // yaw-based fallback is configured).
    bool has_point_time = true;
    std::vector<LidarPoint> points;

    double end_stamp_s() const { return start_stamp_s + duration_s; }
};

}  // namespace plumb::core
