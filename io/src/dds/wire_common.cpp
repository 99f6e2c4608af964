// Conversions of the parts the wire types share: stamps, headers, vectors, quaternions.
#include <limits>
#include <string>

#include "wire.hpp"

namespace plumb::io::dds_detail {

constexpr std::int64_t kNsPerS = 1000000000;

bool stamp_to_wire(std::int64_t stamp_ns, builtin_interfaces_msg_dds__Time_* t) {
    std::int64_t sec = stamp_ns / kNsPerS;
    std::int64_t nsec = stamp_ns % kNsPerS;
    if (nsec < 0) {  // floor division, so nanosec is in [0, 1e9)
        nsec += kNsPerS;
        --sec;
    }
    if (sec < std::numeric_limits<std::int32_t>::min() ||
        sec > std::numeric_limits<std::int32_t>::max()) {
        return false;
    }
    t->sec = static_cast<std::int32_t>(sec);
    t->nanosec = static_cast<std::uint32_t>(nsec);
    return true;
}

std::int64_t stamp_from_wire(const builtin_interfaces_msg_dds__Time_& t) {
    return static_cast<std::int64_t>(t.sec) * kNsPerS + static_cast<std::int64_t>(t.nanosec);
}

std::string stamp_error(std::int64_t stamp_ns) {
    return "stamp " + std::to_string(stamp_ns) + " ns does not fit ROS 2's int32 seconds";
}

Status header_to_wire(std::int64_t stamp_ns, const std::string& frame_id,
                      std_msgs_msg_dds__Header_* h) {
    if (!stamp_to_wire(stamp_ns, &h->stamp)) return Error{stamp_error(stamp_ns)};
    h->frame_id = wire_str(frame_id);
    return Ok{};
}

void header_from_wire(const std_msgs_msg_dds__Header_& h, Header* out) {
    out->seq = 0;  // ROS 2 headers carry no sequence number
    out->stamp_ns = stamp_from_wire(h.stamp);
    out->frame_id.assign(c_str(h.frame_id));
}

void vec_to_wire(const Eigen::Vector3d& v, geometry_msgs_msg_dds__Vector3_* w) {
    w->x = v.x();
    w->y = v.y();
    w->z = v.z();
}
void point_to_wire(const Eigen::Vector3d& v, geometry_msgs_msg_dds__Point_* w) {
    w->x = v.x();
    w->y = v.y();
    w->z = v.z();
}
void quat_to_wire(const Eigen::Quaterniond& q, geometry_msgs_msg_dds__Quaternion_* w) {
    w->x = q.x();
    w->y = q.y();
    w->z = q.z();
    w->w = q.w();
}
Eigen::Quaterniond quat_from_wire(const geometry_msgs_msg_dds__Quaternion_& w) {
    return {w.w, w.x, w.y, w.z};
}

Error too_long(const char* what, std::size_t n) {
    return Error{std::string(what) + " has " + std::to_string(n) +
                 " elements, more than a DDS sequence holds"};
}

}  // namespace plumb::io::dds_detail
