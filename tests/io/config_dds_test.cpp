// The `dds` section: defaults, every key applied, range/type errors with file:line, the cross
// rules (topics distinct after resolving the inputs, names without spaces, frames distinct, the
// XML file readable) and the dump round trip.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/dds_types.hpp"
#include "support/io_config_errors.hpp"

namespace plumb::io {
namespace {

const test::ConfigErrorCheck expect_error("dds.yaml");

const std::string kXml = std::string(PLUMB_SOURCE_DIR) + "/config/cyclonedds-loopback.xml";

TEST(ConfigDds, DefaultsWhenTheSectionIsAbsent) {
    const auto c = parse_config("common:\n  lid_topic: /points\n", "dds.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    const DdsConfig& d = c->dds;
    EXPECT_EQ(d.domain_id, 0);
    EXPECT_TRUE(d.config_xml.empty());
    EXPECT_TRUE(d.lidar_topic.empty());
    EXPECT_EQ(d.odom_topic, "rt/plumb/odom");
    EXPECT_EQ(d.health_topic, "rt/plumb/health");
    EXPECT_EQ(d.tf_topic, "rt/tf");
    EXPECT_EQ(d.world_frame, "odom");
    EXPECT_EQ(d.body_frame, "imu_link");
    EXPECT_TRUE(d.input_best_effort);  // matches ROS 2 sensor-data drivers
    EXPECT_EQ(d.imu_depth, 1000U);
    EXPECT_EQ(d.cloud_depth, 4U);
    EXPECT_EQ(d.health_depth, 1U);
    EXPECT_TRUE(d.publish_odom && d.publish_health && d.publish_tf);
    EXPECT_EQ(d.lease_duration_s, 3.0);
    EXPECT_TRUE(d.ros2_graph);
    EXPECT_EQ(d.node_name, "plumbd");
    EXPECT_EQ(d.node_namespace, "/");
    // The inputs follow common's topics under ROS 2's rt/ prefix.
    EXPECT_EQ(resolve_dds_topics(*c).lidar, "rt/points");
    EXPECT_EQ(resolve_dds_topics(*c).imu, "rt/imu/data");
}

TEST(ConfigDds, EveryKeyIsApplied) {
    const std::string yaml =
        "dds:\n"
        "  domain_id: 42\n"
        "  config_xml: " +
        kXml +
        "\n"
        "  lidar_topic: rt/points_raw\n"
        "  imu_topic: rt/imu_raw\n"
        "  odom_topic: rt/vehicle/odom\n"
        "  health_topic: rt/vehicle/health\n"
        "  tf_topic: rt/tf_vehicle\n"
        "  cloud_topic: rt/vehicle/cloud\n"
        "  world_frame: map\n"
        "  body_frame: base_imu\n"
        "  input_best_effort: false\n"
        "  imu_depth: 4000\n"
        "  cloud_depth: 2\n"
        "  odom_depth: 50\n"
        "  tf_depth: 20\n"
        "  health_depth: 3\n"
        "  publish_odom: false\n"
        "  publish_health: false\n"
        "  publish_tf: false\n";
    const auto c = parse_config(yaml, "dds.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    const DdsConfig& d = c->dds;
    EXPECT_EQ(d.domain_id, 42);
    EXPECT_EQ(d.config_xml, kXml);
    EXPECT_EQ(d.lidar_topic, "rt/points_raw");
    EXPECT_EQ(d.imu_topic, "rt/imu_raw");
    EXPECT_EQ(d.odom_topic, "rt/vehicle/odom");
    EXPECT_EQ(d.health_topic, "rt/vehicle/health");
    EXPECT_EQ(d.tf_topic, "rt/tf_vehicle");
    EXPECT_EQ(d.cloud_topic, "rt/vehicle/cloud");
    EXPECT_EQ(d.world_frame, "map");
    EXPECT_EQ(d.body_frame, "base_imu");
    EXPECT_FALSE(d.input_best_effort);
    EXPECT_EQ(d.imu_depth, 4000U);
    EXPECT_EQ(d.cloud_depth, 2U);
    EXPECT_EQ(d.odom_depth, 50U);
    EXPECT_EQ(d.tf_depth, 20U);
    EXPECT_EQ(d.health_depth, 3U);
    EXPECT_FALSE(d.publish_odom);
    EXPECT_FALSE(d.publish_health);
    EXPECT_FALSE(d.publish_tf);
    EXPECT_EQ(resolve_dds_topics(*c).lidar, "rt/points_raw");

    // The dump reads back to the same section.
    const PlumbConfig back = test::expect_dump_round_trip(*c);
    EXPECT_EQ(back.dds.domain_id, 42);
    EXPECT_EQ(back.dds.body_frame, "base_imu");
    EXPECT_EQ(back.dds.imu_depth, 4000U);
}

TEST(ConfigDds, RangeAndTypeErrorsNameKeyAndLine) {
    expect_error("dds:\n  domain_id: 233\n", "dds.domain_id", 2, "[0, 232]");
    expect_error("dds:\n  domain_id: -1\n", "dds.domain_id", 2, "[0, 232]");
    expect_error("dds:\n  imu_depth: 0\n", "dds.imu_depth", 2, "[1, 100000]");
    expect_error("dds:\n  cloud_depth: 101\n", "dds.cloud_depth", 2, "[1, 100]");
    expect_error("dds:\n  publish_tf: maybe\n", "dds.publish_tf", 2, "true or false");
    expect_error("dds:\n  odom_topic: [a, b]\n", "dds.odom_topic", 2, "a string");
    expect_error("dds:\n  domain_id: 1\n  domian: 2\n", "dds.domian", 3, "domain_id");
}

TEST(ConfigDds, GraphAndLeaseKeys) {
    const auto c = parse_config(
        "dds:\n  lease_duration_s: 1.5\n  ros2_graph: false\n  node_name: lio_1\n"
        "  node_namespace: /robot/front\n",
        "dds.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->dds.lease_duration_s, 1.5);
    EXPECT_FALSE(c->dds.ros2_graph);
    EXPECT_EQ(c->dds.node_name, "lio_1");
    EXPECT_EQ(c->dds.node_namespace, "/robot/front");
    expect_error("dds:\n  lease_duration_s: 0.1\n", "dds.lease_duration_s", 2, "[0.5, 3600]");
    expect_error("dds:\n  node_name: 1st\n", "dds.node_name", 2, "ROS 2 node name");
    expect_error("dds:\n  node_name: a-b\n", "dds.node_name", 2, "ROS 2 node name");
    expect_error("dds:\n  node_namespace: robot\n", "dds.node_namespace", 2, "ROS 2 namespace");
    expect_error("dds:\n  node_namespace: /robot/\n", "dds.node_namespace", 2, "ROS 2 namespace");
    expect_error("dds:\n  node_namespace: /a//b\n", "dds.node_namespace", 2, "ROS 2 namespace");
}

TEST(ConfigDds, CrossRulesBlameTheRightKey) {
    expect_error("dds:\n  odom_topic: \"\"\n", "dds.odom_topic", 2, "must not be empty");
    expect_error("dds:\n  tf_topic: \"rt/t f\"\n", "dds.tf_topic", 2, "without spaces");
    expect_error("dds:\n  world_frame: imu_link\n", "dds.world_frame", 2, "frames must differ");
    // Two outputs on one topic: the key written last is blamed.
    expect_error("dds:\n  health_topic: rt/x\n  odom_topic: rt/x\n", "dds.odom_topic", 3,
                 "are both \"rt/x\"");
    // An input left empty resolves from common before comparing.
    expect_error("common:\n  imu_topic: /plumb/odom\n", "dds.imu_topic", -1,
                 "dds.imu_topic and dds.odom_topic are both \"rt/plumb/odom\"");
    expect_error("dds:\n  config_xml: /nonexistent/cyclone.xml\n", "dds.config_xml", 2,
                 "cannot read Cyclone DDS XML file /nonexistent/cyclone.xml");
}

TEST(ConfigDds, ShippedLoopbackXmlIsAcceptedAndInputTopicsMayBeEmpty) {
    const auto c =
        parse_config("dds:\n  config_xml: " + kXml + "\n  lidar_topic: \"\"\n", "dds.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(resolve_dds_topics(*c).lidar, "rt/velodyne_points");
}

TEST(ConfigDds, KeyListingHasTheSection) {
    int n = 0;
    for (const ConfigKeyInfo& k : config_keys()) {
        if (k.path.rfind("dds.", 0) != 0) continue;
        ++n;
        EXPECT_FALSE(k.note.empty()) << k.path;
        if (k.path == "dds.domain_id") {
            EXPECT_EQ(k.expected, "an integer in [0, 232]");
        }
        if (k.path == "dds.security.enclave") {
            EXPECT_NE(k.note.find("SROS2 enclave"), std::string::npos) << k.note;
        }
    }
    EXPECT_EQ(
        n, 24);  // 19 + security.enclave, lease_duration_s, ros2_graph, node_name, node_namespace
}

}  // namespace
}  // namespace plumb::io
