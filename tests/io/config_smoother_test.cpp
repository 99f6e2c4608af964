// `estimator.kind` and the `smoother` section of the config: the default is the filter, every
// smoother key is applied, a bad kind or value names its key and line, the smoother's cross
// checks (IMU layout, no proxy, no extrinsic estimation, no matched switch), `--set` overrides,
// and the dump_config round trip.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/config.hpp"

namespace plumb::io {
namespace {

TEST(ConfigSmoother, DefaultIsTheFilterWithLioSamSmootherDefaults) {
    auto c = parse_config("", "test.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->estimator_kind, "iekf");
    EXPECT_FALSE(c->uses_smoother());
    EXPECT_EQ(c->smoother.window_keyframes, 10);
    EXPECT_EQ(c->smoother.keyframe_dist_m, 1.0);
    EXPECT_EQ(c->smoother.keyframe_angle_rad, 0.2);
    EXPECT_EQ(c->smoother.max_speed_mps, 30.0);
    EXPECT_EQ(c->smoother.max_bias_norm, 1.0);
}

TEST(ConfigSmoother, EveryKeyIsApplied) {
    const std::string yaml =
        "estimator:\n"
        "  kind: smoother\n"
        "  layout: fix_g\n"
        "smoother:\n"
        "  window_keyframes: 7\n"
        "  keyframe_dist_m: 0.5\n"
        "  keyframe_angle_rad: 0.1\n"
        "  keyframe_max_interval_s: 2\n"
        "  max_iterations: 5\n"
        "  max_solve_time_s: 0.02\n"
        "  registration_iterations: 3\n"
        "  lidar_info_scale: 0.05\n"
        "  lidar_info_max: 1e5\n"
        "  anchor:\n"
        "    vel_sigma_mps: 5\n"
        "    bias_acc_sigma_mps2: 0.2\n"
        "    bias_gyr_sigma_radps: 0.02\n"
        "  divergence:\n"
        "    max_speed_mps: 40\n"
        "    max_bias_norm: 2\n"
        "    max_imu_gap_s: 0.3\n";
    auto c = parse_config(yaml, "test.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_TRUE(c->uses_smoother());
    const smoother::SmootherConfig& s = c->smoother;
    EXPECT_EQ(s.window_keyframes, 7);
    EXPECT_EQ(s.keyframe_dist_m, 0.5);
    EXPECT_EQ(s.keyframe_angle_rad, 0.1);
    EXPECT_EQ(s.keyframe_max_interval_s, 2.0);
    EXPECT_EQ(s.max_iterations, 5);
    EXPECT_EQ(s.max_solve_time_s, 0.02);
    EXPECT_EQ(s.registration_iterations, 3);
    EXPECT_EQ(s.lidar_info_scale, 0.05);
    EXPECT_EQ(s.lidar_info_max, 1e5);
    EXPECT_EQ(s.anchor_vel_sigma_mps, 5.0);
    EXPECT_EQ(s.anchor_bias_acc_sigma_mps2, 0.2);
    EXPECT_EQ(s.anchor_bias_gyr_sigma_radps, 0.02);
    EXPECT_EQ(s.max_speed_mps, 40.0);
    EXPECT_EQ(s.max_bias_norm, 2.0);
    EXPECT_EQ(s.max_imu_gap_s, 0.3);
    const PlumbConfig again = test::expect_dump_round_trip(*c);
    EXPECT_EQ(again.estimator_kind, "smoother");
    EXPECT_EQ(again.smoother.window_keyframes, 7);
    EXPECT_EQ(again.smoother.max_imu_gap_s, 0.3);
}

TEST(ConfigSmoother, OverrideChoosesTheSmoother) {
    auto c = parse_config("estimator:\n  layout: online\n", "base.yaml",
                          {"estimator.kind=smoother", "smoother.window_keyframes=4"});
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_TRUE(c->uses_smoother());
    EXPECT_EQ(c->smoother.window_keyframes, 4);
    const auto bad = parse_config("", "base.yaml", {"estimator.kind=gtsam"});
    ASSERT_FALSE(bad.ok());
    EXPECT_TRUE(test::contains(bad.error(), "estimator.kind")) << bad.error();
    EXPECT_TRUE(test::contains(bad.error(), "iekf,smoother")) << bad.error();
}

TEST(ConfigSmoother, BadValuesNameKeyAndLine) {
    test::expect_config_error("test.yaml", "estimator:\n  kind: ekf\n", "estimator.kind", 2,
                              "one of iekf,smoother");
    test::expect_config_error("test.yaml", "smoother:\n  window_keyframes: 1\n",
                              "smoother.window_keyframes", 2, "in [2, 1000]");
    test::expect_config_error("test.yaml", "smoother:\n  max_solve_time_s: 0\n",
                              "smoother.max_solve_time_s", 2, "in (0, 10]");
    test::expect_config_error("test.yaml", "smoother:\n  divergence:\n    max_speed: 3\n",
                              "smoother.divergence.max_speed", 3, "max_speed_mps");
}

TEST(ConfigSmoother, CrossChecksNameTheConflictingKey) {
    test::expect_config_error(
        "test.yaml",
        "common:\n  imu_topic: \"\"\nestimator:\n  kind: smoother\n  layout: lidar_only\n",
        "estimator.layout", 5, "needs an IMU layout");
    test::expect_config_error("test.yaml",
                              "estimator:\n  kind: smoother\n  proxy:\n    enabled: true\n",
                              "estimator.proxy.enabled", 4, "proxy");
    test::expect_config_error("test.yaml",
                              "mapping:\n  extrinsic_est_en: true\nestimator:\n  kind: smoother\n",
                              "estimator.kind", 4, "extrinsic");
    test::expect_config_error(
        "test.yaml", "estimator:\n  kind: smoother\nhealth:\n  switch:\n    trigger: at_time_s\n",
        "health.switch.trigger", 5, "matched switch");
    // The same keys with the filter are fine.
    EXPECT_TRUE(parse_config("health:\n  switch:\n    trigger: at_time_s\n", "test.yaml").ok());
}

}  // namespace
}  // namespace plumb::io
