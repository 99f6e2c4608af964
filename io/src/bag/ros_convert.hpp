// Internal to plumb_io_bag: conversions between plumb::io messages and the ROS1 message types
// librosbag-storage serialises.
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>

#include <cstdint>

#include "plumb/io/messages.hpp"

namespace plumb::io::bag_detail {

ros::Time ros_time(std::int64_t ns);

Header from_ros(const std_msgs::Header& h);
std_msgs::Header to_ros(const Header& h);
// The point bytes move out of `in`, they are not copied.
void from_ros(sensor_msgs::PointCloud2* in, PointCloud2Msg* out);
sensor_msgs::PointCloud2 to_ros(const PointCloud2Msg& m);
ImuMsg from_ros(const sensor_msgs::Imu& in);
sensor_msgs::Imu to_ros(const ImuMsg& m);
PoseStampedMsg from_ros(const geometry_msgs::PoseStamped& in);
geometry_msgs::PoseStamped to_ros(const PoseStampedMsg& m);
OdometryMsg from_ros(const nav_msgs::Odometry& in);
nav_msgs::Odometry to_ros(const OdometryMsg& m);

}  // namespace plumb::io::bag_detail
