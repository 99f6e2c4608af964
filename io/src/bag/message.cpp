// BagMessage: a message's typed accessors, deserialising its raw bytes on demand.
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/serialization.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>

#include <cstring>
#include <exception>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "livox_msg.hpp"
#include "plumb/io/bag.hpp"
#include "ros_convert.hpp"
#include "rosbag2.hpp"

namespace plumb::io {
namespace {

using bag_detail::from_ros;

// Deserializes the whole buffer; false if it is short, too long or a length field lies.
template <class T>
bool deserialize_exact(const std::vector<std::uint8_t>& raw, T* out) {
    // No message type plumb reads is empty, and an IStream over no buffer does pointer
    // arithmetic on null (undefined behaviour, found by the fuzz targets).
    if (raw.empty()) return false;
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

// roscpp's vector deserializer resizes to the claimed length before checking that the bytes are
// there, so a PointCloud2 claiming 2^32 fields or a 4 GB data block would allocate (and zero)
// that much before failing (found by tests/fuzz/pointcloud2_fuzz). This walks the message's
// wire layout first and refuses any length that the remaining bytes cannot hold.
class LengthWalk {
  public:
    explicit LengthWalk(const std::vector<std::uint8_t>& raw) : raw_(raw) {}
    bool skip(std::uint64_t n) {
        if (n > raw_.size() - at_) return false;
        at_ += static_cast<std::size_t>(n);
        return true;
    }
    bool u32(std::uint32_t* v) {
        if (raw_.size() - at_ < 4) return false;
        std::memcpy(v, raw_.data() + at_, 4);
        at_ += 4;
        return true;
    }
    // A uint32 count of elements of at least `min_bytes` each; false when they cannot fit.
    bool count(std::uint64_t min_bytes, std::uint32_t* n) {
        return u32(n) && static_cast<std::uint64_t>(*n) * min_bytes <= raw_.size() - at_;
    }
    bool string() {
        std::uint32_t n = 0;
        return u32(&n) && skip(n);
    }
    bool at_end() const { return at_ == raw_.size(); }

  private:
    const std::vector<std::uint8_t>& raw_;
    std::size_t at_ = 0;
};

bool pointcloud2_lengths_fit(const std::vector<std::uint8_t>& raw) {
    LengthWalk w(raw);
    std::uint32_t n = 0;
    if (!w.skip(12) || !w.string() || !w.skip(8)) return false;  // seq, stamp, frame; h, w
    if (!w.count(4 + 4 + 1 + 4, &n)) return false;  // fields: name length, offset, type, count
    for (std::uint32_t i = 0; i < n; ++i) {
        if (!w.string() || !w.skip(9)) return false;
    }
    if (!w.skip(9)) return false;  // is_bigendian, point_step, row_step
    // data, is_dense, and nothing after it (roscpp's deserializer must use every byte).
    return w.count(1, &n) && w.skip(n) && w.skip(1) && w.at_end();
}

// sensor_msgs/PointCloud2 straight from its ROS1 wire bytes into `out`, in roscpp's field
// order, once pointcloud2_lengths_fit has accepted it (every length fits and the message ends
// at its last byte, as deserialize_exact requires), so `out` is only written when the message
// is good. Same values as roscpp's deserializer and from_ros, but into out's buffers: the point
// bytes are copied once into data's kept capacity instead of into a fresh, zeroed vector each
// scan.
class WireReader {
  public:
    explicit WireReader(const std::vector<std::uint8_t>& raw) : p_(raw.data()) {}
    std::uint32_t u32() {
        std::uint32_t v;
        std::memcpy(&v, p_, 4);
        p_ += 4;
        return v;
    }
    std::uint8_t u8() { return *p_++; }
    void string(std::string* s) {
        const std::uint32_t n = u32();
        s->assign(reinterpret_cast<const char*>(p_), n);
        p_ += n;
    }
    void bytes(std::vector<std::uint8_t>* v) {
        const std::uint32_t n = u32();
        v->assign(p_, p_ + n);
        p_ += n;
    }

  private:
    const std::uint8_t* p_;
};

void read_pointcloud2(const std::vector<std::uint8_t>& raw, PointCloud2Msg* out) {
    WireReader r(raw);
    out->header.seq = r.u32();
    const std::uint32_t sec = r.u32();
    const std::uint32_t nsec = r.u32();
    // ros::Time::toNSec, as from_ros(std_msgs::Header) takes it.
    out->header.stamp_ns = static_cast<std::int64_t>(
        static_cast<std::uint64_t>(sec) * 1000000000ULL + static_cast<std::uint64_t>(nsec));
    r.string(&out->header.frame_id);
    out->height = r.u32();
    out->width = r.u32();
    out->fields.resize(r.u32());
    for (PointField& f : out->fields) {
        r.string(&f.name);
        f.offset = r.u32();
        f.datatype = r.u8();
        f.count = r.u32();
    }
    out->is_bigendian = r.u8() != 0;
    out->point_step = r.u32();
    out->row_step = r.u32();
    r.bytes(&out->data);
    out->is_dense = r.u8() != 0;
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

std::string ros1_md5sum(const std::string& datatype) {
    namespace mt = ros::message_traits;
    if (datatype == kPointCloud2Type) return mt::MD5Sum<sensor_msgs::PointCloud2>::value();
    if (datatype == kImuType) return mt::MD5Sum<sensor_msgs::Imu>::value();
    if (datatype == mt::DataType<geometry_msgs::PoseStamped>::value()) {
        return mt::MD5Sum<geometry_msgs::PoseStamped>::value();
    }
    if (datatype == mt::DataType<nav_msgs::Odometry>::value()) {
        return mt::MD5Sum<nav_msgs::Odometry>::value();
    }
    if (datatype == mt::DataType<std_msgs::String>::value()) {
        return mt::MD5Sum<std_msgs::String>::value();
    }
    if (datatype == kLivoxCustomType || datatype == kLivoxCustomType2) return kLivoxCustomMd5;
    return "";
}

BagMessage BagMessage::from_raw(std::string topic, std::string datatype, std::string md5sum,
                                std::int64_t time_ns, std::vector<std::uint8_t> raw) {
    BagMessage m;
    m.topic_ = std::move(topic);
    m.datatype_ = std::move(datatype);
    m.md5sum_ = std::move(md5sum);
    m.time_ns_ = time_ns;
    m.raw_ = std::move(raw);
    return m;
}

namespace {
constexpr const char* kCdr = "cdr";
}  // namespace

BagMessage BagMessage::from_cdr(std::string topic, const std::string& ros2_type,
                                std::int64_t time_ns, std::vector<std::uint8_t> raw) {
    BagMessage m;
    m.topic_ = std::move(topic);
    m.datatype_ = bag_detail::ros1_type_name(ros2_type);
    m.md5sum_ = ros1_md5sum(m.datatype_);
    m.time_ns_ = time_ns;
    m.raw_ = std::move(raw);
    m.encoding_ = kCdr;
    return m;
}

bool BagMessage::to_pointcloud2(PointCloud2Msg* out) const {
    if (encoding_ == kCdr) {
        std::string why;
        return datatype_ == kPointCloud2Type && bag_detail::cdr_decode(raw_, out, &why);
    }
    if (!is_type<sensor_msgs::PointCloud2>(*this, kPointCloud2Type)) return false;
    if (!pointcloud2_lengths_fit(raw_)) return false;
    read_pointcloud2(raw_, out);
    return true;
}

std::optional<PointCloud2Msg> BagMessage::as_pointcloud2() const {
    PointCloud2Msg out;
    if (!to_pointcloud2(&out)) return std::nullopt;
    return out;
}

bool BagMessage::to_livox(LivoxCustomMsg* out) const {
    if (encoding_ == kCdr) {
        std::string why;
        return (datatype_ == kLivoxCustomType || datatype_ == kLivoxCustomType2) &&
               bag_detail::cdr_decode(raw_, out, &why);
    }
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
    if (encoding_ == kCdr) {
        ImuMsg out;
        std::string why;
        if (datatype_ != kImuType || !bag_detail::cdr_decode(raw_, &out, &why)) return std::nullopt;
        return out;
    }
    const auto m = read_ros<sensor_msgs::Imu>(*this, kImuType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<PoseStampedMsg> BagMessage::as_pose_stamped() const {
    if (encoding_ == kCdr) {
        PoseStampedMsg out;
        std::string why;
        if (datatype_ != kPoseStampedType || !bag_detail::cdr_decode(raw_, &out, &why)) {
            return std::nullopt;
        }
        return out;
    }
    const auto m = read_ros<geometry_msgs::PoseStamped>(*this, kPoseStampedType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<OdometryMsg> BagMessage::as_odometry() const {
    if (encoding_ == kCdr) {
        OdometryMsg out;
        std::string why;
        if (datatype_ != kOdometryType || !bag_detail::cdr_decode(raw_, &out, &why)) {
            return std::nullopt;
        }
        return out;
    }
    const auto m = read_ros<nav_msgs::Odometry>(*this, kOdometryType);
    if (!m) return std::nullopt;
    return from_ros(*m);
}

std::optional<std::string> BagMessage::as_string() const {
    if (encoding_ == kCdr) return std::nullopt;
    const auto m = read_ros<std_msgs::String>(*this, kStringType);
    if (!m) return std::nullopt;
    return m->data;
}

}  // namespace plumb::io
