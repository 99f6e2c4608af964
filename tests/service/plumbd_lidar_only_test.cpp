// plumbd with only a LiDAR topic (layout lidar_only, common.imu_topic ""): the demo's simulator
// publishes its VLP-16 clouds over DDS (no IMU), the daemon opens no IMU reader, estimates and
// publishes odometry, and Health stays clear of IMU loss, in the test's private network
// namespace.
#include <gtest/gtest.h>

#include <mutex>
#include <regex>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "service/plumbd_process.hpp"

namespace {

using plumb::test::PlumbdProcess;
using plumb::test::ScratchDir;

TEST(PlumbdLidarOnly, RunsWithOnlyALidarTopic) {
    if (access(plumb::test::plumbd_exe().c_str(), X_OK) != 0) GTEST_SKIP() << "plumbd not built";
    ScratchDir dir("plumbd_lidar_only");
    const std::string cfg_path = plumb::test::write_sim_config(
        dir / "plumbd.yaml", "",
        "common:\n    imu_topic: \"\"\nestimator:\n    layout: lidar_only\n");
    auto config = plumb::io::load_config(cfg_path);
    ASSERT_TRUE(config.ok()) << config.error();
    const plumb::io::DdsTopics topics = plumb::io::resolve_dds_topics(*config);
    EXPECT_EQ(topics.imu, "");

    auto participant = plumb::io::DdsParticipant::create(config->dds);
    ASSERT_TRUE(participant.ok()) << participant.error();
    std::mutex m;
    std::vector<plumb::io::HealthSample> health;
    int poses = 0;
    auto odom = plumb::io::DdsReader<plumb::io::OdometryMsg>::create(
        *participant, topics.odom, plumb::io::dds_odom_qos(config->dds),
        [&](const plumb::io::OdometryMsg&) {
            std::lock_guard<std::mutex> lock(m);
            ++poses;
        });
    auto health_reader = plumb::io::DdsReader<plumb::io::HealthSample>::create(
        *participant, topics.health, plumb::io::dds_health_qos(config->dds),
        [&](const plumb::io::HealthSample& h) {
            std::lock_guard<std::mutex> lock(m);
            health.push_back(h);
        });
    ASSERT_TRUE(odom.ok() && health_reader.ok());

    PlumbdProcess plumbd({"--demo", "--config", cfg_path, "--duration-s", "6"}, dir / "plumbd.log");
    ASSERT_TRUE(plumbd.started());
    ASSERT_EQ(plumbd.wait(60.0), 0) << plumbd.log();
    const std::string log = plumbd.log();
    EXPECT_NE(log.find("no IMU (lidar_only)"), std::string::npos) << log;
    std::smatch sm;
    ASSERT_TRUE(std::regex_search(log, sm, std::regex(R"(\((\d+) corrected\))"))) << log;
    EXPECT_GE(std::stoi(sm[1]), 40) << log;

    std::lock_guard<std::mutex> lock(m);
    EXPECT_GE(poses, 40);
    ASSERT_FALSE(health.empty());
    for (const plumb::io::HealthSample& h : health) {
        EXPECT_EQ(h.layout, "lidar_only");
        EXPECT_EQ(h.dim, 12U);
        EXPECT_EQ(h.imu_received, 0U);
        EXPECT_NE(h.level, plumb::io::HealthLevel::kError) << h.message;
        EXPECT_EQ(h.message.find("IMU"), std::string::npos) << h.message;
    }
}

}  // namespace
