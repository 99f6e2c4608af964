// livox_ros_driver/CustomMsg's stored definition.
#include "livox_msg.hpp"

#include <std_msgs/Header.h>

#include <string>

namespace plumb::io::bag_detail {
namespace {

// livox_ros_driver's message definition as its msg/ files have it (comments are part of the
// stored definition), followed by its dependencies in genmsg's concatenated form. The MD5 is
// computed from the field declarations only; a test checks that genpy derives kLivoxCustomMd5
// from this text.
constexpr const char* kLivoxCustomMsgText =
    "# Livox publish pointcloud msg format.\n"
    "\n"
    "Header header             # ROS standard message header\n"
    "uint64 timebase           # The time of first point\n"
    "uint32 point_num          # Total number of pointclouds\n"
    "uint8  lidar_id           # Lidar device id number\n"
    "uint8[3]  rsvd            # Reserved use\n"
    "CustomPoint[] points      # Pointcloud data\n"
    "\n";
constexpr const char* kLivoxCustomPointText =
    "# Livox costom pointcloud format.\n"
    "\n"
    "uint32 offset_time      # offset time relative to the base time\n"
    "float32 x               # X axis, unit:m\n"
    "float32 y               # Y axis, unit:m\n"
    "float32 z               # Z axis, unit:m\n"
    "uint8 reflectivity      # reflectivity, 0~255\n"
    "uint8 tag               # livox tag\n"
    "uint8 line              # laser number in lidar\n";
constexpr const char* kMsgSeparator =
    "================================================================================\n";

}  // namespace

const std::string& livox_definition() {
    static const std::string text =
        std::string(kLivoxCustomMsgText) + kMsgSeparator + "MSG: std_msgs/Header\n" +
        ros::message_traits::Definition<std_msgs::Header>::value() + kMsgSeparator +
        "MSG: livox_ros_driver/CustomPoint\n" + kLivoxCustomPointText;
    return text;
}

}  // namespace plumb::io::bag_detail
