// The ROS 2 type description hash (REP 2016, "RIHS01_<sha256 hex>") of the ROS 2 types plumb
// puts on DDS, which ROS 2 tools expect as `typehash=RIHS01_...;` in each endpoint's USER_DATA
// and which rosbag2 records as `type_description_hash`. io/src/dds/README.md describes the
// algorithm; the descriptions are ours, transcribed from the ROS 2 .msg definitions (and from
// io/idl/plumb_msgs.idl for plumb's own Health).
#pragma once

#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::io {

// The ROS 2 type names with a description here ("tf2_msgs/msg/TFMessage", ...), sorted.
std::vector<std::string> ros2_described_types();

// The JSON that is hashed: the type and every type it refers to (sorted by name), default values
// left out, formatted as Python's json.dumps formats it by default (", " and ": ").
Expected<std::string> ros2_type_description_json(const std::string& ros_type);

// "RIHS01_" + the lower-case hex SHA-256 of ros2_type_description_json(ros_type).
Expected<std::string> ros2_type_hash(const std::string& ros_type);

// "sensor_msgs::msg::dds_::Imu_" -> "sensor_msgs/msg/Imu"; "" when not a ROS 2 DDS type name.
std::string ros2_type_from_dds(const std::string& dds_type_name);

}  // namespace plumb::io
