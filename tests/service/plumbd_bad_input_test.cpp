// Bad samples over DDS into a running plumbd (field mode, private network namespace): while
// `plumb play` feeds a good simulated drive, the test's own raw writers send malformed clouds and
// IMU samples on the same topics. Each is counted in Health under the field named below and
// logged by reason; poses keep coming for the good scans that follow.
//   wrong point_step, missing time field, wrong field type, data shorter than the points,
//   more points than service.max_scan_points                      -> Health.scans_rejected
//   NaN points (the cloud is then empty, also a rejected scan)     -> Health.points_nonfinite
//   IMU stamp duplicated or going back, non-finite IMU values      -> Health.imu_rejected
// IMU in g units is not a per-sample fault: the initialiser detects the unit of the stream once
// (estimator.init), so it is not injected here.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "service/plumbd_process.hpp"

namespace {

using plumb::io::HealthSample;
using plumb::io::ImuMsg;
using plumb::io::PointCloud2Msg;
using plumb::test::PlumbdProcess;
using plumb::test::ScratchDir;
using Clock = std::chrono::steady_clock;

template <class Pred>
bool wait_until(Pred pred, double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!pred()) {
        if (Clock::now() > deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
}

// The last good IMU sample again three times (duplicate stamps), one 1 s back, one NaN: 5 bad.
std::vector<ImuMsg> bad_imu(const ImuMsg& imu) {
    std::vector<ImuMsg> out(3, imu);
    ImuMsg back = imu;
    back.header.stamp_ns -= 1000000000;
    out.push_back(back);
    ImuMsg nan_imu = imu;
    nan_imu.header.stamp_ns += 100000;
    nan_imu.linear_acceleration_mps2.x() = std::nan("");
    out.push_back(nan_imu);
    return out;
}

// Copies of a good sweep (x y z intensity ring time) with one thing wrong each: 6 bad clouds,
// the last one with every point non-finite.
std::vector<PointCloud2Msg> bad_clouds(const PointCloud2Msg& tmpl, std::uint32_t max_points) {
    PointCloud2Msg short_step = tmpl;
    short_step.point_step = 12;  // intensity at offset 12 and the rest no longer fit
    PointCloud2Msg no_time = tmpl;
    no_time.fields.pop_back();
    PointCloud2Msg int_x = tmpl;
    int_x.fields[0].datatype = 1;  // INT8
    PointCloud2Msg short_data = tmpl;
    short_data.data.resize(short_data.data.size() / 2);
    PointCloud2Msg oversized = tmpl;
    oversized.width = max_points + 1000;
    oversized.row_step = oversized.width * oversized.point_step;
    oversized.data.resize(static_cast<std::size_t>(oversized.row_step));
    PointCloud2Msg all_nan = tmpl;
    const float nan_f = std::nanf("");
    for (std::uint32_t i = 0; i < all_nan.width; ++i) {
        std::memcpy(all_nan.data.data() + static_cast<std::size_t>(i) * all_nan.point_step +
                        all_nan.fields[0].offset,
                    &nan_f, sizeof(nan_f));
    }
    return {short_step, no_time, int_x, short_data, oversized, all_nan};
}

TEST(PlumbdBadInput, EachBadSampleIsCountedInHealthAndPosesContinue) {
    if (access(plumb::test::plumbd_exe().c_str(), X_OK) != 0 ||
        access(plumb::test::plumb_exe().c_str(), X_OK) != 0) {
        GTEST_SKIP() << "plumbd and plumb not built";
    }
    ScratchDir dir("plumbd_bad_input");
    const std::string bag = dir / "drive.bag";
    ASSERT_EQ(
        plumb::test::run_shell(plumb::test::plumb_exe() + " sim --duration-s 9 --seed 5 --out " +
                               bag + " > " + dir / "sim.log"),
        0);
    constexpr std::uint32_t kMaxPoints = 30000;  // a VLP-16 sweep has at most 16 x 1800 returns
    const std::string cfg_path = plumb::test::write_sim_config(
        dir / "plumbd.yaml", "",
        "    max_scan_points: " + std::to_string(kMaxPoints) + "\n    log_repeat_period_s: 0\n");
    auto config = plumb::io::load_config(cfg_path);
    ASSERT_TRUE(config.ok()) << config.error();
    const plumb::io::DdsTopics topics = plumb::io::resolve_dds_topics(*config);

    auto participant = plumb::io::DdsParticipant::create(config->dds);
    ASSERT_TRUE(participant.ok()) << participant.error();
    std::mutex m;
    PointCloud2Msg good_cloud;
    ImuMsg last_imu;
    bool have_cloud = false;
    bool have_imu = false;
    std::vector<std::int64_t> pose_stamps;
    std::vector<HealthSample> health;
    auto lidar_tap = plumb::io::DdsReader<PointCloud2Msg>::create(
        *participant, topics.lidar, plumb::io::dds_cloud_qos(config->dds),
        [&](const PointCloud2Msg& c) {
            std::lock_guard<std::mutex> lock(m);
            good_cloud = c;
            have_cloud = true;
        });
    auto imu_tap = plumb::io::DdsReader<ImuMsg>::create(
        *participant, topics.imu, plumb::io::dds_imu_qos(config->dds), [&](const ImuMsg& s) {
            std::lock_guard<std::mutex> lock(m);
            last_imu = s;
            have_imu = true;
        });
    auto odom = plumb::io::DdsReader<plumb::io::OdometryMsg>::create(
        *participant, topics.odom, plumb::io::dds_odom_qos(config->dds),
        [&](const plumb::io::OdometryMsg& o) {
            std::lock_guard<std::mutex> lock(m);
            pose_stamps.push_back(o.header.stamp_ns);
        });
    auto health_reader = plumb::io::DdsReader<HealthSample>::create(
        *participant, topics.health, plumb::io::dds_health_qos(config->dds),
        [&](const HealthSample& h) {
            std::lock_guard<std::mutex> lock(m);
            health.push_back(h);
        });
    auto cloud_w = plumb::io::DdsWriter<PointCloud2Msg>::create(
        *participant, topics.lidar, plumb::io::dds_cloud_qos(config->dds));
    auto imu_w = plumb::io::DdsWriter<ImuMsg>::create(*participant, topics.imu,
                                                      plumb::io::dds_imu_qos(config->dds));
    ASSERT_TRUE(lidar_tap.ok() && imu_tap.ok() && odom.ok() && health_reader.ok());
    ASSERT_TRUE(cloud_w.ok() && imu_w.ok());

    PlumbdProcess plumbd({"--config", cfg_path}, dir / "plumbd.log");
    ASSERT_TRUE(plumbd.started());
    // play waits for two readers per topic: plumbd's and this test's tap.
    std::atomic<int> play_rc{-1};
    std::thread play([&] {
        play_rc = plumb::test::run_shell(plumb::test::plumb_exe() + " play " + bag + " --config " +
                                         cfg_path + " --rate 1 --wait-readers 2 --wait-s 20 " +
                                         "--quiet > " + dir / "play.log" + " 2>&1");
    });
    // A failed ASSERT below returns early: join the player then, instead of std::terminate.
    struct JoinAtExit {
        std::thread& t;
        ~JoinAtExit() {
            if (t.joinable()) t.join();
        }
    } join_play{play};
    const bool running = wait_until(
        [&] {
            std::lock_guard<std::mutex> lock(m);
            return pose_stamps.size() >= 20 && have_cloud && have_imu && !health.empty();
        },
        30.0);
    if (!running) {
        play.join();
        FAIL() << "no poses from plumbd\n" << plumbd.log();
    }

    HealthSample before;
    std::size_t poses_before = 0;
    PointCloud2Msg tmpl;
    ImuMsg imu;
    {
        std::lock_guard<std::mutex> lock(m);
        before = health.back();
        poses_before = pose_stamps.size();
        tmpl = good_cloud;
        imu = last_imu;
    }
    for (const ImuMsg& bad : bad_imu(imu)) ASSERT_TRUE(imu_w->write(bad).ok());
    ASSERT_EQ(tmpl.fields.size(), 6U);  // x y z intensity ring time
    ASSERT_EQ(tmpl.fields.back().name, "time");
    for (const PointCloud2Msg& bad : bad_clouds(tmpl, kMaxPoints)) {
        ASSERT_TRUE(cloud_w->write(bad).ok());
    }
    // Returns once acknowledged; the bound only matters when plumbd stopped reading.
    ASSERT_TRUE(cloud_w->wait_for_acks(10.0));
    ASSERT_TRUE(imu_w->wait_for_acks(10.0));

    play.join();
    ASSERT_EQ(play_rc.load(), 0) << plumb::test::read_text(dir / "play.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ASSERT_EQ(plumbd.stop(SIGTERM, 5.0), 0) << plumbd.log();

    std::lock_guard<std::mutex> lock(m);
    const HealthSample& after = health.back();  // the final health, with the final counters
    EXPECT_EQ(after.imu_rejected - before.imu_rejected, 5U);
    EXPECT_EQ(after.scans_rejected - before.scans_rejected, 6U);
    EXPECT_EQ(after.points_nonfinite - before.points_nonfinite, tmpl.width);
    EXPECT_EQ(after.imu_dropped, 0U);
    EXPECT_EQ(after.scans_dropped, 0U);
    // Good scans after the bad ones were corrected: 9 s of drive, injected after 20 poses.
    EXPECT_GE(pose_stamps.size() - poses_before, 30U);
    EXPECT_EQ(after.level, plumb::io::HealthLevel::kOk) << after.message;

    const std::string log = plumbd.log();
    for (const char* reason : {"cloud_bad_point_step", "cloud_missing_time_field",
                               "cloud_bad_field_type", "cloud_bad_data_size", "cloud_over_capacity",
                               "cloud_empty", "imu_time_not_increasing", "imu_nonfinite"}) {
        EXPECT_NE(log.find(std::string("input: ") + reason + " +"), std::string::npos)
            << reason << " not logged\n"
            << log;
    }
    EXPECT_NE(log.find("input: cloud_nonfinite_points +" + std::to_string(tmpl.width)),
              std::string::npos)
        << log;
    // The per-point time layout is logged (once per change; the cloud without a time field
    // comes and goes between two polls, so it need not appear).
    EXPECT_NE(log.find("input: lidar rt/velodyne_points: per-point time: time (float32, s, offset "
                       "from the header stamp); scan stamp: auto"),
              std::string::npos)
        << log;
}

}  // namespace
