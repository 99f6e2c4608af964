// The keyframe smoother behind the driver (estimator.kind: smoother): replay of a short
// simulated VLP-16 drive (2 s at rest, then 8 s driving through the urban scene) for each of
// the four smoother layouts, beside the filter on the same bag. No reset, every scan after the
// map's first one corrected, ATE against the simulator's truth bounded, and the same outputs as
// the filter's run (trajectory.tum, scans.csv, manifest.json with the health block) plus the
// smoother's own counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "plumb/bench/json.hpp"
#include "plumb/bench/replay.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/any_estimator.hpp"
#include "support/bench_files.hpp"
#include "support/bench_sim_bag.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

// The limits leave margin for the solver's time limit binding on a loaded machine (it did here:
// a keyframe solve p99 of 116 ms at load 8 on 2 cores), which changes the solution slightly.
// Measured: ATE 0.018 (fix_g, online), 0.026 (fix_ba), 0.028 m (fix_g_ba); RMSE_z 0.011, 0.020,
// 0.023 m; the filter's fix_g 0.017 / 0.006 m.
constexpr double kAteLimitM = 0.08;
constexpr double kRmseZLimitM = 0.06;

int count_lines(const std::string& text, bool skip_comments) {
    std::stringstream ss(text);
    std::string line;
    int n = 0;
    while (std::getline(ss, line)) {
        if (skip_comments && !line.empty() && line[0] == '#') continue;
        ++n;
    }
    return n;
}

std::string first_line(const std::string& text) { return text.substr(0, text.find('\n')); }

// The member at a dotted path ("health.corrections.accepted"), or nullptr.
const JsonValue* at(const JsonValue& root, const std::string& path) {
    const JsonValue* v = &root;
    std::size_t from = 0;
    while (v != nullptr && from <= path.size()) {
        const std::size_t dot = std::min(path.find('.', from), path.size());
        v = v->find(std::string_view(path).substr(from, dot - from));
        from = dot + 1;
    }
    return v;
}

class SmootherReplay : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!service::smoother_built()) GTEST_SKIP() << "this build has no smoother (no Ceres)";
    }
    static void SetUpTestSuite() {
        sim::SimSpec spec = sim::test::short_spec(sim::LidarKind::kVlp16, 10.0);
        spec.start = sim::StartKind::kStatic;  // the initialiser's static window
        bag_ = test::simulated_bag("plumb_smoother_replay", "urban.bag", spec);
    }
    static void TearDownTestSuite() { test::remove_dir(bag_.dir); }

    static ReplaySummary replay(const std::string& kind, const std::string& layout,
                                const std::string& name) {
        const std::string config_path = std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml";
        auto config =
            io::load_config(config_path, {"estimator.kind=" + kind, "estimator.layout=" + layout});
        EXPECT_TRUE(config.ok()) << config.error();
        if (!config.ok()) return {};
        return test::replay_simulated(bag_, *config, config_path, name);
    }

    static void print(const char* what, const ReplaySummary& s) {
        std::printf(
            "%-18s scans %llu corrected %llu resets %llu ATE %.4f m RMSE_z %.4f m core p50 %.2f "
            "p99 %.2f ms, %llu keyframe solves p50 %.2f p99 %.2f ms\n",
            what, static_cast<unsigned long long>(s.scans_processed),
            static_cast<unsigned long long>(s.corrected), static_cast<unsigned long long>(s.resets),
            s.ate_rmse_m, s.rmse_z_m, s.core_ms_p50, s.core_ms_p99,
            static_cast<unsigned long long>(s.keyframe_solves), s.solve_ms_p50, s.solve_ms_p99);
    }

    static test::SimulatedBag bag_;
};
test::SimulatedBag SmootherReplay::bag_;

class SmootherReplayLayouts : public SmootherReplay,
                              public ::testing::WithParamInterface<const char*> {};

TEST_P(SmootherReplayLayouts, NoResetAndBoundedAte) {
    const std::string layout = GetParam();
    const ReplaySummary s = replay("smoother", layout, "smoother_" + layout);
    print(("smoother " + layout).c_str(), s);
    std::printf("  path %.1f m\n", bag_.summary.path_length_m);
    EXPECT_EQ(s.estimator_kind, "smoother");
    EXPECT_EQ(s.outcome, "ok");
    EXPECT_EQ(s.resets, 0U);
    EXPECT_GE(s.scans_processed, 85U);  // 100 scans in 10 s; the 10 before the init rejected
    EXPECT_GE(s.corrected + 1, s.scans_processed);  // all but the map's first scan
    EXPECT_GE(s.keyframe_solves, 8U);               // at least one a second while driving
    ASSERT_TRUE(s.has_eval);
    EXPECT_TRUE(std::isfinite(s.ate_rmse_m));
    EXPECT_LT(s.ate_rmse_m, kAteLimitM);
    EXPECT_LT(s.rmse_z_m, kRmseZLimitM);
    EXPECT_FALSE(s.arc_warning);
}

INSTANTIATE_TEST_SUITE_P(AllFour, SmootherReplayLayouts,
                         ::testing::Values("fix_g", "fix_g_ba", "online", "fix_ba"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                             return std::string(p.param);
                         });

TEST_F(SmootherReplay, WritesTheFiltersOutputs) {
    const ReplaySummary f = replay("iekf", "fix_g", "iekf");
    const ReplaySummary s = replay("smoother", "fix_g", "smoother");
    print("iekf fix_g", f);
    print("smoother fix_g", s);
    EXPECT_EQ(f.estimator_kind, "iekf");
    EXPECT_EQ(f.keyframe_solves, 0U);
    // One trajectory line and one scans.csv row per processed scan, the same headers.
    const std::string f_traj = test::slurp(bag_.dir + "/iekf/trajectory.tum");
    const std::string s_traj = test::slurp(bag_.dir + "/smoother/trajectory.tum");
    EXPECT_EQ(first_line(s_traj), first_line(f_traj));
    EXPECT_EQ(count_lines(s_traj, true), static_cast<int>(s.scans_processed));
    EXPECT_EQ(count_lines(f_traj, true), static_cast<int>(f.scans_processed));
    const std::string f_csv = test::slurp(bag_.dir + "/iekf/scans.csv");
    const std::string s_csv = test::slurp(bag_.dir + "/smoother/scans.csv");
    EXPECT_EQ(first_line(s_csv), first_line(f_csv));
    EXPECT_EQ(count_lines(s_csv, false), static_cast<int>(s.scans_processed) + 1);
    // Both see the same scans from the same bag.
    EXPECT_EQ(s.scan_events, f.scan_events);
    EXPECT_EQ(s.imu_events, f.imu_events);
    // The manifest: the kind, the same health block, the smoother's counts.
    auto fm = parse_json(test::slurp(bag_.dir + "/iekf/manifest.json"));
    auto sm = parse_json(test::slurp(bag_.dir + "/smoother/manifest.json"));
    ASSERT_TRUE(fm.ok()) << fm.error();
    ASSERT_TRUE(sm.ok()) << sm.error();
    ASSERT_NE(at(*fm, "estimator_kind"), nullptr);
    EXPECT_EQ(at(*fm, "estimator_kind")->string, "iekf");
    EXPECT_EQ(at(*fm, "smoother"), nullptr);
    for (const char* key : {"estimator_kind", "layout", "dim", "health.resets",
                            "health.corrections.accepted", "health.resets_by_reason.speed",
                            "smoother.keyframes", "smoother.solves", "timing.solve_ms_p99"}) {
        ASSERT_NE(at(*sm, key), nullptr) << key;
    }
    EXPECT_EQ(at(*sm, "estimator_kind")->string, "smoother");
    EXPECT_EQ(at(*sm, "layout")->string, "fix_g");
    EXPECT_EQ(at(*sm, "dim")->number, 15.0);  // p, theta, v, b_g, b_a per keyframe
    EXPECT_EQ(at(*sm, "health.resets")->number, 0.0);
    EXPECT_EQ(at(*sm, "health.corrections.accepted")->number, static_cast<double>(s.corrected));
    EXPECT_GE(at(*sm, "smoother.keyframes")->number, 8.0);
    EXPECT_EQ(at(*sm, "smoother.solves")->number, static_cast<double>(s.keyframe_solves));
    EXPECT_GT(at(*sm, "timing.solve_ms_p99")->number, 0.0);
}

}  // namespace
}  // namespace plumb::bench
