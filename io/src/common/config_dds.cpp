// Rows and cross checks of the config's `dds` section (the struct is DdsConfig in
// plumb/io/dds_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "config_schema.hpp"
#include "plumb/io/dds_types.hpp"

namespace plumb::io {

std::string ros2_dds_topic(const std::string& ros_topic) {
    return (ros_topic.rfind('/', 0) == 0 ? "rt" : "rt/") + ros_topic;
}

const std::array<const char*, 6> kDdsEnclaveFiles = {
    "identity_ca.cert.pem",    "cert.pem",       "key.pem",
    "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s",
};

Status check_dds_enclave(const std::string& dir) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) {
        return Error{dir +
                     ": error: not a directory (dds.security.enclave names an SROS2 "
                     "enclave directory)"};
    }
    for (const char* name : kDdsEnclaveFiles) {
        const std::string path = (std::filesystem::path(dir) / name).string();
        if (!std::filesystem::is_regular_file(path, ec)) {
            return Error{path + ": error: missing (an enclave holds " +
                         "identity_ca.cert.pem, cert.pem, key.pem, permissions_ca.cert.pem, "
                         "governance.p7s and permissions.p7s)"};
        }
        std::ifstream in(path, std::ios::binary);
        if (!in.is_open()) {
            return Error{path + ": error: cannot read it: " + std::strerror(errno)};
        }
        char byte = 0;
        if (!in.read(&byte, 1)) return Error{path + ": error: empty"};
    }
    return Ok{};
}

DdsTopics resolve_dds_topics(const PlumbConfig& config) {
    const DdsConfig& d = config.dds;
    DdsTopics t;
    t.lidar = d.lidar_topic.empty() ? ros2_dds_topic(config.common.lid_topic) : d.lidar_topic;
    // No IMU topic (lidar_only): no IMU reader, an empty name.
    t.imu = !d.imu_topic.empty()              ? d.imu_topic
            : config.common.imu_topic.empty() ? std::string()
                                              : ros2_dds_topic(config.common.imu_topic);
    t.odom = d.odom_topic;
    t.health = d.health_topic;
    t.tf = d.tf_topic;
    t.cloud = d.cloud_topic;
    return t;
}

}  // namespace plumb::io

namespace plumb::io::config_detail {

void append_dds_rows(std::vector<KeySpec>* rows) {
    const std::initializer_list<KeySpec> dds = {
        {"dds.domain_id", Kind::kInt, closed(0, 232), PLUMB_FIELD(dds.domain_id), Role::kCanonical,
         "DDS domain (ROS_DOMAIN_ID)"},
        {"dds.config_xml", Kind::kString, kAnyValue, PLUMB_FIELD(dds.config_xml), Role::kCanonical,
         "Cyclone DDS XML file; empty: CYCLONEDDS_URI or Cyclone's defaults"},
        {"dds.lidar_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.lidar_topic),
         Role::kCanonical, "LiDAR input topic; empty: rt + common.lid_topic"},
        {"dds.imu_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.imu_topic), Role::kCanonical,
         "IMU input topic; empty: rt + common.imu_topic"},
        {"dds.odom_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.odom_topic), Role::kCanonical,
         "nav_msgs/Odometry output topic"},
        {"dds.health_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.health_topic),
         Role::kCanonical, "plumb_msgs/Health output topic (transient-local)"},
        {"dds.tf_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.tf_topic), Role::kCanonical,
         "tf2_msgs/TFMessage output topic"},
        {"dds.cloud_topic", Kind::kString, kAnyValue, PLUMB_FIELD(dds.cloud_topic),
         Role::kCanonical, "registered sensor_msgs/PointCloud2 output topic"},
        {"dds.world_frame", Kind::kString, kAnyValue, PLUMB_FIELD(dds.world_frame),
         Role::kCanonical, "odometry frame_id and tf parent"},
        {"dds.body_frame", Kind::kString, kAnyValue, PLUMB_FIELD(dds.body_frame), Role::kCanonical,
         "odometry child_frame_id and tf child (the IMU body)"},
        {"dds.input_best_effort", Kind::kBool, kAnyValue, PLUMB_FIELD(dds.input_best_effort),
         Role::kCanonical,
         "read inputs best effort (matches SensorDataQoS drivers); false: reliable"},
        {"dds.imu_depth", Kind::kSize, closed(1, 100000), PLUMB_FIELD(dds.imu_depth),
         Role::kCanonical, "IMU keep-last history, samples"},
        {"dds.cloud_depth", Kind::kSize, closed(1, 100), PLUMB_FIELD(dds.cloud_depth),
         Role::kCanonical, "point cloud keep-last history, clouds"},
        {"dds.odom_depth", Kind::kSize, closed(1, 100000), PLUMB_FIELD(dds.odom_depth),
         Role::kCanonical, "odometry keep-last history, poses"},
        {"dds.tf_depth", Kind::kSize, closed(1, 100000), PLUMB_FIELD(dds.tf_depth),
         Role::kCanonical, "tf keep-last history, messages"},
        {"dds.health_depth", Kind::kSize, closed(1, 1000), PLUMB_FIELD(dds.health_depth),
         Role::kCanonical, "health keep-last history kept for late subscribers"},
        {"dds.security.enclave", Kind::kString, kAnyValue, PLUMB_FIELD(dds.security_enclave),
         Role::kCanonical,
         "DDS Security: SROS2 enclave directory (certificates, governance, permissions); empty: "
         "off"},
        {"dds.lease_duration_s", Kind::kDouble, closed(0.5, 3600.0),
         PLUMB_FIELD(dds.lease_duration_s), Role::kCanonical,
         "participant lease: peers drop plumbd this long after its last message, s"},
        {"dds.ros2_graph", Kind::kBool, kAnyValue, PLUMB_FIELD(dds.ros2_graph), Role::kCanonical,
         "announce a ROS 2 node (ros_discovery_info, typehash in USER_DATA)"},
        {"dds.node_name", Kind::kString, kAnyValue, PLUMB_FIELD(dds.node_name), Role::kCanonical,
         "ROS 2 node name announced on ros_discovery_info"},
        {"dds.node_namespace", Kind::kString, kAnyValue, PLUMB_FIELD(dds.node_namespace),
         Role::kCanonical, "ROS 2 node namespace announced on ros_discovery_info"},
        {"dds.publish_odom", Kind::kBool, kAnyValue, PLUMB_FIELD(dds.publish_odom),
         Role::kCanonical, "publish odometry"},
        {"dds.publish_health", Kind::kBool, kAnyValue, PLUMB_FIELD(dds.publish_health),
         Role::kCanonical, "publish health"},
        {"dds.publish_tf", Kind::kBool, kAnyValue, PLUMB_FIELD(dds.publish_tf), Role::kCanonical,
         "publish the world -> body transform on the tf topic"},
    };
    rows->insert(rows->end(), dds);
}

namespace {

// What DDS and ROS 2 accept in a topic or frame name without surprises: no whitespace, no
// control characters. Empty only where the key allows it.
bool has_space_or_control(const std::string& s) {
    return std::any_of(s.begin(), s.end(), [](char ch) {
        const auto u = static_cast<unsigned char>(ch);
        return std::isspace(u) != 0 || std::iscntrl(u) != 0;
    });
}

}  // namespace

bool check_dds(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    const DdsConfig& d = c.dds;
    // (key, value, may be empty)
    const std::pair<const char*, const std::string*> names[] = {
        {"dds.lidar_topic", &d.lidar_topic}, {"dds.imu_topic", &d.imu_topic},
        {"dds.odom_topic", &d.odom_topic},   {"dds.health_topic", &d.health_topic},
        {"dds.tf_topic", &d.tf_topic},       {"dds.cloud_topic", &d.cloud_topic},
        {"dds.world_frame", &d.world_frame}, {"dds.body_frame", &d.body_frame},
    };
    for (const auto& [key, value] : names) {
        if (has_space_or_control(*value)) {
            return cc.fail({key}, "expected a name without spaces, got \"" + *value + "\"", err);
        }
        const bool may_be_empty =
            key == std::string("dds.lidar_topic") || key == std::string("dds.imu_topic");
        if (value->empty() && !may_be_empty) return cc.fail({key}, "must not be empty", err);
    }
    // ROS 2 names: a node name of letters, digits and underscores, not starting with a digit; a
    // namespace absolute ("/" or "/a/b"), without a trailing slash.
    const auto is_word = [](const std::string& w) {
        return !w.empty() && std::isdigit(static_cast<unsigned char>(w[0])) == 0 &&
               std::all_of(w.begin(), w.end(), [](char ch) {
                   return std::isalnum(static_cast<unsigned char>(ch)) != 0 || ch == '_';
               });
    };
    if (!is_word(d.node_name) || d.node_name.size() > 255) {
        return cc.fail(
            {"dds.node_name"},
            "expected a ROS 2 node name (letters, digits, _), got \"" + d.node_name + "\"", err);
    }
    bool ns_ok = !d.node_namespace.empty() && d.node_namespace[0] == '/' &&
                 d.node_namespace.size() <= 255 &&
                 (d.node_namespace.size() == 1 || d.node_namespace.back() != '/');
    for (std::size_t b = 1; ns_ok && b < d.node_namespace.size();) {
        const std::size_t e = std::min(d.node_namespace.find('/', b), d.node_namespace.size());
        ns_ok = is_word(d.node_namespace.substr(b, e - b));
        b = e + 1;
    }
    if (!ns_ok) {
        return cc.fail(
            {"dds.node_namespace"},
            "expected a ROS 2 namespace (\"/\" or \"/a/b\"), got \"" + d.node_namespace + "\"",
            err);
    }
    if (d.world_frame == d.body_frame) {
        return cc.fail({"dds.world_frame", "dds.body_frame"},
                       "world and body frames must differ (both \"" + d.world_frame + "\")", err);
    }
    // Input topics resolve like the adapters do (rt + the common topic) before comparing.
    const DdsTopics t = resolve_dds_topics(c);
    const std::pair<const char*, std::string> topics[] = {
        {"dds.lidar_topic", t.lidar},   {"dds.imu_topic", t.imu}, {"dds.odom_topic", t.odom},
        {"dds.health_topic", t.health}, {"dds.tf_topic", t.tf},   {"dds.cloud_topic", t.cloud},
    };
    for (std::size_t i = 0; i < std::size(topics); ++i) {
        for (std::size_t j = i + 1; j < std::size(topics); ++j) {
            if (!topics[i].second.empty() && topics[i].second == topics[j].second) {
                return cc.fail({topics[i].first, topics[j].first},
                               std::string(topics[i].first) + " and " + topics[j].first +
                                   " are both \"" + topics[i].second +
                                   "\"; each topic carries one type",
                               err);
            }
        }
    }
    if (!d.config_xml.empty() && !std::ifstream(d.config_xml).good()) {
        return cc.fail({"dds.config_xml"}, "cannot read Cyclone DDS XML file " + d.config_xml, err);
    }
    if (!d.security_enclave.empty()) {
        const Status files = check_dds_enclave(d.security_enclave);
        if (!files) return cc.fail({"dds.security.enclave"}, files.error(), err);
    }
    return true;
}

}  // namespace plumb::io::config_detail
