// The IMU-free layout closed loop on a simulated drive: a VLP-16 car through the urban scene
// (bag written by the simulator, IMU topic present but not read), replayed with lidar_only and,
// on the same bag, with the online layout for comparison. ATE against the simulator's ground
// truth must be finite and bounded; the per-scan core time of both is printed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "plumb/bench/replay.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "support/bench_files.hpp"
#include "support/bench_sim_bag.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

class LidarOnlySim : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        sim::SimSpec spec = sim::test::short_spec(sim::LidarKind::kVlp16, 20.0);
        spec.start = sim::StartKind::kDynamic;
        bag_ = test::simulated_bag("plumb_lidar_only_sim", "urban.bag", spec);
    }
    static void TearDownTestSuite() { test::remove_dir(bag_.dir); }

    static ReplaySummary replay(core::LayoutId layout, const std::string& name) {
        const std::string config_path = std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml";
        auto config = io::load_config(config_path);
        EXPECT_TRUE(config.ok()) << config.error();
        if (!config.ok()) return {};
        config->estimator.layout = layout;
        if (layout == core::LayoutId::kLidarOnly) config->common.imu_topic.clear();
        return test::replay_simulated(bag_, *config, config_path, name);
    }

    static test::SimulatedBag bag_;
};
test::SimulatedBag LidarOnlySim::bag_;

TEST_F(LidarOnlySim, BoundedAteWithoutImu) {
    const ReplaySummary lo = replay(core::LayoutId::kLidarOnly, "lidar_only");
    const ReplaySummary on = replay(core::LayoutId::kOnline, "online");
    std::printf(
        "20 s VLP-16 urban drive, path %.1f m:\n"
        "  lidar_only: scans %llu, corrected %llu, imu events %llu, ATE %.4f m, core ms p50 %.2f "
        "p99 %.2f\n"
        "  online:     scans %llu, corrected %llu, imu events %llu, ATE %.4f m, core ms p50 %.2f "
        "p99 %.2f\n",
        bag_.summary.path_length_m, static_cast<unsigned long long>(lo.scans_processed),
        static_cast<unsigned long long>(lo.corrected),
        static_cast<unsigned long long>(lo.imu_events), lo.ate_rmse_m, lo.core_ms_p50,
        lo.core_ms_p99, static_cast<unsigned long long>(on.scans_processed),
        static_cast<unsigned long long>(on.corrected),
        static_cast<unsigned long long>(on.imu_events), on.ate_rmse_m, on.core_ms_p50,
        on.core_ms_p99);
    EXPECT_EQ(lo.imu_events, 0U);
    EXPECT_EQ(lo.outcome, "ok");
    EXPECT_EQ(lo.resets, 0U);
    EXPECT_GE(lo.scans_processed, 190U);
    EXPECT_GE(lo.corrected + 1, lo.scans_processed);
    ASSERT_TRUE(lo.has_eval);
    EXPECT_TRUE(std::isfinite(lo.ate_rmse_m));
    EXPECT_LT(lo.ate_rmse_m, 0.5);
    EXPECT_FALSE(lo.arc_warning);
}

}  // namespace
}  // namespace plumb::bench
