// A sensor that stops and comes back, with plumbd running all along (field mode, private
// network namespace): `plumb play --mute-lidar` (or --mute-imu) leaves a 3 s hole in one stream
// of a simulated drive. During the hole Health keeps going out (heartbeat records, no pose) with
// the correction gap growing and level WARN; after it poses resume and Health is OK again.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "service/plumbd_process.hpp"

namespace {

using plumb::io::HealthSample;
using plumb::test::PlumbdProcess;
using plumb::test::ScratchDir;

constexpr double kMuteStartS = 5.0;  // into the bag
constexpr double kMuteS = 3.0;
constexpr double kBagS = 13.0;

struct OutageRun {
    std::vector<std::int64_t> pose_stamps;
    std::vector<HealthSample> health;
    std::string log;
    int play_rc = -1;
    int plumbd_rc = -1;
};

OutageRun run_with_outage(const std::string& name, const std::string& mute_flag) {
    OutageRun run;
    ScratchDir dir(name);
    const std::string bag = dir / "drive.bag";
    EXPECT_EQ(plumb::test::run_shell(plumb::test::plumb_exe() + " sim --duration-s " +
                                     std::to_string(kBagS) + " --seed 7 --out " + bag + " > " +
                                     dir / "sim.log"),
              0);
    const std::string cfg_path = plumb::test::write_sim_config(dir / "plumbd.yaml", "", "");
    auto config = plumb::io::load_config(cfg_path);
    EXPECT_TRUE(config.ok()) << config.error();
    if (!config.ok()) return run;
    const plumb::io::DdsTopics topics = plumb::io::resolve_dds_topics(*config);
    auto participant = plumb::io::DdsParticipant::create(config->dds);
    EXPECT_TRUE(participant.ok());
    if (!participant.ok()) return run;
    std::mutex m;
    auto odom = plumb::io::DdsReader<plumb::io::OdometryMsg>::create(
        *participant, topics.odom, plumb::io::dds_odom_qos(config->dds),
        [&](const plumb::io::OdometryMsg& o) {
            std::lock_guard<std::mutex> lock(m);
            run.pose_stamps.push_back(o.header.stamp_ns);
        });
    auto health = plumb::io::DdsReader<HealthSample>::create(
        *participant, topics.health, plumb::io::dds_health_qos(config->dds),
        [&](const HealthSample& h) {
            std::lock_guard<std::mutex> lock(m);
            run.health.push_back(h);
        });
    EXPECT_TRUE(odom.ok() && health.ok());

    PlumbdProcess plumbd({"--config", cfg_path}, dir / "plumbd.log");
    char window[64];
    std::snprintf(window, sizeof(window), "%g,%g", kMuteStartS, kMuteS);
    run.play_rc =
        plumb::test::run_shell(plumb::test::plumb_exe() + " play " + bag + " --config " + cfg_path +
                               " --rate 1 --wait-readers 1 --wait-s 20 " + mute_flag + " " +
                               window + " > " + dir / "play.log" + " 2>&1");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    run.plumbd_rc = plumbd.stop(SIGTERM, 5.0);
    run.log = plumbd.log();
    std::lock_guard<std::mutex> lock(m);
    return run;
}

// The heartbeats sent during the hole: gap growing, WARN.
void expect_outage_in_health(const OutageRun& run) {
    std::vector<const HealthSample*> beats;
    for (const HealthSample& h : run.health) {
        if (h.heartbeat) beats.push_back(&h);
    }
    // health_period_s 0.5 over a 3 s hole: five or six, one per 0.5 s of sensor time.
    ASSERT_GE(beats.size(), 4U) << run.log;
    for (std::size_t i = 1; i < beats.size(); ++i) {
        EXPECT_GT(beats[i]->correction_gap_s, beats[i - 1]->correction_gap_s);
    }
    EXPECT_GT(beats.back()->correction_gap_s, kMuteS - 1.0);
    EXPECT_LT(beats.back()->correction_gap_s, kMuteS + 1.0);
    EXPECT_EQ(beats.back()->level, plumb::io::HealthLevel::kWarn) << beats.back()->message;
    EXPECT_NE(beats.back()->message.find("no correction for"), std::string::npos);
}

// Poses before and after the hole, none inside it, and Health OK at the end.
void expect_recovered(const OutageRun& run, bool poses_inside_hole_allowed) {
    ASSERT_EQ(run.play_rc, 0);
    ASSERT_EQ(run.plumbd_rc, 0) << run.log;
    ASSERT_GE(run.pose_stamps.size(), 60U) << run.log;
    std::int64_t widest_ns = 0;
    std::size_t after_hole = 0;
    const std::int64_t hole_end_ns =
        run.pose_stamps.front() + static_cast<std::int64_t>((kMuteStartS + kMuteS - 1.5) * 1e9);
    for (std::size_t i = 1; i < run.pose_stamps.size(); ++i) {
        widest_ns = std::max(widest_ns, run.pose_stamps[i] - run.pose_stamps[i - 1]);
        if (run.pose_stamps[i] > hole_end_ns) ++after_hole;
    }
    if (!poses_inside_hole_allowed) {
        EXPECT_GT(1e-9 * static_cast<double>(widest_ns), kMuteS - 0.3);
    }
    // 13 s bag, hole ends 8 s in: about 45 scans after it.
    EXPECT_GE(after_hole, 30U);
    const HealthSample& last = run.health.back();
    EXPECT_FALSE(last.heartbeat);
    EXPECT_EQ(last.level, plumb::io::HealthLevel::kOk) << last.message;
    EXPECT_LT(last.correction_gap_s, 0.5);
    EXPECT_GE(last.correction_gap_longest_s, kMuteS - 0.5);
}

bool binaries_built() {
    return access(plumb::test::plumbd_exe().c_str(), X_OK) == 0 &&
           access(plumb::test::plumb_exe().c_str(), X_OK) == 0;
}

TEST(PlumbdOutage, LidarStopsAndComesBack) {
    if (!binaries_built()) GTEST_SKIP() << "plumbd and plumb not built";
    const OutageRun run = run_with_outage("plumbd_lidar_outage", "--mute-lidar");
    expect_outage_in_health(run);
    expect_recovered(run, false);
}

TEST(PlumbdOutage, ImuStopsAndComesBack) {
    if (!binaries_built()) GTEST_SKIP() << "plumbd and plumb not built";
    const OutageRun run = run_with_outage("plumbd_imu_outage", "--mute-imu");
    expect_outage_in_health(run);
    expect_recovered(run, true);
}

}  // namespace
