// Internal to plumb_io_dds: one traits struct per plain type, naming the idlc-generated wire
// struct, its descriptor and the conversions (defined in wire_cloud.cpp, wire_motion.cpp,
// wire_health.cpp), plus the conversions of the parts the types share (wire_common.cpp).
// to_wire may point the wire struct into `msg` and `scratch`; both outlive the dds_write.
#pragma once

#include <dds/dds.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "builtin_interfaces.h"
#include "geometry_msgs.h"
#include "livox_ros_driver2.h"
#include "nav_msgs.h"
#include "plumb/io/dds.hpp"
#include "plumb_msgs.h"
#include "sensor_msgs.h"
#include "std_msgs.h"
#include "tf2_msgs.h"

namespace plumb::io::dds_detail {

inline constexpr const char* kCloudOverCapacity = "cloud_over_capacity";

// ---------------------------------------------------------------------------------------------
// Conversions shared by the types.

inline const char* c_str(const char* s) { return s != nullptr ? s : ""; }
inline char* wire_str(const std::string& s) {
    return const_cast<char*>(s.c_str());  // NOLINT: read-only
}

bool stamp_to_wire(std::int64_t stamp_ns, builtin_interfaces_msg_dds__Time_* t);
std::int64_t stamp_from_wire(const builtin_interfaces_msg_dds__Time_& t);
std::string stamp_error(std::int64_t stamp_ns);
Status header_to_wire(std::int64_t stamp_ns, const std::string& frame_id,
                      std_msgs_msg_dds__Header_* h);
void header_from_wire(const std_msgs_msg_dds__Header_& h, Header* out);
void vec_to_wire(const Eigen::Vector3d& v, geometry_msgs_msg_dds__Vector3_* w);
void point_to_wire(const Eigen::Vector3d& v, geometry_msgs_msg_dds__Point_* w);
void quat_to_wire(const Eigen::Quaterniond& q, geometry_msgs_msg_dds__Quaternion_* w);
template <class V>
Eigen::Vector3d vec_from_wire(const V& w) {
    return {w.x, w.y, w.z};
}
Eigen::Quaterniond quat_from_wire(const geometry_msgs_msg_dds__Quaternion_& w);

// A sequence that borrows `n` elements at `data` for one dds_write (Cyclone serialises from it
// and does not free it: _release is false).
template <class Seq, class T>
bool borrow_seq(Seq* seq, T* data, std::size_t n) {
    if (n > std::numeric_limits<std::uint32_t>::max()) return false;
    seq->_maximum = static_cast<std::uint32_t>(n);
    seq->_length = static_cast<std::uint32_t>(n);
    seq->_buffer = n > 0 ? data : nullptr;
    seq->_release = false;
    return true;
}

Error too_long(const char* what, std::size_t n);

// Why a received sample was dropped.
struct Rejection {
    const char* reason = nullptr;
    std::string detail;
};

// True when the first bytes of a serialised sample are a plain CDR (XCDR1) encapsulation
// header, 0x0000 (big endian) or 0x0001 (little endian); otherwise false with *why. Only such
// samples reach Cyclone's to_sample: 0.10.2 accepts an XCDR2 header (0x0006/0x0007) and then
// reads past the sample (tests/fuzz/regressions/dds/cyclone_xcdr2_imu_overread), and plumb and
// ROS 2 write plain CDR only.
bool plain_cdr_header(const std::uint8_t* data, std::size_t size, std::string* why);

// ---------------------------------------------------------------------------------------------
// One traits struct per plain type.

template <class Msg>
struct Wire;

template <>
struct Wire<PointCloud2Msg> {
    using Type = sensor_msgs_msg_dds__PointCloud2_;
    static const dds_topic_descriptor_t* desc() { return &sensor_msgs_msg_dds__PointCloud2__desc; }
    struct Scratch {
        std::vector<sensor_msgs_msg_dds__PointField_> fields;
    };

    static Status to_wire(const PointCloud2Msg& m, Type* w, Scratch* s);

    static bool from_wire(const Type& w, const DdsReaderLimits& limits, PointCloud2Msg* out,
                          Rejection* r);
};

template <>
struct Wire<RegisteredCloudSample> {
    using Type = sensor_msgs_msg_dds__PointCloud2_;
    static const dds_topic_descriptor_t* desc() { return &sensor_msgs_msg_dds__PointCloud2__desc; }
    // float32 x, y, z and, when the sample has intensities, intensity.
    static constexpr std::uint32_t kMaxPointStep = 16;
    struct Scratch {
        std::string names[4] = {"x", "y", "z", "intensity"};
        sensor_msgs_msg_dds__PointField_ fields[4] = {};
        std::vector<std::uint8_t> data;
    };

    static Status to_wire(const RegisteredCloudSample& m, Type* w, Scratch* s);
};

template <>
struct Wire<LivoxCustomMsg> {
    using Type = livox_ros_driver2_msg_dds__CustomMsg_;
    static const dds_topic_descriptor_t* desc() {
        return &livox_ros_driver2_msg_dds__CustomMsg__desc;
    }
    struct Scratch {
        std::vector<livox_ros_driver2_msg_dds__CustomPoint_> points;
    };

    static Status to_wire(const LivoxCustomMsg& m, Type* w, Scratch* s);

    static bool from_wire(const Type& w, const DdsReaderLimits& limits, LivoxCustomMsg* out,
                          Rejection* r);
};

template <>
struct Wire<ImuMsg> {
    using Type = sensor_msgs_msg_dds__Imu_;
    static const dds_topic_descriptor_t* desc() { return &sensor_msgs_msg_dds__Imu__desc; }
    struct Scratch {};

    static Status to_wire(const ImuMsg& m, Type* w, Scratch* /*s*/);

    // Values are delivered as sent: decode_imu refuses non-finite ones under its own key.
    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, ImuMsg* out,
                          Rejection* /*r*/);
};

template <>
struct Wire<OdometryMsg> {
    using Type = nav_msgs_msg_dds__Odometry_;
    static const dds_topic_descriptor_t* desc() { return &nav_msgs_msg_dds__Odometry__desc; }
    struct Scratch {};

    static Status to_wire(const OdometryMsg& m, Type* w, Scratch* /*s*/);

    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, OdometryMsg* out,
                          Rejection* /*r*/);
};

template <>
struct Wire<PoseStampedMsg> {
    using Type = geometry_msgs_msg_dds__PoseStamped_;
    static const dds_topic_descriptor_t* desc() {
        return &geometry_msgs_msg_dds__PoseStamped__desc;
    }
    struct Scratch {};

    static Status to_wire(const PoseStampedMsg& m, Type* w, Scratch* /*s*/);

    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, PoseStampedMsg* out,
                          Rejection* /*r*/);
};

template <>
struct Wire<HealthSample> {
    using Type = plumb_msgs_msg_dds__Health_;
    static const dds_topic_descriptor_t* desc() { return &plumb_msgs_msg_dds__Health__desc; }
    struct Scratch {};

    static Status to_wire(const HealthSample& m, Type* w, Scratch* /*s*/);

    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, HealthSample* out,
                          Rejection* r);
};

// A TFMessage carries several transforms: the writer sends one per message, the reader calls
// back once per transform (kPerElement).
template <>
struct Wire<TransformSample> {
    using Type = tf2_msgs_msg_dds__TFMessage_;
    static const dds_topic_descriptor_t* desc() { return &tf2_msgs_msg_dds__TFMessage__desc; }
    static constexpr bool kPerElement = true;
    struct Scratch {
        geometry_msgs_msg_dds__TransformStamped_ transform = {};
    };

    static Status to_wire(const TransformSample& m, Type* w, Scratch* s);

    static std::uint32_t elements(const Type& w) { return w.transforms._length; }
    static bool element_from_wire(const Type& w, std::uint32_t i, TransformSample* out);
};

template <class W, class = void>
struct IsPerElement : std::false_type {};
template <class W>
struct IsPerElement<W, std::void_t<decltype(W::kPerElement)>> : std::true_type {};

}  // namespace plumb::io::dds_detail
