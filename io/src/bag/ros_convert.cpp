// Conversions between plumb::io messages and the ROS1 types.
#include "ros_convert.hpp"

#include <algorithm>

namespace plumb::io::bag_detail {
namespace {

template <class Vec>
Eigen::Vector3d from_ros_vec(const Vec& v) {
    return {v.x, v.y, v.z};
}
template <class Vec>
void to_ros_vec(const Eigen::Vector3d& v, Vec* out) {
    out->x = v.x();
    out->y = v.y();
    out->z = v.z();
}
Eigen::Quaterniond from_ros_quat(const geometry_msgs::Quaternion& q) {
    return Eigen::Quaterniond(q.w, q.x, q.y, q.z);
}
geometry_msgs::Quaternion to_ros_quat(const Eigen::Quaterniond& q) {
    geometry_msgs::Quaternion out;
    out.x = q.x();
    out.y = q.y();
    out.z = q.z();
    out.w = q.w();
    return out;
}
template <class A, class B>
void copy_array(const A& from, B* to) {
    std::copy(from.begin(), from.end(), to->begin());
}

}  // namespace

Header from_ros(const std_msgs::Header& h) {
    Header out;
    out.seq = h.seq;
    out.stamp_ns = static_cast<std::int64_t>(h.stamp.toNSec());
    out.frame_id = h.frame_id;
    return out;
}

ros::Time ros_time(std::int64_t ns) {
    ros::Time t;
    t.fromNSec(static_cast<std::uint64_t>(ns));
    return t;
}

std_msgs::Header to_ros(const Header& h) {
    std_msgs::Header out;
    out.seq = h.seq;
    out.stamp = ros_time(h.stamp_ns);
    out.frame_id = h.frame_id;
    return out;
}

void from_ros(sensor_msgs::PointCloud2* in, PointCloud2Msg* out) {
    out->header = from_ros(in->header);
    out->height = in->height;
    out->width = in->width;
    out->fields.resize(in->fields.size());
    for (std::size_t i = 0; i < in->fields.size(); ++i) {
        out->fields[i].name = in->fields[i].name;
        out->fields[i].offset = in->fields[i].offset;
        out->fields[i].datatype = in->fields[i].datatype;
        out->fields[i].count = in->fields[i].count;
    }
    out->is_bigendian = in->is_bigendian != 0;
    out->point_step = in->point_step;
    out->row_step = in->row_step;
    out->data.swap(in->data);  // the point bytes move, they are not copied
    out->is_dense = in->is_dense != 0;
}

sensor_msgs::PointCloud2 to_ros(const PointCloud2Msg& m) {
    sensor_msgs::PointCloud2 out;
    out.header = to_ros(m.header);
    out.height = m.height;
    out.width = m.width;
    out.fields.resize(m.fields.size());
    for (std::size_t i = 0; i < m.fields.size(); ++i) {
        out.fields[i].name = m.fields[i].name;
        out.fields[i].offset = m.fields[i].offset;
        out.fields[i].datatype = m.fields[i].datatype;
        out.fields[i].count = m.fields[i].count;
    }
    out.is_bigendian = m.is_bigendian ? 1 : 0;
    out.point_step = m.point_step;
    out.row_step = m.row_step;
    out.data = m.data;
    out.is_dense = m.is_dense ? 1 : 0;
    return out;
}

ImuMsg from_ros(const sensor_msgs::Imu& in) {
    ImuMsg out;
    out.header = from_ros(in.header);
    out.orientation = from_ros_quat(in.orientation);
    copy_array(in.orientation_covariance, &out.orientation_covariance);
    out.angular_velocity_radps = from_ros_vec(in.angular_velocity);
    copy_array(in.angular_velocity_covariance, &out.angular_velocity_covariance);
    out.linear_acceleration_mps2 = from_ros_vec(in.linear_acceleration);
    copy_array(in.linear_acceleration_covariance, &out.linear_acceleration_covariance);
    return out;
}

sensor_msgs::Imu to_ros(const ImuMsg& m) {
    sensor_msgs::Imu out;
    out.header = to_ros(m.header);
    out.orientation = to_ros_quat(m.orientation);
    copy_array(m.orientation_covariance, &out.orientation_covariance);
    to_ros_vec(m.angular_velocity_radps, &out.angular_velocity);
    copy_array(m.angular_velocity_covariance, &out.angular_velocity_covariance);
    to_ros_vec(m.linear_acceleration_mps2, &out.linear_acceleration);
    copy_array(m.linear_acceleration_covariance, &out.linear_acceleration_covariance);
    return out;
}

PoseStampedMsg from_ros(const geometry_msgs::PoseStamped& in) {
    PoseStampedMsg out;
    out.header = from_ros(in.header);
    out.position_m = from_ros_vec(in.pose.position);
    out.orientation = from_ros_quat(in.pose.orientation);
    return out;
}

geometry_msgs::PoseStamped to_ros(const PoseStampedMsg& m) {
    geometry_msgs::PoseStamped out;
    out.header = to_ros(m.header);
    to_ros_vec(m.position_m, &out.pose.position);
    out.pose.orientation = to_ros_quat(m.orientation);
    return out;
}

OdometryMsg from_ros(const nav_msgs::Odometry& in) {
    OdometryMsg out;
    out.header = from_ros(in.header);
    out.child_frame_id = in.child_frame_id;
    out.position_m = from_ros_vec(in.pose.pose.position);
    out.orientation = from_ros_quat(in.pose.pose.orientation);
    copy_array(in.pose.covariance, &out.pose_covariance);
    out.linear_velocity_mps = from_ros_vec(in.twist.twist.linear);
    out.angular_velocity_radps = from_ros_vec(in.twist.twist.angular);
    copy_array(in.twist.covariance, &out.twist_covariance);
    return out;
}

nav_msgs::Odometry to_ros(const OdometryMsg& m) {
    nav_msgs::Odometry out;
    out.header = to_ros(m.header);
    out.child_frame_id = m.child_frame_id;
    to_ros_vec(m.position_m, &out.pose.pose.position);
    out.pose.pose.orientation = to_ros_quat(m.orientation);
    copy_array(m.pose_covariance, &out.pose.covariance);
    to_ros_vec(m.linear_velocity_mps, &out.twist.twist.linear);
    to_ros_vec(m.angular_velocity_radps, &out.twist.twist.angular);
    copy_array(m.twist_covariance, &out.twist.covariance);
    return out;
}

}  // namespace plumb::io::bag_detail
