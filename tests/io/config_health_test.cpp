// The `health` section of the config: defaults, every key applied, choices and ranges checked
// with file:line, cross-key rules, and dump_config round trip.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/config.hpp"

namespace plumb::io {
namespace {

TEST(ConfigHealth, DefaultsNeverSwitchAndResetWithMapCleared) {
    auto c = parse_config("", "test.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->health.switch_trigger, "never");
    EXPECT_EQ(c->health.switch_conditioning, "conditioned");
    EXPECT_TRUE(c->health.reset_enabled);
    EXPECT_TRUE(c->health.reset_clear_map);
    EXPECT_EQ(c->health.max_correction_gap_s, 10.0);
}

TEST(ConfigHealth, EveryKeyIsApplied) {
    const std::string yaml =
        "health:\n"
        "  switch:\n"
        "    trigger: at_time_s\n"
        "    at_time_s: 60\n"
        "    gap_s: 2.5\n"
        "    gravity_sigma_deg: 0.2\n"
        "    gravity_duration_s: 7\n"
        "    conditioning: marginal\n"
        "  warn_gap_s: 0.8\n"
        "  divergence:\n"
        "    max_speed_mps: 40\n"
        "    max_bias_acc_mps2: 1.5\n"
        "    max_bias_gyr_radps: 0.3\n"
        "    min_effective_points: 10\n"
        "    max_low_point_scans: 50\n"
        "    max_innovation_nis: 500\n"
        "    max_correction_gap_s: 20\n"
        "  reset:\n"
        "    enabled: false\n"
        "    clear_map: false\n";
    auto c = parse_config(yaml, "test.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    const core::HealthConfig& h = c->health;
    EXPECT_EQ(h.switch_trigger, "at_time_s");
    EXPECT_EQ(h.switch_at_time_s, 60.0);
    EXPECT_EQ(h.switch_gap_s, 2.5);
    EXPECT_EQ(h.switch_gravity_sigma_deg, 0.2);
    EXPECT_EQ(h.switch_gravity_duration_s, 7.0);
    EXPECT_EQ(h.switch_conditioning, "marginal");
    EXPECT_EQ(h.warn_gap_s, 0.8);
    EXPECT_EQ(h.max_speed_mps, 40.0);
    EXPECT_EQ(h.max_bias_acc_mps2, 1.5);
    EXPECT_EQ(h.max_bias_gyr_radps, 0.3);
    EXPECT_EQ(h.min_effective_points, 10);
    EXPECT_EQ(h.max_low_point_scans, 50);
    EXPECT_EQ(h.max_innovation_nis, 500.0);
    EXPECT_EQ(h.max_correction_gap_s, 20.0);
    EXPECT_FALSE(h.reset_enabled);
    EXPECT_FALSE(h.reset_clear_map);
    // dump_config writes them back to the same config.
    const PlumbConfig again = test::expect_dump_round_trip(*c);
    EXPECT_EQ(again.health.switch_conditioning, "marginal");
    EXPECT_EQ(again.health.max_low_point_scans, 50);
}

void expect_error(const std::string& yaml, const std::string& where, const std::string& what) {
    auto c = parse_config(yaml, "test.yaml");
    ASSERT_FALSE(c.ok()) << yaml;
    EXPECT_NE(c.error().find(where), std::string::npos) << c.error();
    EXPECT_NE(c.error().find(what), std::string::npos) << c.error();
}

TEST(ConfigHealth, BadValuesNameKeyAndLine) {
    expect_error("health:\n  switch:\n    trigger: sometimes\n",
                 "test.yaml:3: error: health.switch.trigger", "one of never,at_time_s");
    expect_error("health:\n  switch:\n    conditioning: schur\n",
                 "test.yaml:3: error: health.switch.conditioning", "conditioned,marginal");
    expect_error("health:\n  divergence:\n    max_speed_mps: -1\n",
                 "test.yaml:3: error: health.divergence.max_speed_mps", "> 0");
    expect_error("health:\n  reset:\n    clear_mapp: true\n",
                 "test.yaml:3: error: health.reset.clear_mapp", "clear_map");
}

TEST(ConfigHealth, CrossChecks) {
    expect_error("health:\n  switch:\n    trigger: first_correction_gap_s\n    gap_s: 12\n",
                 "test.yaml:4: error: health.switch.gap_s", "max_correction_gap_s");
    // With resets off the gap can grow past the limit: allowed.
    EXPECT_TRUE(parse_config("health:\n  switch:\n    trigger: first_correction_gap_s\n"
                             "    gap_s: 12\n  reset:\n    enabled: false\n",
                             "test.yaml")
                    .ok());
    expect_error("health:\n  warn_gap_s: 11\n", "test.yaml:2: error: health.warn_gap_s", "below");
}

}  // namespace
}  // namespace plumb::io
