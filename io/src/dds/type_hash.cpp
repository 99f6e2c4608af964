// ROS 2 type description hashes (REP 2016). A type description lists the fields of a type and
// of every type it refers to; the hash is SHA-256 over its JSON with default values removed.
// SHA-256 comes from OpenSSL's libcrypto (Debian's libssl-dev): a reviewed, tested
// implementation rather than one of our own, for a digest that other tools must reproduce.
#include <openssl/evp.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "plumb/io/ros2_type_hash.hpp"

namespace plumb::io {
namespace {

// type_description_interfaces/msg/FieldType ids. Arrays add 48, bounded sequences 96,
// unbounded sequences 144.
enum : std::uint8_t {
    kNested = 1,
    kUint8 = 3,
    kInt32 = 6,
    kUint32 = 7,
    kUint64 = 9,
    kFloat = 10,
    kDouble = 11,
    kBool = 15,
    kString = 17,
};
constexpr std::uint8_t kArray = 48;
constexpr std::uint8_t kSequence = 144;

struct Field {
    const char* name;
    std::uint8_t type_id;
    std::uint64_t capacity;   // array length; 0 otherwise
    const char* nested_type;  // "" unless a nested type
};

using Fields = std::vector<Field>;

Field nested(const char* name, const char* type) { return {name, kNested, 0, type}; }
Field plain(const char* name, std::uint8_t id) { return {name, id, 0, ""}; }

const std::map<std::string, Fields>& descriptions() {
    static const std::map<std::string, Fields> d = {
        {"builtin_interfaces/msg/Time", {plain("sec", kInt32), plain("nanosec", kUint32)}},
        {"std_msgs/msg/Header",
         {nested("stamp", "builtin_interfaces/msg/Time"), plain("frame_id", kString)}},
        {"geometry_msgs/msg/Vector3",
         {plain("x", kDouble), plain("y", kDouble), plain("z", kDouble)}},
        {"geometry_msgs/msg/Point",
         {plain("x", kDouble), plain("y", kDouble), plain("z", kDouble)}},
        {"geometry_msgs/msg/Quaternion",
         {plain("x", kDouble), plain("y", kDouble), plain("z", kDouble), plain("w", kDouble)}},
        {"geometry_msgs/msg/Pose",
         {nested("position", "geometry_msgs/msg/Point"),
          nested("orientation", "geometry_msgs/msg/Quaternion")}},
        {"geometry_msgs/msg/PoseStamped",
         {nested("header", "std_msgs/msg/Header"), nested("pose", "geometry_msgs/msg/Pose")}},
        {"geometry_msgs/msg/PoseWithCovariance",
         {nested("pose", "geometry_msgs/msg/Pose"), {"covariance", kDouble + kArray, 36, ""}}},
        {"geometry_msgs/msg/PoseWithCovarianceStamped",
         {nested("header", "std_msgs/msg/Header"),
          nested("pose", "geometry_msgs/msg/PoseWithCovariance")}},
        {"geometry_msgs/msg/Twist",
         {nested("linear", "geometry_msgs/msg/Vector3"),
          nested("angular", "geometry_msgs/msg/Vector3")}},
        {"geometry_msgs/msg/TwistWithCovariance",
         {nested("twist", "geometry_msgs/msg/Twist"), {"covariance", kDouble + kArray, 36, ""}}},
        {"geometry_msgs/msg/Transform",
         {nested("translation", "geometry_msgs/msg/Vector3"),
          nested("rotation", "geometry_msgs/msg/Quaternion")}},
        {"geometry_msgs/msg/TransformStamped",
         {nested("header", "std_msgs/msg/Header"), plain("child_frame_id", kString),
          nested("transform", "geometry_msgs/msg/Transform")}},
        {"tf2_msgs/msg/TFMessage",
         {{"transforms", kNested + kSequence, 0, "geometry_msgs/msg/TransformStamped"}}},
        {"nav_msgs/msg/Odometry",
         {nested("header", "std_msgs/msg/Header"), plain("child_frame_id", kString),
          nested("pose", "geometry_msgs/msg/PoseWithCovariance"),
          nested("twist", "geometry_msgs/msg/TwistWithCovariance")}},
        {"sensor_msgs/msg/Imu",
         {nested("header", "std_msgs/msg/Header"),
          nested("orientation", "geometry_msgs/msg/Quaternion"),
          {"orientation_covariance", kDouble + kArray, 9, ""},
          nested("angular_velocity", "geometry_msgs/msg/Vector3"),
          {"angular_velocity_covariance", kDouble + kArray, 9, ""},
          nested("linear_acceleration", "geometry_msgs/msg/Vector3"),
          {"linear_acceleration_covariance", kDouble + kArray, 9, ""}}},
        // Constants (INT8 = 1, ...) are not part of a type description.
        {"sensor_msgs/msg/PointField",
         {plain("name", kString), plain("offset", kUint32), plain("datatype", kUint8),
          plain("count", kUint32)}},
        {"sensor_msgs/msg/PointCloud2",
         {nested("header", "std_msgs/msg/Header"),
          plain("height", kUint32),
          plain("width", kUint32),
          {"fields", kNested + kSequence, 0, "sensor_msgs/msg/PointField"},
          plain("is_bigendian", kBool),
          plain("point_step", kUint32),
          plain("row_step", kUint32),
          {"data", kUint8 + kSequence, 0, ""},
          plain("is_dense", kBool)}},
        {"livox_ros_driver2/msg/CustomPoint",
         {plain("offset_time", kUint32), plain("x", kFloat), plain("y", kFloat), plain("z", kFloat),
          plain("reflectivity", kUint8), plain("tag", kUint8), plain("line", kUint8)}},
        {"livox_ros_driver2/msg/CustomMsg",
         {nested("header", "std_msgs/msg/Header"),
          plain("timebase", kUint64),
          plain("point_num", kUint32),
          plain("lidar_id", kUint8),
          {"rsvd", kUint8 + kArray, 3, ""},
          {"points", kNested + kSequence, 0, "livox_ros_driver2/msg/CustomPoint"}}},
        // Ours, field for field as io/idl/plumb_msgs.idl.
        {"plumb_msgs/msg/Health",
         {nested("header", "std_msgs/msg/Header"),
          plain("level", kUint8),
          plain("status_bits", kUint32),
          plain("message", kString),
          plain("layout", kString),
          plain("dim", kUint32),
          nested("gravity_mps2", "geometry_msgs/msg/Vector3"),
          plain("gravity_norm_mps2", kDouble),
          nested("bias_acc_mps2", "geometry_msgs/msg/Vector3"),
          nested("bias_gyr_radps", "geometry_msgs/msg/Vector3"),
          nested("velocity_mps", "geometry_msgs/msg/Vector3"),
          plain("correction_gap_s", kDouble),
          plain("correction_gap_longest_s", kDouble),
          plain("effective_points", kUint32),
          plain("corrections", kUint64),
          plain("rejections", kUint64),
          plain("resets", kUint32),
          plain("last_reset_reason", kString),
          plain("switches", kUint32),
          nested("last_switch_stamp", "builtin_interfaces/msg/Time"),
          plain("layout_before", kString),
          plain("layout_after", kString),
          plain("imu_received", kUint64),
          plain("scans_received", kUint64),
          plain("imu_dropped", kUint64),
          plain("scans_dropped", kUint64),
          plain("imu_rejected", kUint64),
          plain("scans_rejected", kUint64),
          plain("points_nonfinite", kUint64),
          plain("core_ms_last", kDouble),
          plain("core_ms_p50", kDouble),
          plain("core_ms_p99", kDouble),
          plain("latency_ms_last", kDouble),
          plain("latency_ms_p50", kDouble),
          plain("latency_ms_p99", kDouble),
          plain("scan_rate_hz", kDouble),
          plain("heartbeat", kBool),
          plain("dds_peers_refused", kUint64)}},
    };
    return d;
}

// {"type_name": "...", "fields": [...]}; names are identifiers and slashes, nothing to escape.
void append_individual(const std::string& name, const Fields& fields, std::string* out) {
    *out += "{\"type_name\": \"" + name + "\", \"fields\": [";
    for (std::size_t i = 0; i < fields.size(); ++i) {
        const Field& f = fields[i];
        if (i > 0) *out += ", ";
        *out += "{\"name\": \"" + std::string(f.name) +
                "\", \"type\": {\"type_id\": " + std::to_string(f.type_id) +
                ", \"capacity\": " + std::to_string(f.capacity) +
                ", \"string_capacity\": 0, \"nested_type_name\": \"" + f.nested_type + "\"}}";
    }
    *out += "]}";
}

}  // namespace

std::vector<std::string> ros2_described_types() {
    std::vector<std::string> names;
    for (const auto& [name, fields] : descriptions()) names.push_back(name);
    return names;
}

Expected<std::string> ros2_type_description_json(const std::string& ros_type) {
    const auto& d = descriptions();
    const auto top = d.find(ros_type);
    if (top == d.end()) return Error{"no ROS 2 type description for \"" + ros_type + "\""};
    // Every type reachable from the top one, once, sorted by name (std::set).
    std::set<std::string> referenced;
    std::vector<std::string> pending{ros_type};
    while (!pending.empty()) {
        const std::string name = pending.back();
        pending.pop_back();
        for (const Field& f : d.at(name)) {
            if (f.nested_type[0] == '\0') continue;
            if (d.count(f.nested_type) == 0) {
                return Error{std::string("no ROS 2 type description for \"") + f.nested_type +
                             "\" (in " + name + ")"};
            }
            if (referenced.insert(f.nested_type).second) pending.push_back(f.nested_type);
        }
    }
    std::string json = "{\"type_description\": ";
    append_individual(ros_type, top->second, &json);
    json += ", \"referenced_type_descriptions\": [";
    bool first = true;
    for (const std::string& name : referenced) {
        if (!first) json += ", ";
        first = false;
        append_individual(name, d.at(name), &json);
    }
    json += "]}";
    return json;
}

Expected<std::string> ros2_type_hash(const std::string& ros_type) {
    const auto json = ros2_type_description_json(ros_type);
    if (!json) return Error{json.error()};
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    if (EVP_Digest(json->data(), json->size(), digest, &n, EVP_sha256(), nullptr) != 1 || n != 32) {
        return Error{"SHA-256 of the type description of " + ros_type + " failed"};
    }
    static const char* const kHex = "0123456789abcdef";
    std::string out = "RIHS01_";
    for (unsigned int i = 0; i < n; ++i) {
        out += kHex[digest[i] >> 4];
        out += kHex[digest[i] & 0x0f];
    }
    return out;
}

std::string ros2_type_from_dds(const std::string& dds_type_name) {
    // pkg::msg::dds_::Type_
    const std::string mid = "::msg::dds_::";
    const std::size_t at = dds_type_name.find(mid);
    if (at == std::string::npos || at == 0 || dds_type_name.size() < at + mid.size() + 2 ||
        dds_type_name.back() != '_') {
        return {};
    }
    const std::string type =
        dds_type_name.substr(at + mid.size(), dds_type_name.size() - at - mid.size() - 1);
    if (type.find(':') != std::string::npos) return {};
    return dds_type_name.substr(0, at) + "/msg/" + type;
}

}  // namespace plumb::io
