// `plumb bag info` on recordings no one here wrote: the MCAP and sqlite3 fixtures of
// ../shared/testdata/ros2 and a ROS1 bag, as text and as JSON (the keys issue 14 names).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <map>
#include <string>

#include "plumb/bench/json.hpp"
#include "support/bench_cli.hpp"

namespace plumb::bench {
namespace {

using test::run_plumb;

const std::string kData = PLUMB_SHARED_TESTDATA;

bool exists(const std::string& p) {
    struct stat st {};
    return ::stat(p.c_str(), &st) == 0;
}

// Topic name -> (type, count) from the JSON's topics list.
std::map<std::string, std::pair<std::string, double>> topics_of(const JsonValue& root) {
    std::map<std::string, std::pair<std::string, double>> out;
    const JsonValue* topics = root.find("topics");
    if (topics == nullptr || !topics->is_array()) return out;
    for (const auto& t : topics->array) {
        const JsonValue* name = t.find("name");
        const JsonValue* type = t.find("type");
        const JsonValue* count = t.find("count");
        if (name && type && count) out[name->string] = {type->string, count->number};
    }
    return out;
}

TEST(BagInfo, McapFixtureCountsAndTimesAsJson) {
    const std::string mcap = kData + "/ros2/nav2_turtlebot.mcap";
    if (!exists(mcap)) GTEST_SKIP() << mcap << " not found (../shared/testdata is absent)";
    const auto run = run_plumb({"bag", "info", mcap, "--json"});
    ASSERT_EQ(run.rc, 0) << run.err;
    auto json = parse_json(run.out);
    ASSERT_TRUE(json.ok()) << json.error() << "\n" << run.out;
    EXPECT_EQ(json->find("storage")->string, "mcap");
    EXPECT_EQ(json->find("message_count")->number, 8197.0);
    EXPECT_NEAR(json->find("duration_s")->number, 97.355296, 1e-6);
    // Nanosecond stamps exceed a double's 53 bits: compared as written.
    EXPECT_NE(run.out.find("\"start_ns\": 1778234353382747000"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("\"end_ns\": 1778234450738043000"), std::string::npos) << run.out;
    const auto topics = topics_of(*json);
    ASSERT_EQ(topics.size(), 4U);
    EXPECT_EQ(topics.at("/odom"), std::make_pair(std::string("nav_msgs/msg/Odometry"), 2639.0));
    EXPECT_EQ(topics.at("/tf").second, 5422.0);
    EXPECT_EQ(topics.at("/tf_static").second, 1.0);
    EXPECT_EQ(topics.at("/amcl_pose"),
              std::make_pair(std::string("geometry_msgs/msg/PoseWithCovarianceStamped"), 135.0));
}

TEST(BagInfo, SqliteFolderAndRos1BagAsText) {
    const std::string dir = kData + "/ros2/tf_example";
    const std::string bag = kData + "/real/luminar/luminar_5scans.bag";
    if (!exists(dir) || !exists(bag)) GTEST_SKIP() << "../shared/testdata is absent";
    const auto r2 = run_plumb({"bag", "info", dir});
    ASSERT_EQ(r2.rc, 0) << r2.err;
    EXPECT_NE(r2.out.find("storage:    sqlite3"), std::string::npos) << r2.out;
    EXPECT_NE(r2.out.find("messages:   518"), std::string::npos) << r2.out;
    EXPECT_NE(r2.out.find("start:      1714741164.111822142 s"), std::string::npos) << r2.out;
    EXPECT_NE(r2.out.find("517 msgs"), std::string::npos) << r2.out;
    const auto r1 = run_plumb({"bag", "info", bag, "--json"});
    ASSERT_EQ(r1.rc, 0) << r1.err;
    auto json = parse_json(r1.out);
    ASSERT_TRUE(json.ok()) << json.error();
    EXPECT_EQ(json->find("storage")->string, "ros1");
    EXPECT_EQ(topics_of(*json).at("/luminar_pointcloud"),
              std::make_pair(std::string("sensor_msgs/PointCloud2"), 5.0));
    const auto missing = run_plumb({"bag", "info", "/tmp/definitely-not-here.mcap"});
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.err.find("missing"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace plumb::bench
