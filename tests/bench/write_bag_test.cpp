// A simulated drive into a ROS1 bag: topics, ground truth beside it as TUM, identical bytes for
// the same seed, and the bag read back through the bag source with the rig's own config.
#include "plumb/bench/write_bag.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "plumb/io/bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "support/bench_files.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

using sim::kGroundTruthTopic;
using sim::lidar_rig;
using sim::LidarKind;
using sim::LidarRig;
using sim::MotionKind;
using sim::SceneKind;
using sim::SimSpec;
using sim::test::drain;
using sim::test::short_spec;
using test::slurp;

TEST(SimBag, WritesTopicsGroundTruthAndIdenticalBytes) {
    const std::string dir = std::string(PLUMB_BINARY_DIR) + "/sim_bag_test";
    std::remove((dir + "_a.bag").c_str());
    for (const LidarKind k : {LidarKind::kVlp16, LidarKind::kOs1_64, LidarKind::kAvia}) {
        SimSpec spec = short_spec(k, 0.5);
        spec.scene = SceneKind::kHall;
        spec.motion = MotionKind::kHandheld;
        const std::string a = dir + "_a.bag";
        const std::string b = dir + "_b.bag";
        const auto sa = simulate_to_bag(spec, a);
        ASSERT_TRUE(sa.ok()) << sa.error();
        const auto sb = simulate_to_bag(spec, b);
        ASSERT_TRUE(sb.ok()) << sb.error();
        EXPECT_EQ(slurp(a), slurp(b)) << "same seed, same bytes";
        EXPECT_EQ(slurp(ground_truth_path(a)), slurp(ground_truth_path(b)));

        auto reader = io::BagReader::open(a);
        ASSERT_TRUE(reader.ok()) << reader.error();
        const LidarRig& rig = lidar_rig(k);
        const auto lidar = reader->topic(rig.lidar_topic);
        const auto imu = reader->topic(rig.imu_topic);
        const auto gt = reader->topic(kGroundTruthTopic);
        ASSERT_TRUE(lidar && imu && gt);
        EXPECT_EQ(lidar->count, 5U);
        EXPECT_EQ(imu->count, 101U);
        EXPECT_EQ(gt->count, 101U);
        EXPECT_EQ(lidar->datatype,
                  k == LidarKind::kAvia ? io::kLivoxCustomType : io::kPointCloud2Type);
        EXPECT_EQ(imu->datatype, io::kImuType);
        EXPECT_EQ(gt->datatype, io::kPoseStampedType);

        std::ifstream tum(ground_truth_path(a));
        std::string line;
        ASSERT_TRUE(std::getline(tum, line));
        EXPECT_EQ(line.rfind("1700000000.000000000 ", 0), 0U) << line;
        int lines = 1;
        std::string last;
        while (std::getline(tum, line)) {
            ++lines;
            last = line;
        }
        EXPECT_EQ(lines, 101);
        EXPECT_EQ(last.rfind("1700000000.500000000 ", 0), 0U) << last;
    }
    EXPECT_EQ(ground_truth_path("/x/run.bag"), "/x/run.gt.tum");
}

// What `plumb replay X.bag --config config/<rig>.yaml` reads: the bag source with the rig's own
// config file gives back the simulator's events, with no rejection.
TEST(SimBag, ReadsBackThroughTheBagSourceWithTheRigsConfig) {
    for (const LidarKind k : {LidarKind::kVlp16, LidarKind::kOs1_64, LidarKind::kAvia}) {
        SimSpec spec = short_spec(k, 0.5);
        spec.scene = SceneKind::kHall;
        spec.motion = MotionKind::kHandheld;
        const std::string bag = std::string(PLUMB_BINARY_DIR) + "/sim_bag_source_test.bag";
        ASSERT_TRUE(simulate_to_bag(spec, bag).ok());
        const auto direct = drain(spec);
        const auto cfg =
            io::load_config(std::string(PLUMB_SOURCE_DIR) + "/" + lidar_rig(k).config_file);
        ASSERT_TRUE(cfg.ok()) << cfg.error();
        auto src = io::BagSource::open(bag, *cfg);
        ASSERT_TRUE(src.ok()) << src.error();
        std::vector<io::SourceEvent> scans;
        std::vector<io::SourceEvent> imu;
        io::SourceEvent ev;
        while ((*src)->next(&ev)) {
            if (ev.kind == io::EventKind::kScan) scans.push_back(ev);
            if (ev.kind == io::EventKind::kImu) imu.push_back(ev);
        }
        EXPECT_EQ((*src)->diagnostics().total(), 0U) << to_string(k);
        std::vector<const io::SourceEvent*> direct_scans;
        std::vector<const io::SourceEvent*> direct_imu;
        for (const auto& e : direct) {
            if (e.kind == io::EventKind::kScan) direct_scans.push_back(&e);
            if (e.kind == io::EventKind::kImu) direct_imu.push_back(&e);
        }
        ASSERT_EQ(scans.size(), direct_scans.size());
        ASSERT_EQ(imu.size(), direct_imu.size());
        for (std::size_t i = 0; i < imu.size(); ++i) {
            EXPECT_NEAR(imu[i].imu.stamp_s, direct_imu[i]->imu.stamp_s, 1e-6);
            EXPECT_LT((imu[i].imu.acc_mps2 - direct_imu[i]->imu.acc_mps2).norm(), 1e-12);
        }
        for (std::size_t i = 0; i < scans.size(); ++i) {
            const core::Scan& a = scans[i].scan;
            const core::Scan& b = direct_scans[i]->scan;
            EXPECT_NEAR(a.start_stamp_s, b.start_stamp_s, 1e-6);
            ASSERT_EQ(a.points.size(), b.points.size()) << to_string(k) << " scan " << i;
            for (std::size_t j = 0; j < a.points.size(); j += 97) {
                EXPECT_EQ(a.points[j].x_m, b.points[j].x_m);
                EXPECT_EQ(a.points[j].z_m, b.points[j].z_m);
                EXPECT_NEAR(a.points[j].time_s, b.points[j].time_s, 2e-8);
            }
        }
    }
}

}  // namespace
}  // namespace plumb::bench
