// ROS 2 type description hashes (REP 2016) against hashes written by ROS 2's own tools into
// recordings no one here made: tf2_msgs/msg/TFMessage from the sqlite3 bag's metadata.yaml,
// nav_msgs/msg/Odometry and geometry_msgs/msg/PoseWithCovarianceStamped from the channel
// metadata of the MCAP recording (../shared/testdata/ros2).
#include "plumb/io/ros2_type_hash.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace plumb::io {
namespace {

const std::string kRos2 = std::string(PLUMB_SHARED_TESTDATA) + "/ros2";

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// The `type_description_hash:` that follows `type: <ros_type>` in a rosbag2 metadata.yaml.
std::string hash_in_metadata(const std::string& yaml, const std::string& ros_type) {
    const std::size_t at = yaml.find("type: " + ros_type);
    if (at == std::string::npos) return {};
    const std::string key = "type_description_hash: ";
    const std::size_t h = yaml.find(key, at);
    if (h == std::string::npos) return {};
    return yaml.substr(h + key.size(), 7 + 64);
}

TEST(Ros2TypeHash, TfMessageMatchesTheRosbag2Metadata) {
    const std::string yaml = slurp(kRos2 + "/tf_example/metadata.yaml");
    if (yaml.empty()) GTEST_SKIP() << "fixture absent: " << kRos2 << "/tf_example/metadata.yaml";
    const std::string expected = hash_in_metadata(yaml, "tf2_msgs/msg/TFMessage");
    ASSERT_EQ(expected.rfind("RIHS01_", 0), 0U) << "no hash in the metadata";
    const auto h = ros2_type_hash("tf2_msgs/msg/TFMessage");
    ASSERT_TRUE(h.ok()) << h.error();
    EXPECT_EQ(*h, expected);
}

// rosbag2's MCAP writer stores each channel's hash as `topic_type_hash` metadata; our hashes
// of these two types must be among the strings in the file.
TEST(Ros2TypeHash, OdometryAndPoseWithCovarianceStampedAppearInTheMcap) {
    const std::string mcap = slurp(kRos2 + "/nav2_turtlebot.mcap");
    if (mcap.empty()) GTEST_SKIP() << "fixture absent: " << kRos2 << "/nav2_turtlebot.mcap";
    for (const char* type :
         {"nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseWithCovarianceStamped"}) {
        const auto h = ros2_type_hash(type);
        ASSERT_TRUE(h.ok()) << h.error();
        EXPECT_NE(mcap.find(*h), std::string::npos) << type << " " << *h;
    }
}

TEST(Ros2TypeHash, DescriptionIsPythonJsonOfTheFieldsWithReferencesSorted) {
    const auto j = ros2_type_description_json("tf2_msgs/msg/TFMessage");
    ASSERT_TRUE(j.ok()) << j.error();
    EXPECT_EQ(j->rfind("{\"type_description\": {\"type_name\": \"tf2_msgs/msg/TFMessage\", "
                       "\"fields\": [{\"name\": \"transforms\", \"type\": {\"type_id\": 145, "
                       "\"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": "
                       "\"geometry_msgs/msg/TransformStamped\"}}]}, "
                       "\"referenced_type_descriptions\": [{\"type_name\": "
                       "\"builtin_interfaces/msg/Time\"",
                       0),
              0U)
        << *j;
    // Six referenced types, in name order; Quaternion before Transform before Vector3.
    const std::size_t q = j->find("\"geometry_msgs/msg/Quaternion\", \"fields\"");
    const std::size_t t = j->find("\"geometry_msgs/msg/Transform\", \"fields\"");
    const std::size_t v = j->find("\"geometry_msgs/msg/Vector3\", \"fields\"");
    const std::size_t hd = j->find("\"std_msgs/msg/Header\", \"fields\"");
    ASSERT_NE(q, std::string::npos);
    EXPECT_LT(q, t);
    EXPECT_LT(t, v);
    EXPECT_LT(v, hd);
    EXPECT_EQ(j->find("default_value"), std::string::npos);
}

// PoseStamped (rosbag2 ground truth) has no recorded hash in the fixtures; its description is
// the header and Pose parts that PoseWithCovarianceStamped's verified hash also covers.
TEST(Ros2TypeHash, PoseStampedIsHeaderAndPoseWithTheirReferences) {
    const auto j = ros2_type_description_json("geometry_msgs/msg/PoseStamped");
    ASSERT_TRUE(j.ok()) << j.error();
    EXPECT_EQ(j->rfind("{\"type_description\": {\"type_name\": \"geometry_msgs/msg/PoseStamped\", "
                       "\"fields\": [{\"name\": \"header\", \"type\": {\"type_id\": 1, "
                       "\"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": "
                       "\"std_msgs/msg/Header\"}}, {\"name\": \"pose\", \"type\": {\"type_id\": 1, "
                       "\"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": "
                       "\"geometry_msgs/msg/Pose\"}}]}, \"referenced_type_descriptions\": [",
                       0),
              0U)
        << *j;
    for (const char* ref :
         {"builtin_interfaces/msg/Time", "geometry_msgs/msg/Point", "geometry_msgs/msg/Pose",
          "geometry_msgs/msg/Quaternion", "std_msgs/msg/Header"}) {
        EXPECT_NE(j->find(std::string("{\"type_name\": \"") + ref + "\""), std::string::npos)
            << ref;
    }
    EXPECT_EQ(j->find("Covariance"), std::string::npos);
    const auto h = ros2_type_hash("geometry_msgs/msg/PoseStamped");
    const auto hc = ros2_type_hash("geometry_msgs/msg/PoseWithCovarianceStamped");
    ASSERT_TRUE(h.ok() && hc.ok());
    EXPECT_EQ(h->rfind("RIHS01_", 0), 0U);
    EXPECT_NE(*h, *hc);
}

TEST(Ros2TypeHash, EveryTypePlumbPutsOnDdsHasAHash) {
    for (const char* dds :
         {"sensor_msgs::msg::dds_::PointCloud2_", "sensor_msgs::msg::dds_::Imu_",
          "livox_ros_driver2::msg::dds_::CustomMsg_", "nav_msgs::msg::dds_::Odometry_",
          "tf2_msgs::msg::dds_::TFMessage_", "plumb_msgs::msg::dds_::Health_",
          "geometry_msgs::msg::dds_::PoseStamped_"}) {
        const std::string ros = ros2_type_from_dds(dds);
        ASSERT_FALSE(ros.empty()) << dds;
        const auto h = ros2_type_hash(ros);
        ASSERT_TRUE(h.ok()) << h.error();
        EXPECT_EQ(h->size(), 7U + 64U);
    }
    EXPECT_EQ(ros2_type_from_dds("sensor_msgs::msg::dds_::Imu_"), "sensor_msgs/msg/Imu");
    EXPECT_EQ(ros2_type_from_dds("Imu"), "");
    EXPECT_EQ(ros2_type_from_dds("a::msg::dds_::B::C_"), "");
    EXPECT_FALSE(ros2_type_hash("sensor_msgs/msg/Unknown").ok());
}

}  // namespace
}  // namespace plumb::io
