// One short simulated drive written as a ROS1 bag, a rosbag2 sqlite3 folder and an MCAP file:
// replays of the three give the same trajectory and per-scan rows, bit for bit, and the ground
// truth recorded on the topic scores them alike. (Same seed, same MCAP bytes: rosbag2_test.)
#include <gtest/gtest.h>

#include <string>

#include "plumb/bench/replay.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/rosbag2.hpp"
#include "support/bench_files.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

using test::slurp;

class Rosbag2ReplayTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() { dir_ = test::fresh_temp_dir("plumb_rosbag2_replay_test"); }
    static void TearDownTestSuite() { test::remove_dir(dir_); }

    // Replays `bag` scored against its /ground_truth topic; the summary, or a failure.
    static ReplaySummary replay(const std::string& bag, const std::string& out) {
        const std::string cfg_path = std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml";
        auto config = io::load_config(cfg_path);
        EXPECT_TRUE(config.ok()) << config.error();
        config->common.gt_topic = sim::kGroundTruthTopic;
        auto source = io::BagSource::open(bag, *config);
        EXPECT_TRUE(source.ok()) << source.error();
        if (!source) return {};
        ReplayOptions opt;
        opt.input_path = bag;
        opt.config_path = cfg_path;
        opt.out_dir = out;
        opt.progress = false;
        opt.timing = false;
        auto result = run_replay(**source, *config, opt);
        EXPECT_TRUE(result.ok()) << result.error();
        return result ? *result : ReplaySummary{};
    }

    static std::string dir_;
};
std::string Rosbag2ReplayTest::dir_;

TEST_F(Rosbag2ReplayTest, BagDb3AndMcapOfOneDriveReplayBitIdentically) {
    if (!io::rosbag2_cdr_available()) GTEST_SKIP() << "built without Cyclone DDS: no CDR codec";
    const sim::SimSpec spec = sim::test::hall_walk_spec(3.0, 5);
    const std::string bag = dir_ + "/drive.bag";
    const std::string db3 = dir_ + "/drive_db3";
    const std::string mcap = dir_ + "/drive.mcap";
    ASSERT_TRUE(simulate_to_bag(spec, bag).ok());
    auto s2 = simulate_to_bag(spec, db3, io::BagCompression::kNone, io::BagStorage::kSqlite3);
    ASSERT_TRUE(s2.ok()) << s2.error();
    auto s3 = simulate_to_bag(spec, mcap, io::BagCompression::kNone, io::BagStorage::kMcap);
    ASSERT_TRUE(s3.ok()) << s3.error();
    EXPECT_EQ(slurp(ground_truth_path(bag)), slurp(ground_truth_path(mcap)));

    const ReplaySummary r_bag = replay(bag, dir_ + "/run_bag");
    const ReplaySummary r_db3 = replay(db3, dir_ + "/run_db3");
    const ReplaySummary r_mcap = replay(mcap, dir_ + "/run_mcap");
    const std::string traj = slurp(dir_ + "/run_bag/trajectory.tum");
    ASSERT_GT(traj.size(), 100U);
    EXPECT_EQ(traj, slurp(dir_ + "/run_db3/trajectory.tum"));
    EXPECT_EQ(traj, slurp(dir_ + "/run_mcap/trajectory.tum"));
    const std::string scans = slurp(dir_ + "/run_bag/scans.csv");
    EXPECT_EQ(scans, slurp(dir_ + "/run_db3/scans.csv"));
    EXPECT_EQ(scans, slurp(dir_ + "/run_mcap/scans.csv"));
    // Ground truth is PoseStamped in all three storages, and scores the same from the topic.
    for (const std::string& p : {bag, db3, mcap}) {
        auto r = io::BagReader::open(p);
        ASSERT_TRUE(r.ok()) << r.error();
        const auto gt = r->topic(sim::kGroundTruthTopic);
        ASSERT_TRUE(gt) << p;
        EXPECT_EQ(gt->datatype, io::kPoseStampedType) << p;
        EXPECT_EQ(gt->type,
                  p == bag ? "geometry_msgs/PoseStamped" : "geometry_msgs/msg/PoseStamped");
    }
    ASSERT_TRUE(r_bag.has_eval);
    ASSERT_TRUE(r_mcap.has_eval);
    ASSERT_TRUE(r_db3.has_eval);
    EXPECT_EQ(r_bag.ate_rmse_m, r_mcap.ate_rmse_m);
    EXPECT_EQ(r_bag.ate_rmse_m, r_db3.ate_rmse_m);
    EXPECT_EQ(r_bag.rmse_z_m, r_mcap.rmse_z_m);
}

}  // namespace
}  // namespace plumb::bench
