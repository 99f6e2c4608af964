// BagReader / BagWriter over Debian's librosbag-storage. rosbag reports every problem by
// throwing; this file is the boundary where those exceptions become Error messages.
#include "plumb/io/bag.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/header.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/chunked_file.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <utility>

namespace plumb::io {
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

const std::string& livox_definition() {
    static const std::string text =
        std::string(kLivoxCustomMsgText) + kMsgSeparator + "MSG: std_msgs/Header\n" +
        ros::message_traits::Definition<std_msgs::Header>::value() + kMsgSeparator +
        "MSG: livox_ros_driver/CustomPoint\n" + kLivoxCustomPointText;
    return text;
}

// Bytes of one CustomPoint on the wire: offset_time, x, y, z, reflectivity, tag, line.
constexpr std::uint32_t kLivoxPointBytes = 4 + 3 * 4 + 3;
// A message claiming more than this is a corrupt length field, not data.
constexpr std::uint32_t kMaxMessageBytes = 1U << 30;

}  // namespace
}  // namespace plumb::io

// ROS traits and serializer for plumb's LivoxCustomMsg: the wire format of
// livox_ros_driver/CustomMsg, so FAST-LIO2's livox input subscribes to bags written here.
namespace ros {
namespace message_traits {
template <>
struct IsMessage<plumb::io::LivoxCustomMsg> : TrueType {};
template <>
struct HasHeader<plumb::io::LivoxCustomMsg> : TrueType {};
template <>
struct MD5Sum<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::kLivoxCustomMd5; }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
template <>
struct DataType<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::kLivoxCustomType; }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
template <>
struct Definition<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::livox_definition().c_str(); }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
}  // namespace message_traits

namespace serialization {
template <>
struct Serializer<plumb::io::LivoxCustomMsg> {
    template <typename Stream>
    static void write(Stream& stream, const plumb::io::LivoxCustomMsg& m) {
        stream.next(m.header.seq);
        stream.next(static_cast<std::uint32_t>(m.header.stamp_ns / 1000000000));
        stream.next(static_cast<std::uint32_t>(m.header.stamp_ns % 1000000000));
        stream.next(m.header.frame_id);
        stream.next(m.timebase_ns);
        stream.next(m.point_num);
        stream.next(m.lidar_id);
        for (const std::uint8_t b : m.rsvd) stream.next(b);  // fixed-size array: no length
        stream.next(static_cast<std::uint32_t>(m.points.size()));
        for (const auto& p : m.points) {
            stream.next(p.offset_time_ns);
            stream.next(p.x_m);
            stream.next(p.y_m);
            stream.next(p.z_m);
            stream.next(p.reflectivity);
            stream.next(p.tag);
            stream.next(p.line);
        }
    }

    template <typename Stream>
    static void read(Stream& stream, plumb::io::LivoxCustomMsg& m) {
        std::uint32_t sec = 0;
        std::uint32_t nsec = 0;
        stream.next(m.header.seq);
        stream.next(sec);
        stream.next(nsec);
        m.header.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
        stream.next(m.header.frame_id);
        stream.next(m.timebase_ns);
        stream.next(m.point_num);
        stream.next(m.lidar_id);
        for (std::uint8_t& b : m.rsvd) stream.next(b);
        std::uint32_t n = 0;
        stream.next(n);
        // Check the claimed length against the bytes left before allocating for it.
        if (static_cast<std::uint64_t>(n) * plumb::io::kLivoxPointBytes > stream.getLength()) {
            throwStreamOverrun();
        }
        m.points.resize(n);
        for (auto& p : m.points) {
            stream.next(p.offset_time_ns);
            stream.next(p.x_m);
            stream.next(p.y_m);
            stream.next(p.z_m);
            stream.next(p.reflectivity);
            stream.next(p.tag);
            stream.next(p.line);
        }
    }

    static std::uint32_t serializedLength(const plumb::io::LivoxCustomMsg& m) {
        return 4 + 8 + 4 + static_cast<std::uint32_t>(m.header.frame_id.size()) + 8 + 4 + 1 + 3 +
               4 + static_cast<std::uint32_t>(m.points.size()) * plumb::io::kLivoxPointBytes;
    }
};
}  // namespace serialization
}  // namespace ros

namespace plumb::io {
namespace {

std::string to_string_time(std::int64_t ns) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), "%.9f", static_cast<double>(ns) * 1e-9);
    return buf;
}

// --- conversions between plumb::io messages and the ROS types -------------------------------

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

std::string describe_exception(const std::exception& e) {
    const std::string what = e.what();
    return what.empty() ? std::string("unknown rosbag error") : what;
}

// --- structure check ----------------------------------------------------------------------------
// librosbag-storage trusts the offsets and lengths it reads: a record length or an index offset
// overwritten by corruption makes it read past its buffers (a crash, not an exception). Before
// handing a file to it, walk the record framing of the ROS1 bag v2.0 format once: every record
// fits in the file, every chunk decompresses (with rosbag's own decompressors) to records that
// fit in the chunk, and every index entry points at the start of a message record of the chunk
// it follows. Reading itself stays librosbag's.

struct RecordHeader {
    std::map<std::string, std::string> fields;
    std::uint8_t op = 0;
};

bool parse_record_header(std::uint8_t* data, std::uint32_t len, RecordHeader* out) {
    ros::Header header;
    std::string error;
    if (!header.parse(data, len, error)) return false;
    out->fields.clear();
    for (const auto& [name, value] : *header.getValues()) out->fields[name] = value;
    const auto op = out->fields.find("op");
    if (op == out->fields.end() || op->second.size() != 1) return false;
    out->op = static_cast<std::uint8_t>(op->second[0]);
    return true;
}

template <class T>
bool field_as(const RecordHeader& h, const std::string& name, T* out) {
    const auto it = h.fields.find(name);
    if (it == h.fields.end() || it->second.size() != sizeof(T)) return false;
    std::memcpy(out, it->second.data(), sizeof(T));
    return true;
}

// Walks the records inside one (decompressed) chunk; fills the offsets of message records.
std::string check_chunk_records(std::vector<std::uint8_t>* chunk, std::set<std::uint32_t>* msgs) {
    msgs->clear();
    const std::uint64_t size = chunk->size();
    std::uint64_t pos = 0;
    RecordHeader header;
    while (pos < size) {
        std::uint32_t header_len = 0;
        std::uint32_t data_len = 0;
        if (pos + 4 > size) return "record length cut at chunk offset " + std::to_string(pos);
        std::memcpy(&header_len, chunk->data() + pos, 4);
        if (pos + 4 + header_len + 4 > size) {
            return "record header overruns the chunk at offset " + std::to_string(pos);
        }
        if (!parse_record_header(chunk->data() + pos + 4, header_len, &header)) {
            return "unparsable record header at chunk offset " + std::to_string(pos);
        }
        std::memcpy(&data_len, chunk->data() + pos + 4 + header_len, 4);
        if (pos + 8 + header_len + data_len > size) {
            return "record data overruns the chunk at offset " + std::to_string(pos);
        }
        if (header.op == rosbag::OP_MSG_DATA) msgs->insert(static_cast<std::uint32_t>(pos));
        pos += 8ULL + header_len + data_len;
    }
    return {};
}

std::string check_bag_structure(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(0, std::ios::end);
    const std::uint64_t file_size = static_cast<std::uint64_t>(in.tellg());
    in.seekg(0);
    char magic[13] = {};
    in.read(magic, 13);
    if (!in || std::string(magic, 13) != "#ROSBAG V2.0\n") return {};  // rosbag judges others
    std::uint64_t pos = 13;
    std::vector<std::uint8_t> header_bytes;
    std::vector<std::uint8_t> data;
    std::vector<std::uint8_t> chunk;
    std::set<std::uint32_t> msg_offsets;
    bool encrypted = false;
    rosbag::ChunkedFile decompressor;
    RecordHeader header;
    const auto where = [&](std::uint64_t at) { return " at file offset " + std::to_string(at); };
    while (pos < file_size) {
        std::uint32_t header_len = 0;
        std::uint32_t data_len = 0;
        if (pos + 4 > file_size) return "record length cut off" + where(pos);
        in.seekg(static_cast<std::streamoff>(pos));
        in.read(reinterpret_cast<char*>(&header_len), 4);
        if (pos + 8 + static_cast<std::uint64_t>(header_len) > file_size) {
            return "record header overruns the file" + where(pos);
        }
        header_bytes.resize(header_len);
        in.read(reinterpret_cast<char*>(header_bytes.data()), header_len);
        in.read(reinterpret_cast<char*>(&data_len), 4);
        if (!in) return "read error" + where(pos);
        if (!parse_record_header(header_bytes.data(), header_len, &header)) {
            return "unparsable record header" + where(pos);
        }
        const std::uint64_t data_pos = pos + 8 + header_len;
        if (data_pos + data_len > file_size) return "record data overruns the file" + where(pos);
        if (header.op == rosbag::OP_FILE_HEADER) {
            const auto it = header.fields.find("encryptor");
            encrypted = it != header.fields.end() && !it->second.empty();
        } else if (header.op == rosbag::OP_CHUNK && !encrypted) {
            std::string compression;
            std::uint32_t size = 0;
            const auto it = header.fields.find("compression");
            if (it != header.fields.end()) compression = it->second;
            if (!field_as(header, "size", &size)) return "chunk without size" + where(pos);
            data.resize(data_len);
            in.read(reinterpret_cast<char*>(data.data()), data_len);
            if (!in) return "read error in chunk" + where(pos);
            if (compression == "none") {
                if (size != data_len) return "chunk size mismatch" + where(pos);
                chunk.swap(data);
            } else {
                rosbag::compression::CompressionType type = rosbag::compression::Uncompressed;
                if (compression == "bz2") {
                    type = rosbag::compression::BZ2;
                } else if (compression == "lz4") {
                    type = rosbag::compression::LZ4;
                } else {
                    return "unknown chunk compression '" + compression + "'" + where(pos);
                }
                chunk.resize(size);
                try {
                    decompressor.decompress(type, chunk.data(), size, data.data(), data_len);
                } catch (const std::exception& e) {
                    return "chunk does not decompress (" + describe_exception(e) + ")" + where(pos);
                }
            }
            const std::string problem = check_chunk_records(&chunk, &msg_offsets);
            if (!problem.empty()) return problem + " in the chunk" + where(pos);
        } else if (header.op == rosbag::OP_INDEX_DATA && !encrypted) {
            std::uint32_t count = 0;
            if (!field_as(header, "count", &count) ||
                static_cast<std::uint64_t>(count) * 12 != data_len) {
                return "index record count does not match its size" + where(pos);
            }
            data.resize(data_len);
            in.read(reinterpret_cast<char*>(data.data()), data_len);
            for (std::uint32_t i = 0; i < count; ++i) {
                std::uint32_t offset = 0;
                std::memcpy(&offset, data.data() + 12 * i + 8, 4);  // after the 8-byte time
                if (msg_offsets.count(offset) == 0) {
                    return "index entry points inside a record" + where(pos);
                }
            }
        }
        pos = data_pos + data_len;
    }
    return {};
}
}  // namespace

// --- BagMessage -------------------------------------------------------------------------------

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

// --- BagReader and BagCursor ------------------------------------------------------------------

struct BagReader::Impl {
    rosbag::Bag bag;
    std::vector<BagTopicInfo> topics;
};

struct BagCursor::Impl {
    std::shared_ptr<const void> keep_open;  // the reader's state: the bag stays open meanwhile
    std::string path;
    std::vector<std::string> topics;
    std::unique_ptr<rosbag::View> view;
    rosbag::View::iterator it;
    rosbag::View::iterator end;
    bool started = false;
    bool done = false;
    std::uint64_t delivered = 0;
    std::int64_t last_time_ns = 0;
};

BagCursor::BagCursor() = default;
BagCursor::BagCursor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagCursor::BagCursor(BagCursor&&) noexcept = default;
BagCursor& BagCursor::operator=(BagCursor&&) noexcept = default;
BagCursor::~BagCursor() = default;

std::uint64_t BagCursor::size() const {
    if (!impl_ || !impl_->view) return 0;
    try {
        return impl_->view->size();
    } catch (const std::exception&) {
        return 0;
    }
}

bool BagCursor::next(BagMessage* out) {
    if (!impl_ || impl_->done) return false;
    try {
        if (!impl_->started) {
            impl_->started = true;
            if (!impl_->view) {
                impl_->done = true;
                return false;
            }
            impl_->it = impl_->view->begin();
            impl_->end = impl_->view->end();
        } else {
            ++impl_->it;
        }
        if (impl_->it == impl_->end) {
            impl_->done = true;
            return false;
        }
        const rosbag::MessageInstance& mi = *impl_->it;
        const std::uint32_t size = mi.size();
        if (size > kMaxMessageBytes) {
            throw std::runtime_error("message claims " + std::to_string(size) + " bytes");
        }
        out->topic_ = mi.getTopic();
        out->datatype_ = mi.getDataType();
        out->md5sum_ = mi.getMD5Sum();
        out->time_ns_ = static_cast<std::int64_t>(mi.getTime().toNSec());
        out->raw_.resize(size);
        ros::serialization::OStream stream(out->raw_.data(), size);
        mi.write(stream);
    } catch (const std::exception& e) {
        impl_->done = true;
        error_ = "bag '" + impl_->path + "': reading stopped after " +
                 std::to_string(impl_->delivered) + " messages (last record time " +
                 to_string_time(impl_->last_time_ns) + " s): " + describe_exception(e) +
                 " (truncated or corrupt chunk)";
        return false;
    }
    ++impl_->delivered;
    impl_->last_time_ns = out->time_ns_;
    return true;
}

BagReader::BagReader(std::string path, std::shared_ptr<Impl> impl)
    : path_(std::move(path)), impl_(std::move(impl)) {}
BagReader::BagReader(BagReader&&) noexcept = default;
BagReader& BagReader::operator=(BagReader&&) noexcept = default;
BagReader::~BagReader() = default;

Expected<BagReader> BagReader::open(const std::string& path, bool verify_structure) {
    if (!std::ifstream(path, std::ios::binary).good()) {
        return Error{"bag '" + path + "': cannot open the file (missing or not readable)"};
    }
    if (verify_structure) {
        const std::string problem = check_bag_structure(path);
        if (!problem.empty()) {
            return Error{"bag '" + path + "': corrupt or truncated: " + problem +
                         " (refused before librosbag reads it)"};
        }
    }
    auto impl = std::make_shared<Impl>();
    try {
        impl->bag.open(path, rosbag::bagmode::Read);
        rosbag::View all(impl->bag);
        std::map<std::string, BagTopicInfo> by_topic;
        for (const rosbag::ConnectionInfo* c : all.getConnections()) {
            auto [it, inserted] = by_topic.try_emplace(c->topic);
            if (inserted) {
                it->second.topic = c->topic;
                it->second.datatype = c->datatype;
                it->second.md5sum = c->md5sum;
            }
        }
        for (auto& [name, info] : by_topic) {
            rosbag::View one(impl->bag, rosbag::TopicQuery(name));
            info.count = one.size();
            impl->topics.push_back(info);
        }
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': not a readable ROS1 bag: " + describe_exception(e) +
                     " (a truncated bag, e.g. a recording that was not closed, has no index; "
                     "`rosbag reindex` can rebuild it)"};
    }
    return BagReader(path, std::move(impl));
}

std::vector<BagTopicInfo> BagReader::topics() const { return impl_->topics; }

std::optional<BagTopicInfo> BagReader::topic(const std::string& name) const {
    for (const auto& t : impl_->topics) {
        if (t.topic == name) return t;
    }
    return std::nullopt;
}

std::uint64_t BagReader::message_count() const {
    std::uint64_t n = 0;
    for (const auto& t : impl_->topics) n += t.count;
    return n;
}

BagCursor BagReader::read(const std::vector<std::string>& topics) const {
    auto impl = std::make_unique<BagCursor::Impl>();
    impl->keep_open = impl_;
    impl->path = path_;
    impl->topics = topics;
    try {
        if (topics.empty()) {
            impl->view = std::make_unique<rosbag::View>(impl_->bag);
        } else {
            impl->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(topics));
        }
    } catch (const std::exception& e) {
        BagCursor failed(std::move(impl));
        failed.error_ = "bag '" + path_ + "': cannot query messages: " + describe_exception(e);
        failed.impl_->done = true;
        return failed;
    }
    return BagCursor(std::move(impl));
}

Status BagReader::visit(const std::vector<std::string>& topics,
                        const std::function<bool(const BagMessage&)>& visitor) const {
    BagCursor cursor = read(topics);
    BagMessage m;
    while (cursor.next(&m)) {
        if (!visitor(m)) return Ok{};
    }
    if (cursor.failed()) return Error{cursor.error()};
    return Ok{};
}

// --- BagWriter ------------------------------------------------------------------------------

struct BagWriter::Impl {
    std::string path;
    rosbag::Bag bag;
    bool open = false;
};

BagWriter::BagWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagWriter::BagWriter(BagWriter&&) noexcept = default;
BagWriter& BagWriter::operator=(BagWriter&&) noexcept = default;
BagWriter::~BagWriter() {
    if (impl_) (void)close();
}

Expected<BagWriter> BagWriter::open(const std::string& path, BagCompression c) {
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    try {
        impl->bag.open(path, rosbag::bagmode::Write);
        switch (c) {
            case BagCompression::kNone:
                impl->bag.setCompression(rosbag::compression::Uncompressed);
                break;
            case BagCompression::kBz2:
                impl->bag.setCompression(rosbag::compression::BZ2);
                break;
            case BagCompression::kLz4:
                impl->bag.setCompression(rosbag::compression::LZ4);
                break;
        }
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': cannot create: " + describe_exception(e)};
    }
    impl->open = true;
    return BagWriter(std::move(impl));
}

namespace {

// Refuses what rosbag would throw on: a closed writer or a record time that is not positive.
Status check_writable(bool open, const std::string& path, const std::string& topic,
                      std::int64_t stamp_ns) {
    if (!open) return Error{"bag '" + path + "': write to " + topic + " after close()"};
    if (stamp_ns <= 0) {
        return Error{"bag '" + path + "': " + topic + " @ t=" + to_string_time(stamp_ns) +
                     " s: a record time must be positive (ROS1 bags cannot hold time 0)"};
    }
    return Ok{};
}

template <class RosMsg>
Status write_ros(rosbag::Bag* bag, const std::string& path, const std::string& topic,
                 std::int64_t stamp_ns, const RosMsg& msg) {
    try {
        bag->write(topic, ros_time(stamp_ns), msg);
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': writing " + topic + " @ t=" + to_string_time(stamp_ns) +
                     " s failed: " + describe_exception(e)};
    }
    return Ok{};
}

// Each typed write checks first, so no ROS copy is built for a message that is refused.
struct WriteTarget {
    rosbag::Bag* bag;
    bool open;
    const std::string& path;
};

template <class MakeMsg>
Status write_checked(const WriteTarget& target, const std::string& topic, std::int64_t stamp_ns,
                     MakeMsg make_msg) {
    Status status = check_writable(target.open, target.path, topic, stamp_ns);
    if (!status) return status;
    return write_ros(target.bag, target.path, topic, stamp_ns, make_msg());
}

}  // namespace

Status BagWriter::write(const std::string& topic, const PointCloud2Msg& m,
                        std::int64_t record_time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic,
                         record_time_ns > 0 ? record_time_ns : m.header.stamp_ns,
                         [&] { return to_ros(m); });
}

Status BagWriter::write(const std::string& topic, const LivoxCustomMsg& m,
                        std::int64_t record_time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic,
                         record_time_ns > 0 ? record_time_ns : m.header.stamp_ns,
                         [&]() -> const LivoxCustomMsg& { return m; });
}

Status BagWriter::write(const std::string& topic, const ImuMsg& m, std::int64_t record_time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic,
                         record_time_ns > 0 ? record_time_ns : m.header.stamp_ns,
                         [&] { return to_ros(m); });
}

Status BagWriter::write(const std::string& topic, const PoseStampedMsg& m,
                        std::int64_t record_time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic,
                         record_time_ns > 0 ? record_time_ns : m.header.stamp_ns,
                         [&] { return to_ros(m); });
}

Status BagWriter::write(const std::string& topic, const OdometryMsg& m,
                        std::int64_t record_time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic,
                         record_time_ns > 0 ? record_time_ns : m.header.stamp_ns,
                         [&] { return to_ros(m); });
}

Status BagWriter::write(const std::string& topic, const std::string& text, std::int64_t time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic, time_ns, [&] {
        std_msgs::String msg;
        msg.data = text;
        return msg;
    });
}

Status BagWriter::close() {
    if (!impl_ || !impl_->open) return Ok{};
    impl_->open = false;
    try {
        impl_->bag.close();
    } catch (const std::exception& e) {
        return Error{"bag '" + impl_->path + "': closing failed: " + describe_exception(e)};
    }
    return Ok{};
}

}  // namespace plumb::io
