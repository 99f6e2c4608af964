// Wire-level message structs shared by the bag reader/writer and (later) the DDS adapters.
// They mirror the ROS message definitions field by field, without any ROS dependency, so a
// decoder is tested once and used for every transport.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace plumb::io {

struct Header {
    std::uint32_t seq = 0;
    std::int64_t stamp_ns = 0;  // sec * 1e9 + nanosec
    std::string frame_id;

    double stamp_s() const { return static_cast<double>(stamp_ns) * 1e-9; }
};

// sensor_msgs/PointField datatypes.
enum class PointFieldType : std::uint8_t {
    kInt8 = 1,
    kUint8 = 2,
    kInt16 = 3,
    kUint16 = 4,
    kInt32 = 5,
    kUint32 = 6,
    kFloat32 = 7,
    kFloat64 = 8,
};

struct PointField {
    std::string name;
    std::uint32_t offset = 0;
    std::uint8_t datatype = 0;  // PointFieldType, kept raw so bad values can be reported
    std::uint32_t count = 1;
};

struct PointCloud2Msg {
    Header header;
    std::uint32_t height = 1;
    std::uint32_t width = 0;
    std::vector<PointField> fields;
    bool is_bigendian = false;
    std::uint32_t point_step = 0;
    std::uint32_t row_step = 0;
    std::vector<std::uint8_t> data;
    bool is_dense = false;
};

// livox_ros_driver/CustomPoint and CustomMsg.
struct LivoxPoint {
    std::uint32_t offset_time_ns = 0;  // from timebase
    float x_m = 0.0F;
    float y_m = 0.0F;
    float z_m = 0.0F;
    std::uint8_t reflectivity = 0;
    std::uint8_t tag = 0;
    std::uint8_t line = 0;
};

struct LivoxCustomMsg {
    Header header;
    std::uint64_t timebase_ns = 0;
    std::uint32_t point_num = 0;
    std::uint8_t lidar_id = 0;
    std::array<std::uint8_t, 3> rsvd{};
    std::vector<LivoxPoint> points;
};

// sensor_msgs/Imu.
struct ImuMsg {
    Header header;
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
    std::array<double, 9> orientation_covariance{};  // [0] == -1: orientation not provided
    Eigen::Vector3d angular_velocity_radps = Eigen::Vector3d::Zero();
    std::array<double, 9> angular_velocity_covariance{};
    Eigen::Vector3d linear_acceleration_mps2 = Eigen::Vector3d::Zero();
    std::array<double, 9> linear_acceleration_covariance{};
};

// geometry_msgs/PoseStamped (ground truth) and the pose part of nav_msgs/Odometry.
struct PoseStampedMsg {
    Header header;
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

struct OdometryMsg {
    Header header;
    std::string child_frame_id;
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
    std::array<double, 36> pose_covariance{};
    Eigen::Vector3d linear_velocity_mps = Eigen::Vector3d::Zero();
    Eigen::Vector3d angular_velocity_radps = Eigen::Vector3d::Zero();
    std::array<double, 36> twist_covariance{};
};

}  // namespace plumb::io
