// Motion on the wire: Imu in, Odometry and TFMessage out (and back, for tools and tests);
// PoseStamped both ways for the rosbag2 codec (ground truth).
#include <algorithm>

#include "wire.hpp"

namespace plumb::io::dds_detail {

Status Wire<ImuMsg>::to_wire(const ImuMsg& m, Type* w, Scratch* /*s*/) {
    const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
    if (!h) return h;
    quat_to_wire(m.orientation, &w->orientation);
    std::copy(m.orientation_covariance.begin(), m.orientation_covariance.end(),
              w->orientation_covariance);
    vec_to_wire(m.angular_velocity_radps, &w->angular_velocity);
    std::copy(m.angular_velocity_covariance.begin(), m.angular_velocity_covariance.end(),
              w->angular_velocity_covariance);
    vec_to_wire(m.linear_acceleration_mps2, &w->linear_acceleration);
    std::copy(m.linear_acceleration_covariance.begin(), m.linear_acceleration_covariance.end(),
              w->linear_acceleration_covariance);
    return Ok{};
}

bool Wire<ImuMsg>::from_wire(const Type& w, const DdsReaderLimits& /*limits*/, ImuMsg* out,
                             Rejection* /*r*/) {
    header_from_wire(w.header, &out->header);
    out->orientation = quat_from_wire(w.orientation);
    std::copy(w.orientation_covariance, w.orientation_covariance + 9,
              out->orientation_covariance.begin());
    out->angular_velocity_radps = vec_from_wire(w.angular_velocity);
    std::copy(w.angular_velocity_covariance, w.angular_velocity_covariance + 9,
              out->angular_velocity_covariance.begin());
    out->linear_acceleration_mps2 = vec_from_wire(w.linear_acceleration);
    std::copy(w.linear_acceleration_covariance, w.linear_acceleration_covariance + 9,
              out->linear_acceleration_covariance.begin());
    return true;
}

Status Wire<OdometryMsg>::to_wire(const OdometryMsg& m, Type* w, Scratch* /*s*/) {
    const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
    if (!h) return h;
    w->child_frame_id = wire_str(m.child_frame_id);
    point_to_wire(m.position_m, &w->pose.pose.position);
    quat_to_wire(m.orientation, &w->pose.pose.orientation);
    std::copy(m.pose_covariance.begin(), m.pose_covariance.end(), w->pose.covariance);
    vec_to_wire(m.linear_velocity_mps, &w->twist.twist.linear);
    vec_to_wire(m.angular_velocity_radps, &w->twist.twist.angular);
    std::copy(m.twist_covariance.begin(), m.twist_covariance.end(), w->twist.covariance);
    return Ok{};
}

bool Wire<OdometryMsg>::from_wire(const Type& w, const DdsReaderLimits& /*limits*/,
                                  OdometryMsg* out, Rejection* /*r*/) {
    header_from_wire(w.header, &out->header);
    out->child_frame_id.assign(c_str(w.child_frame_id));
    out->position_m = vec_from_wire(w.pose.pose.position);
    out->orientation = quat_from_wire(w.pose.pose.orientation);
    std::copy(w.pose.covariance, w.pose.covariance + 36, out->pose_covariance.begin());
    out->linear_velocity_mps = vec_from_wire(w.twist.twist.linear);
    out->angular_velocity_radps = vec_from_wire(w.twist.twist.angular);
    std::copy(w.twist.covariance, w.twist.covariance + 36, out->twist_covariance.begin());
    return true;
}

Status Wire<PoseStampedMsg>::to_wire(const PoseStampedMsg& m, Type* w, Scratch* /*s*/) {
    const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
    if (!h) return h;
    point_to_wire(m.position_m, &w->pose.position);
    quat_to_wire(m.orientation, &w->pose.orientation);
    return Ok{};
}

bool Wire<PoseStampedMsg>::from_wire(const Type& w, const DdsReaderLimits& /*limits*/,
                                     PoseStampedMsg* out, Rejection* /*r*/) {
    header_from_wire(w.header, &out->header);
    out->position_m = vec_from_wire(w.pose.position);
    out->orientation = quat_from_wire(w.pose.orientation);
    return true;
}

Status Wire<TransformSample>::to_wire(const TransformSample& m, Type* w, Scratch* s) {
    geometry_msgs_msg_dds__TransformStamped_& t = s->transform;
    const Status h = header_to_wire(m.stamp_ns, m.parent_frame_id, &t.header);
    if (!h) return h;
    t.child_frame_id = wire_str(m.child_frame_id);
    vec_to_wire(m.translation_m, &t.transform.translation);
    quat_to_wire(m.rotation, &t.transform.rotation);
    borrow_seq(&w->transforms, &t, 1);
    return Ok{};
}

bool Wire<TransformSample>::element_from_wire(const Type& w, std::uint32_t i,
                                              TransformSample* out) {
    const geometry_msgs_msg_dds__TransformStamped_& t = w.transforms._buffer[i];
    out->stamp_ns = stamp_from_wire(t.header.stamp);
    out->parent_frame_id.assign(c_str(t.header.frame_id));
    out->child_frame_id.assign(c_str(t.child_frame_id));
    out->translation_m = vec_from_wire(t.transform.translation);
    out->rotation = quat_from_wire(t.transform.rotation);
    return true;
}

}  // namespace plumb::io::dds_detail
