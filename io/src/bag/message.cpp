// BagMessage: a message's typed accessors, deserialising its raw bytes on demand.
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/serialization.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>

#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "livox_msg.hpp"
#include "plumb/io/bag.hpp"
#include "ros_convert.hpp"

namespace plumb::io {
namespace {

using bag_detail::from_ros;

// Deserializes the whole buffer; false if it is short, too long or a length field lies.
template <class T>
bool deserialize_exact(const std::vector<std::uint8_t>& raw, T* out) {
    try {
        // IStream only reads, but its constructor takes a non-const pointer.
        ros::serialization::IStream s(const_cast<std::uint8_t*>(raw.data()),
                                      static_cast<std::uint32_t>(raw.size()));
        ros::serialization::deserialize(s, *out);
        return s.getLength() == 0;
    } catch (const std::exception&) {
        return false;
    }
}

template <class RosT>
bool is_type(const BagMessage& m, const char* datatype) {
    return m.datatype() == datatype && m.md5sum() == ros::message_traits::MD5Sum<RosT>::value();
}

template <class RosT>
std::optional<RosT> read_ros(const BagMessage& m, const char* datatype) {
    if (!is_type<RosT>(m, datatype)) return std::nullopt;
    RosT out;
    if (!deserialize_exact(m.raw(), &out)) return std::nullopt;
    return out;
}

}  // namespace

bool BagMessage::to_pointcloud2(PointCloud2Msg* out) const {
    if (!is_type<sensor_msgs::PointCloud2>(*this, kPointCloud2Type)) return false;
    sensor_msgs::PointCloud2 ros_msg;
    if (!deserialize_exact(raw_, &ros_msg)) return false;
    from_ros(&ros_msg, out);
    return true;
}

std::optional<PointCloud2Msg> BagMessage::as_pointcloud2() const {
    PointCloud2Msg out;
    if (!to_pointcloud2(&out)) return std::nullopt;
    return out;
}

bool BagMessage::to_livox(LivoxCustomMsg* out) const {
    if ((datatype_ != kLivoxCustomType && datatype_ != kLivoxCustomType2) ||
        md5sum_ != kLivoxCustomMd5) {
        return false;
    }
    return deserialize_exact(raw_, out);
}

std::optional<LivoxCustomMsg> BagMessage::as_livox() const {
    LivoxCustomMsg out;
    if (!to_livox(&out)) return std::nullopt;
    return out;
}

std::optional<ImuMsg> BagMessage::as_imu() const {
    const auto m = read_ros<sensor_msgs::Imu>(*this, kImuType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<PoseStampedMsg> BagMessage::as_pose_stamped() const {
    const auto m = read_ros<geometry_msgs::PoseStamped>(*this, kPoseStampedType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<OdometryMsg> BagMessage::as_odometry() const {
    const auto m = read_ros<nav_msgs::Odometry>(*this, kOdometryType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<std::string> BagMessage::as_string() const {
    const auto m = read_ros<std_msgs::String>(*this, kStringType);
    if (!m) return std::nullopt;
    return m->data;
}

}  // namespace plumb::io
