// Cyclone DDS behind plumb/io/dds.hpp: the domain registry, QoS, and one traits struct per
// plain type that converts to and from its idlc-generated wire struct.
#include "plumb/io/dds.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "builtin_interfaces.h"
#include "geometry_msgs.h"
#include "livox_ros_driver2.h"
#include "nav_msgs.h"
#include "plumb/io/decode.hpp"
#include "plumb_msgs.h"
#include "sensor_msgs.h"
#include "std_msgs.h"
#include "tf2_msgs.h"

namespace plumb::io {

const char* const kDdsPointCloud2TypeName = "sensor_msgs::msg::dds_::PointCloud2_";
const char* const kDdsImuTypeName = "sensor_msgs::msg::dds_::Imu_";
const char* const kDdsLivoxCustomTypeName = "livox_ros_driver2::msg::dds_::CustomMsg_";
const char* const kDdsOdometryTypeName = "nav_msgs::msg::dds_::Odometry_";
const char* const kDdsTfMessageTypeName = "tf2_msgs::msg::dds_::TFMessage_";
const char* const kDdsHealthTypeName = "plumb_msgs::msg::dds_::Health_";

inline constexpr const char* kCloudOverCapacity = "cloud_over_capacity";

DdsQos dds_imu_qos(const DdsConfig& cfg) { return {!cfg.input_best_effort, false, cfg.imu_depth}; }
DdsQos dds_cloud_qos(const DdsConfig& cfg) {
    return {!cfg.input_best_effort, false, cfg.cloud_depth};
}
DdsQos dds_odom_qos(const DdsConfig& cfg) { return {true, false, cfg.odom_depth}; }
DdsQos dds_tf_qos(const DdsConfig& cfg) { return {true, false, cfg.tf_depth}; }
DdsQos dds_health_qos(const DdsConfig& cfg) { return {true, true, cfg.health_depth}; }
DdsQos dds_registered_cloud_qos(const DdsConfig& cfg) { return {true, false, cfg.cloud_depth}; }

namespace {

std::string dds_error(const char* what, dds_return_t rc) {
    return std::string(what) + ": " + dds_strretcode(rc);
}

// ---------------------------------------------------------------------------------------------
// Domains. Cyclone creates a domain once per process; participants of the same id share it. The
// registry remembers which XML created it, so a second participant asking for another XML gets
// an error instead of silently running with the first one's settings.

struct DomainEntry {
    dds_entity_t handle = 0;  // 0: created implicitly by the first participant
    std::string config_xml;
    int refs = 0;
};

std::mutex& domain_mutex() {
    static std::mutex m;
    return m;
}
std::map<int, DomainEntry>& domains() {
    static std::map<int, DomainEntry> d;
    return d;
}

Status acquire_domain(int domain_id, const std::string& config_xml) {
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it != domains().end()) {
        if (it->second.config_xml != config_xml) {
            return Error{"DDS domain " + std::to_string(domain_id) +
                         " already runs in this process with config_xml \"" +
                         it->second.config_xml + "\"; a second participant asked for \"" +
                         config_xml + "\""};
        }
        ++it->second.refs;
        return Ok{};
    }
    DomainEntry entry;
    entry.config_xml = config_xml;
    entry.refs = 1;
    if (!config_xml.empty()) {
        if (!std::ifstream(config_xml).good()) {
            return Error{"cannot read Cyclone DDS XML file " + config_xml};
        }
        // Absolute, so the file:// URI does not depend on how Cyclone resolves relative ones.
        std::error_code ec;
        const std::string uri = "file://" + std::filesystem::absolute(config_xml, ec).string();
        const dds_entity_t d =
            dds_create_domain(static_cast<dds_domainid_t>(domain_id), uri.c_str());
        if (d < 0) {
            return Error{dds_error(("creating DDS domain " + std::to_string(domain_id) + " from " +
                                    config_xml)
                                       .c_str(),
                                   d) +
                         (d == DDS_RETCODE_PRECONDITION_NOT_MET
                              ? " (the domain exists already, created without this XML)"
                              : "")};
        }
        entry.handle = d;
    }
    domains().emplace(domain_id, std::move(entry));
    return Ok{};
}

void release_domain(int domain_id) {
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it == domains().end() || --it->second.refs > 0) return;
    if (it->second.handle > 0) dds_delete(it->second.handle);
    domains().erase(it);
}

// ---------------------------------------------------------------------------------------------
// Conversions shared by the types.

const char* c_str(const char* s) { return s != nullptr ? s : ""; }
char* wire_str(const std::string& s) { return const_cast<char*>(s.c_str()); }  // NOLINT: read-only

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
template <class V>
Eigen::Vector3d vec_from_wire(const V& w) {
    return {w.x, w.y, w.z};
}
Eigen::Quaterniond quat_from_wire(const geometry_msgs_msg_dds__Quaternion_& w) {
    return {w.w, w.x, w.y, w.z};
}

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

Error too_long(const char* what, std::size_t n) {
    return Error{std::string(what) + " has " + std::to_string(n) +
                 " elements, more than a DDS sequence holds"};
}

// Why a received sample was dropped.
struct Rejection {
    const char* reason = nullptr;
    std::string detail;
};

// ---------------------------------------------------------------------------------------------
// One traits struct per plain type: the wire struct, its descriptor, and the conversions.
// to_wire may point the wire struct into `msg` and `scratch`; both outlive the dds_write.

template <class Msg>
struct Wire;

void pointfields_to_wire(const std::vector<PointField>& fields,
                         std::vector<sensor_msgs_msg_dds__PointField_>* out) {
    out->resize(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
        (*out)[i].name = wire_str(fields[i].name);
        (*out)[i].offset = fields[i].offset;
        (*out)[i].datatype = fields[i].datatype;
        (*out)[i].count = fields[i].count;
    }
}

template <>
struct Wire<PointCloud2Msg> {
    using Type = sensor_msgs_msg_dds__PointCloud2_;
    static const dds_topic_descriptor_t* desc() { return &sensor_msgs_msg_dds__PointCloud2__desc; }
    struct Scratch {
        std::vector<sensor_msgs_msg_dds__PointField_> fields;
    };

    static Status to_wire(const PointCloud2Msg& m, Type* w, Scratch* s) {
        const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
        if (!h) return h;
        w->height = m.height;
        w->width = m.width;
        pointfields_to_wire(m.fields, &s->fields);
        if (!borrow_seq(&w->fields, s->fields.data(), s->fields.size())) {
            return too_long("PointCloud2 fields", m.fields.size());
        }
        w->is_bigendian = m.is_bigendian;
        w->point_step = m.point_step;
        w->row_step = m.row_step;
        if (!borrow_seq(&w->data, const_cast<std::uint8_t*>(m.data.data()), m.data.size())) {
            return too_long("PointCloud2 data", m.data.size());
        }
        w->is_dense = m.is_dense;
        return Ok{};
    }

    static bool from_wire(const Type& w, const DdsReaderLimits& limits, PointCloud2Msg* out,
                          Rejection* r) {
        const std::uint64_t points = static_cast<std::uint64_t>(w.width) * w.height;
        if (limits.max_points > 0 && points > limits.max_points) {
            r->reason = kCloudOverCapacity;
            r->detail = std::to_string(w.width) + " x " + std::to_string(w.height) +
                        " points, capacity " + std::to_string(limits.max_points);
            return false;
        }
        if (points > 0 && w.point_step == 0) {
            r->reason = kCloudBadPointStep;
            r->detail = std::to_string(points) + " points with point_step 0";
            return false;
        }
        // data must hold width * height * point_step bytes; divide rather than multiply, which
        // could overflow 64 bits on a hostile header.
        if (points > 0 && w.data._length / w.point_step < points) {
            r->reason = kCloudBadDataSize;
            r->detail = std::to_string(w.data._length) + " data bytes for " +
                        std::to_string(w.width) + " x " + std::to_string(w.height) + " points of " +
                        std::to_string(w.point_step) + " bytes";
            return false;
        }
        header_from_wire(w.header, &out->header);
        out->height = w.height;
        out->width = w.width;
        out->fields.resize(w.fields._length);
        for (std::uint32_t i = 0; i < w.fields._length; ++i) {
            const sensor_msgs_msg_dds__PointField_& f = w.fields._buffer[i];
            PointField& o = out->fields[i];
            o.name.assign(c_str(f.name));
            o.offset = f.offset;
            o.datatype = f.datatype;
            o.count = f.count;
        }
        out->is_bigendian = w.is_bigendian;
        out->point_step = w.point_step;
        out->row_step = w.row_step;
        if (w.data._length > 0) {
            out->data.assign(w.data._buffer, w.data._buffer + w.data._length);
        } else {
            out->data.clear();
        }
        out->is_dense = w.is_dense;
        return true;
    }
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

    static Status to_wire(const RegisteredCloudSample& m, Type* w, Scratch* s) {
        const std::size_t n = m.points_m.size();
        if (!m.intensity.empty() && m.intensity.size() != n) {
            return Error{"registered cloud has " + std::to_string(n) + " points but " +
                         std::to_string(m.intensity.size()) + " intensities"};
        }
        const std::uint32_t n_fields = m.intensity.empty() ? 3 : 4;
        const std::uint32_t step = 4 * n_fields;
        if (n > std::numeric_limits<std::uint32_t>::max() / kMaxPointStep) {
            return too_long("registered cloud", n);
        }
        const Status h = header_to_wire(m.stamp_ns, m.frame_id, &w->header);
        if (!h) return h;
        for (std::uint32_t i = 0; i < n_fields; ++i) {
            s->fields[i].name = wire_str(s->names[i]);
            s->fields[i].offset = 4 * i;
            s->fields[i].datatype = static_cast<std::uint8_t>(PointFieldType::kFloat32);
            s->fields[i].count = 1;
        }
        s->data.resize(n * step);
        bool dense = true;
        for (std::size_t i = 0; i < n; ++i) {
            const float v[4] = {m.points_m[i].x(), m.points_m[i].y(), m.points_m[i].z(),
                                m.intensity.empty() ? 0.0F : m.intensity[i]};
            dense = dense && m.points_m[i].allFinite();
            std::memcpy(s->data.data() + i * step, v, step);
        }
        w->height = 1;
        w->width = static_cast<std::uint32_t>(n);
        borrow_seq(&w->fields, s->fields, n_fields);
        w->is_bigendian = false;
        w->point_step = step;
        w->row_step = static_cast<std::uint32_t>(n * step);
        borrow_seq(&w->data, s->data.data(), s->data.size());
        w->is_dense = dense;
        return Ok{};
    }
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

    static Status to_wire(const LivoxCustomMsg& m, Type* w, Scratch* s) {
        const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
        if (!h) return h;
        w->timebase = m.timebase_ns;
        w->point_num = m.point_num;
        w->lidar_id = m.lidar_id;
        std::copy(m.rsvd.begin(), m.rsvd.end(), w->rsvd);
        s->points.resize(m.points.size());
        for (std::size_t i = 0; i < m.points.size(); ++i) {
            const LivoxPoint& p = m.points[i];
            s->points[i] = {p.offset_time_ns, p.x_m, p.y_m, p.z_m, p.reflectivity, p.tag, p.line};
        }
        if (!borrow_seq(&w->points, s->points.data(), s->points.size())) {
            return too_long("CustomMsg points", m.points.size());
        }
        return Ok{};
    }

    static bool from_wire(const Type& w, const DdsReaderLimits& limits, LivoxCustomMsg* out,
                          Rejection* r) {
        if (limits.max_points > 0 && w.points._length > limits.max_points) {
            r->reason = kCloudOverCapacity;
            r->detail = std::to_string(w.points._length) + " points, capacity " +
                        std::to_string(limits.max_points);
            return false;
        }
        // point_num disagreeing with the points is decode_livox's to count (it is non-fatal).
        header_from_wire(w.header, &out->header);
        out->timebase_ns = w.timebase;
        out->point_num = w.point_num;
        out->lidar_id = w.lidar_id;
        std::copy(w.rsvd, w.rsvd + 3, out->rsvd.begin());
        out->points.resize(w.points._length);
        for (std::uint32_t i = 0; i < w.points._length; ++i) {
            const livox_ros_driver2_msg_dds__CustomPoint_& p = w.points._buffer[i];
            out->points[i] = {p.offset_time, p.x, p.y, p.z, p.reflectivity, p.tag, p.line};
        }
        return true;
    }
};

template <>
struct Wire<ImuMsg> {
    using Type = sensor_msgs_msg_dds__Imu_;
    static const dds_topic_descriptor_t* desc() { return &sensor_msgs_msg_dds__Imu__desc; }
    struct Scratch {};

    static Status to_wire(const ImuMsg& m, Type* w, Scratch* /*s*/) {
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

    // Values are delivered as sent: decode_imu refuses non-finite ones under its own key.
    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, ImuMsg* out,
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
};

template <>
struct Wire<OdometryMsg> {
    using Type = nav_msgs_msg_dds__Odometry_;
    static const dds_topic_descriptor_t* desc() { return &nav_msgs_msg_dds__Odometry__desc; }
    struct Scratch {};

    static Status to_wire(const OdometryMsg& m, Type* w, Scratch* /*s*/) {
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

    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, OdometryMsg* out,
                          Rejection* /*r*/) {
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
};

template <>
struct Wire<HealthSample> {
    using Type = plumb_msgs_msg_dds__Health_;
    static const dds_topic_descriptor_t* desc() { return &plumb_msgs_msg_dds__Health__desc; }
    struct Scratch {};

    static Status to_wire(const HealthSample& m, Type* w, Scratch* /*s*/) {
        const Status h = header_to_wire(m.stamp_ns, m.frame_id, &w->header);
        if (!h) return h;
        if (!stamp_to_wire(m.last_switch_stamp_ns, &w->last_switch_stamp)) {
            return Error{"last switch " + stamp_error(m.last_switch_stamp_ns)};
        }
        w->level = static_cast<std::uint8_t>(m.level);
        w->status_bits = m.status_bits;
        w->message = wire_str(m.message);
        w->layout = wire_str(m.layout);
        w->dim = m.dim;
        vec_to_wire(m.gravity_mps2, &w->gravity_mps2);
        w->gravity_norm_mps2 = m.gravity_norm_mps2;
        vec_to_wire(m.bias_acc_mps2, &w->bias_acc_mps2);
        vec_to_wire(m.bias_gyr_radps, &w->bias_gyr_radps);
        vec_to_wire(m.velocity_mps, &w->velocity_mps);
        w->correction_gap_s = m.correction_gap_s;
        w->correction_gap_longest_s = m.correction_gap_longest_s;
        w->effective_points = m.effective_points;
        w->corrections = m.corrections;
        w->rejections = m.rejections;
        w->resets = m.resets;
        w->last_reset_reason = wire_str(m.last_reset_reason);
        w->switches = m.switches;
        w->layout_before = wire_str(m.layout_before);
        w->layout_after = wire_str(m.layout_after);
        w->imu_received = m.imu_received;
        w->scans_received = m.scans_received;
        w->imu_dropped = m.imu_dropped;
        w->scans_dropped = m.scans_dropped;
        w->imu_rejected = m.imu_rejected;
        w->scans_rejected = m.scans_rejected;
        w->points_nonfinite = m.points_nonfinite;
        w->heartbeat = m.heartbeat;
        w->core_ms_last = m.core_ms_last;
        w->core_ms_p50 = m.core_ms_p50;
        w->core_ms_p99 = m.core_ms_p99;
        w->latency_ms_last = m.latency_ms_last;
        w->latency_ms_p50 = m.latency_ms_p50;
        w->latency_ms_p99 = m.latency_ms_p99;
        w->scan_rate_hz = m.scan_rate_hz;
        return Ok{};
    }

    static bool from_wire(const Type& w, const DdsReaderLimits& /*limits*/, HealthSample* out,
                          Rejection* r) {
        if (w.level > static_cast<std::uint8_t>(HealthLevel::kError)) {
            r->reason = "health_bad_level";
            r->detail = "level " + std::to_string(w.level) + " is not 0 (OK), 1 (WARN), 2 (ERROR)";
            return false;
        }
        out->stamp_ns = stamp_from_wire(w.header.stamp);
        out->frame_id.assign(c_str(w.header.frame_id));
        out->level = static_cast<HealthLevel>(w.level);
        out->status_bits = w.status_bits;
        out->message.assign(c_str(w.message));
        out->layout.assign(c_str(w.layout));
        out->dim = w.dim;
        out->gravity_mps2 = vec_from_wire(w.gravity_mps2);
        out->gravity_norm_mps2 = w.gravity_norm_mps2;
        out->bias_acc_mps2 = vec_from_wire(w.bias_acc_mps2);
        out->bias_gyr_radps = vec_from_wire(w.bias_gyr_radps);
        out->velocity_mps = vec_from_wire(w.velocity_mps);
        out->correction_gap_s = w.correction_gap_s;
        out->correction_gap_longest_s = w.correction_gap_longest_s;
        out->effective_points = w.effective_points;
        out->corrections = w.corrections;
        out->rejections = w.rejections;
        out->resets = w.resets;
        out->last_reset_reason.assign(c_str(w.last_reset_reason));
        out->switches = w.switches;
        out->last_switch_stamp_ns = stamp_from_wire(w.last_switch_stamp);
        out->layout_before.assign(c_str(w.layout_before));
        out->layout_after.assign(c_str(w.layout_after));
        out->imu_received = w.imu_received;
        out->scans_received = w.scans_received;
        out->imu_dropped = w.imu_dropped;
        out->scans_dropped = w.scans_dropped;
        out->imu_rejected = w.imu_rejected;
        out->scans_rejected = w.scans_rejected;
        out->points_nonfinite = w.points_nonfinite;
        out->heartbeat = w.heartbeat;
        out->core_ms_last = w.core_ms_last;
        out->core_ms_p50 = w.core_ms_p50;
        out->core_ms_p99 = w.core_ms_p99;
        out->latency_ms_last = w.latency_ms_last;
        out->latency_ms_p50 = w.latency_ms_p50;
        out->latency_ms_p99 = w.latency_ms_p99;
        out->scan_rate_hz = w.scan_rate_hz;
        return true;
    }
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

    static Status to_wire(const TransformSample& m, Type* w, Scratch* s) {
        geometry_msgs_msg_dds__TransformStamped_& t = s->transform;
        const Status h = header_to_wire(m.stamp_ns, m.parent_frame_id, &t.header);
        if (!h) return h;
        t.child_frame_id = wire_str(m.child_frame_id);
        vec_to_wire(m.translation_m, &t.transform.translation);
        quat_to_wire(m.rotation, &t.transform.rotation);
        borrow_seq(&w->transforms, &t, 1);
        return Ok{};
    }

    static std::uint32_t elements(const Type& w) { return w.transforms._length; }
    static bool element_from_wire(const Type& w, std::uint32_t i, TransformSample* out) {
        const geometry_msgs_msg_dds__TransformStamped_& t = w.transforms._buffer[i];
        out->stamp_ns = stamp_from_wire(t.header.stamp);
        out->parent_frame_id.assign(c_str(t.header.frame_id));
        out->child_frame_id.assign(c_str(t.child_frame_id));
        out->translation_m = vec_from_wire(t.transform.translation);
        out->rotation = quat_from_wire(t.transform.rotation);
        return true;
    }
};

template <class W, class = void>
struct IsPerElement : std::false_type {};
template <class W>
struct IsPerElement<W, std::void_t<decltype(W::kPerElement)>> : std::true_type {};

// ---------------------------------------------------------------------------------------------

dds_qos_t* make_qos(const DdsQos& q, bool for_writer) {
    dds_qos_t* qos = dds_create_qos();
    // max_blocking_time bounds how long a reliable write waits for acknowledgements.
    dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         DDS_SECS(1));
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST,
                     static_cast<int32_t>(std::min<std::size_t>(q.depth, INT32_MAX)));
    dds_qset_durability(
        qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    if (for_writer) {
        // Plain CDR, what ROS 2 (rmw_cyclonedds) writes and reads.
        const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
        dds_qset_data_representation(qos, 1, &xcdr1);
    }
    return qos;
}

Expected<dds_entity_t> make_topic(dds_entity_t participant, const dds_topic_descriptor_t* desc,
                                  const std::string& topic) {
    if (topic.empty()) return Error{"DDS topic name is empty"};
    const dds_entity_t t = dds_create_topic(participant, desc, topic.c_str(), nullptr, nullptr);
    if (t < 0) {
        return Error{dds_error(
            ("creating DDS topic \"" + topic + "\" of type " + desc->m_typename).c_str(), t)};
    }
    return t;
}

std::string topic_type_name(dds_entity_t topic) {
    char name[256] = {};
    if (dds_get_type_name(topic, name, sizeof(name)) < 0) return {};
    return name;
}

template <class Pred>
bool poll_until(double timeout_s, Pred pred) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!pred()) {
        if (std::chrono::steady_clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Participant

struct DdsParticipant::Impl {
    int domain_id = 0;
    dds_entity_t handle = 0;
    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (handle > 0) dds_delete(handle);
        release_domain(domain_id);
    }
};

Expected<DdsParticipant> DdsParticipant::create(const DdsConfig& cfg) {
    const Status domain = acquire_domain(cfg.domain_id, cfg.config_xml);
    if (!domain) return Error{domain.error()};
    const dds_entity_t pp =
        dds_create_participant(static_cast<dds_domainid_t>(cfg.domain_id), nullptr, nullptr);
    if (pp < 0) {
        release_domain(cfg.domain_id);
        return Error{dds_error(
            ("creating a DDS participant in domain " + std::to_string(cfg.domain_id)).c_str(), pp)};
    }
    auto impl = std::make_shared<Impl>();
    impl->domain_id = cfg.domain_id;
    impl->handle = pp;
    return DdsParticipant(std::move(impl));
}

DdsParticipant::DdsParticipant(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsParticipant::DdsParticipant(DdsParticipant&&) noexcept = default;
DdsParticipant& DdsParticipant::operator=(DdsParticipant&&) noexcept = default;
DdsParticipant::~DdsParticipant() = default;
int DdsParticipant::domain_id() const { return impl_ ? impl_->domain_id : -1; }

// ---------------------------------------------------------------------------------------------
// Reader

template <class Msg>
struct DdsReader<Msg>::Impl {
    using W = Wire<Msg>;
    static constexpr std::uint32_t kBatch = 32;

    std::shared_ptr<DdsParticipant::Impl> participant;  // outlives the entities below
    std::string topic;
    dds_entity_t topic_handle = 0;
    dds_entity_t reader = 0;
    Callback callback;
    DdsReaderLimits limits;

    std::mutex take_mutex;  // one take-convert-deliver pass at a time; guards `scratch`
    Msg scratch;            // reused, so steady-state samples reuse its buffers
    // Our own wire samples, taken into instead of Cyclone's loan. A loan's sequences are freed
    // when it is returned, so every large cloud would be deserialised into freshly allocated
    // memory, and on a VM first-touch page faults on 3 MB cost several milliseconds. Taken
    // into these, Cyclone reuses a sequence buffer that is already large enough.
    void* wire[kBatch] = {};
    mutable std::mutex stats_mutex;
    DdsReaderStats stats;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        // Deleting the reader waits for a running listener callback to return.
        if (reader > 0) dds_delete(reader);
        if (topic_handle > 0) dds_delete(topic_handle);
        for (void*& w : wire) {
            if (w != nullptr) dds_sample_free(w, W::desc(), DDS_FREE_ALL);
            w = nullptr;
        }
    }

    static void on_data_available(dds_entity_t rd, void* arg) {
        static_cast<Impl*>(arg)->take_all(rd);
    }

    // false: the sample was refused (malformed, beyond capacity).
    bool deliver(const typename W::Type& w) {
        if constexpr (IsPerElement<W>::value) {
            const std::uint32_t n = W::elements(w);
            for (std::uint32_t i = 0; i < n; ++i) {
                W::element_from_wire(w, i, &scratch);
                callback(scratch);
            }
            const std::lock_guard<std::mutex> lock(stats_mutex);
            ++stats.received;
            stats.delivered += n;
            return true;
        } else {
            Rejection r;
            const bool ok = W::from_wire(w, limits, &scratch, &r);
            {
                const std::lock_guard<std::mutex> lock(stats_mutex);
                ++stats.received;
                if (ok) {
                    ++stats.delivered;
                } else {
                    ++stats.dropped;
                    ++stats.rejected[r.reason];
                    if (limits.dropped_counter != nullptr) {
                        limits.dropped_counter->fetch_add(1, std::memory_order_relaxed);
                    }
                    stats.last_rejection = topic + ": " + r.reason + ": " + r.detail;
                }
            }
            if (ok) callback(scratch);
            return ok;
        }
    }

    void take_all(dds_entity_t rd) {
        const std::lock_guard<std::mutex> lock(take_mutex);
        dds_sample_info_t infos[kBatch];
        for (;;) {
            const dds_return_t n = dds_take(rd, wire, infos, kBatch, kBatch);
            if (n <= 0) break;
            for (dds_return_t i = 0; i < n; ++i) {
                if (!infos[i].valid_data) continue;
                if (!deliver(*static_cast<const typename W::Type*>(wire[i]))) {
                    // A refused sample (an oversized cloud, say) does not keep its buffers.
                    dds_sample_free(wire[i], W::desc(), DDS_FREE_CONTENTS);
                    std::memset(wire[i], 0, sizeof(typename W::Type));
                }
            }
        }
    }
};

template <class Msg>
Expected<DdsReader<Msg>> DdsReader<Msg>::create(const DdsParticipant& participant,
                                                const std::string& topic, const DdsQos& qos,
                                                Callback callback, const DdsReaderLimits& limits) {
    if (!participant.impl()) return Error{"DDS reader on a moved-from participant"};
    if (!callback) return Error{"DDS reader on \"" + topic + "\" without a callback"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    impl->topic = topic;
    impl->callback = std::move(callback);
    impl->limits = limits;
    auto t = make_topic(impl->participant->handle, Impl::W::desc(), topic);
    if (!t) return Error{t.error()};
    impl->topic_handle = *t;
    for (void*& w : impl->wire) {
        w = dds_alloc(sizeof(typename Impl::W::Type));
        if (w == nullptr) return Error{"DDS reader on \"" + topic + "\": out of memory"};
        std::memset(w, 0, sizeof(typename Impl::W::Type));  // empty strings and sequences
    }

    dds_qos_t* q = make_qos(qos, false);
    dds_listener_t* listener = dds_create_listener(impl.get());
    dds_lset_data_available(listener, &Impl::on_data_available);
    const dds_entity_t rd =
        dds_create_reader(impl->participant->handle, impl->topic_handle, q, listener);
    dds_delete_listener(listener);
    dds_delete_qos(q);
    if (rd < 0) {
        return Error{dds_error(("creating a DDS reader on \"" + topic + "\"").c_str(), rd)};
    }
    impl->reader = rd;
    // Samples that arrived between creation and now (transient-local history) may have been
    // signalled before the listener saw them: take them once.
    impl->take_all(rd);
    return DdsReader(std::move(impl));
}

template <class Msg>
DdsReader<Msg>::DdsReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
template <class Msg>
DdsReader<Msg>::DdsReader(DdsReader&&) noexcept = default;
template <class Msg>
DdsReader<Msg>& DdsReader<Msg>::operator=(DdsReader&&) noexcept = default;
template <class Msg>
DdsReader<Msg>::~DdsReader() = default;

template <class Msg>
const std::string& DdsReader<Msg>::topic() const {
    return impl_->topic;
}
template <class Msg>
std::string DdsReader<Msg>::type_name() const {
    return topic_type_name(impl_->topic_handle);
}
template <class Msg>
DdsReaderStats DdsReader<Msg>::stats() const {
    const std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    return impl_->stats;
}
template <class Msg>
std::size_t DdsReader<Msg>::matched_writers() const {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(impl_->reader, &st) < 0) return 0;
    return st.current_count;
}
template <class Msg>
bool DdsReader<Msg>::wait_for_writers(std::size_t n, double timeout_s) const {
    return poll_until(timeout_s, [&] { return matched_writers() >= n; });
}

// ---------------------------------------------------------------------------------------------
// Writer

template <class Msg>
struct DdsWriter<Msg>::Impl {
    using W = Wire<Msg>;
    std::shared_ptr<DdsParticipant::Impl> participant;
    std::string topic;
    dds_entity_t topic_handle = 0;
    dds_entity_t writer = 0;
    std::mutex mutex;  // guards scratch
    typename W::Scratch scratch;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (writer > 0) dds_delete(writer);
        if (topic_handle > 0) dds_delete(topic_handle);
    }
};

template <class Msg>
Expected<DdsWriter<Msg>> DdsWriter<Msg>::create(const DdsParticipant& participant,
                                                const std::string& topic, const DdsQos& qos) {
    if (!participant.impl()) return Error{"DDS writer on a moved-from participant"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    impl->topic = topic;
    auto t = make_topic(impl->participant->handle, Impl::W::desc(), topic);
    if (!t) return Error{t.error()};
    impl->topic_handle = *t;
    dds_qos_t* q = make_qos(qos, true);
    const dds_entity_t wr =
        dds_create_writer(impl->participant->handle, impl->topic_handle, q, nullptr);
    dds_delete_qos(q);
    if (wr < 0) {
        return Error{dds_error(("creating a DDS writer on \"" + topic + "\"").c_str(), wr)};
    }
    impl->writer = wr;
    return DdsWriter(std::move(impl));
}

template <class Msg>
Status DdsWriter<Msg>::write(const Msg& msg) {
    const std::lock_guard<std::mutex> lock(impl_->mutex);
    typename Impl::W::Type w{};
    const Status converted = Impl::W::to_wire(msg, &w, &impl_->scratch);
    if (!converted) return Error{impl_->topic + ": " + converted.error()};
    const dds_return_t rc = dds_write(impl_->writer, &w);
    if (rc < 0) return Error{dds_error(("writing to \"" + impl_->topic + "\"").c_str(), rc)};
    return Ok{};
}

template <class Msg>
DdsWriter<Msg>::DdsWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
template <class Msg>
DdsWriter<Msg>::DdsWriter(DdsWriter&&) noexcept = default;
template <class Msg>
DdsWriter<Msg>& DdsWriter<Msg>::operator=(DdsWriter&&) noexcept = default;
template <class Msg>
DdsWriter<Msg>::~DdsWriter() = default;

template <class Msg>
const std::string& DdsWriter<Msg>::topic() const {
    return impl_->topic;
}
template <class Msg>
std::string DdsWriter<Msg>::type_name() const {
    return topic_type_name(impl_->topic_handle);
}
template <class Msg>
std::size_t DdsWriter<Msg>::matched_readers() const {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(impl_->writer, &st) < 0) return 0;
    return st.current_count;
}
template <class Msg>
bool DdsWriter<Msg>::wait_for_readers(std::size_t n, double timeout_s) const {
    return poll_until(timeout_s, [&] { return matched_readers() >= n; });
}
template <class Msg>
bool DdsWriter<Msg>::wait_for_acks(double timeout_s) const {
    const auto timeout_ns = static_cast<dds_duration_t>(std::max(0.0, timeout_s) * 1e9);
    return dds_wait_for_acks(impl_->writer, timeout_ns) == DDS_RETCODE_OK;
}

template <class Msg>
Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant& participant,
                                                  const Msg& msg) {
    using W = Wire<Msg>;
    if (!participant.impl()) return Error{"dds_serialize on a moved-from participant"};
    // A topic of its own per call, so nothing else is read from it.
    static std::atomic<std::uint64_t> counter{0};
    const std::string name = "plumb_serialize_" + std::to_string(::getpid()) + "_" +
                             std::to_string(counter.fetch_add(1));
    const dds_entity_t pp = participant.impl()->handle;
    auto t = make_topic(pp, W::desc(), name);
    if (!t) return Error{t.error()};
    const DdsQos qos{true, false, 1};
    dds_qos_t* wq = make_qos(qos, true);
    dds_qos_t* rq = make_qos(qos, false);
    const dds_entity_t rd = dds_create_reader(pp, *t, rq, nullptr);
    const dds_entity_t wr = dds_create_writer(pp, *t, wq, nullptr);
    dds_delete_qos(wq);
    dds_delete_qos(rq);
    Expected<std::vector<std::uint8_t>> result = Error{"serialising: no sample came back"};
    typename W::Type w{};
    typename W::Scratch scratch;
    const Status converted = W::to_wire(msg, &w, &scratch);
    if (rd < 0 || wr < 0) {
        result = Error{dds_error("serialising: creating the endpoints", rd < 0 ? rd : wr)};
    } else if (!converted) {
        result = Error{converted.error()};
    } else if (const dds_return_t rc = dds_write(wr, &w); rc < 0) {
        result = Error{dds_error("serialising: writing", rc)};
    } else {
        // Local delivery is synchronous: the writer's serialised sample is in the reader now.
        ddsi_serdata* sd = nullptr;
        dds_sample_info_t info;
        if (dds_takecdr(rd, &sd, 1, &info, DDS_ANY_STATE) == 1 && sd != nullptr) {
            std::vector<std::uint8_t> bytes(ddsi_serdata_size(sd));
            ddsi_serdata_to_ser(sd, 0, bytes.size(), bytes.data());
            ddsi_serdata_unref(sd);
            result = std::move(bytes);
        }
    }
    if (wr > 0) dds_delete(wr);
    if (rd > 0) dds_delete(rd);
    dds_delete(*t);
    return result;
}

template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const PointCloud2Msg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const LivoxCustomMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&, const ImuMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const OdometryMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const HealthSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const TransformSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const RegisteredCloudSample&);

template class DdsReader<PointCloud2Msg>;
template class DdsReader<LivoxCustomMsg>;
template class DdsReader<ImuMsg>;
template class DdsReader<OdometryMsg>;
template class DdsReader<HealthSample>;
template class DdsReader<TransformSample>;

template class DdsWriter<PointCloud2Msg>;
template class DdsWriter<LivoxCustomMsg>;
template class DdsWriter<ImuMsg>;
template class DdsWriter<OdometryMsg>;
template class DdsWriter<HealthSample>;
template class DdsWriter<TransformSample>;
template class DdsWriter<RegisteredCloudSample>;

}  // namespace plumb::io
