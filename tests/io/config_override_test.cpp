// `--set KEY=VALUE` overrides (plumb replay, campaign files): applied to the document before
// validation, so they get the same type, range and cross-key checks as the file's own keys.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "plumb/io/config.hpp"

namespace plumb::io {
namespace {

const char* kBase =
    "mapping:\n"
    "  acc_cov: 0.1\n"
    "estimator:\n"
    "  layout: online\n";

TEST(ConfigOverride, ReplacesAnExistingKeyAndAddsMissingSections) {
    auto c = parse_config(
        kBase, "base.yaml",
        {"mapping.acc_cov=0.4", "estimator.update.max_iteration=7", "health.reset.enabled=false"});
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_DOUBLE_EQ(c->estimator.noise.acc_cov, 0.4);
    EXPECT_EQ(c->estimator.update.max_iteration, 7);
    EXPECT_FALSE(c->health.reset_enabled);
    // Later overrides win, as on a command line.
    auto twice = parse_config(kBase, "base.yaml", {"mapping.acc_cov=0.4", "mapping.acc_cov=2"});
    ASSERT_TRUE(twice.ok()) << twice.error();
    EXPECT_DOUBLE_EQ(twice->estimator.noise.acc_cov, 2.0);
    // An empty file takes overrides too.
    auto empty = parse_config("", "empty.yaml", {"estimator.layout=fix_g"});
    ASSERT_TRUE(empty.ok()) << empty.error();
    EXPECT_EQ(empty->estimator.layout, core::LayoutId::kFixG);
}

TEST(ConfigOverride, TheDumpOfAnOverriddenConfigDiffers) {
    auto a = parse_config(kBase, "base.yaml");
    auto b = parse_config(kBase, "base.yaml", {"mapping.gyr_cov=0.5"});
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_NE(dump_config(*a), dump_config(*b));
    EXPECT_NE(dump_config(*b).find("0.5"), std::string::npos);
}

TEST(ConfigOverride, BadOverridesNameThemselves) {
    const struct {
        std::vector<std::string> sets;
        const char* fragment;
    } cases[] = {
        {{"mapping.acc_cov=abc"}, "(--set mapping.acc_cov=abc): error: mapping.acc_cov: expected"},
        {{"mapping.acc_cov=-1"}, "(--set mapping.acc_cov=-1)"},
        {{"mapping.no_such_key=1"}, "mapping.no_such_key: unknown key"},
        {{"no_such_section.x=1"}, "unknown section 'no_such_section'"},
        {{"acc_cov"}, "expected KEY=VALUE"},
        {{"=3"}, "expected KEY=VALUE"},
        {{"mapping..acc_cov=1"}, "empty key"},
        {{"mapping.acc_cov="}, "no value"},
        {{"mapping.acc_cov.deeper=1"}, "mapping.acc_cov: expected a number >= 0, got a mapping"},
        {{"mapping.acc_cov=[1, 2"}, "the value is not YAML"},
        // Cross-key rules see the merged document.
        {{"estimator.proxy.null_gravity=true"}, "needs estimator.proxy.enabled"},
    };
    for (const auto& c : cases) {
        auto r = parse_config(kBase, "base.yaml", c.sets);
        ASSERT_FALSE(r.ok()) << c.sets.front();
        EXPECT_NE(r.error().find(c.fragment), std::string::npos)
            << c.sets.front() << " -> " << r.error();
    }
    // With the rule satisfied by a second override, the same key is accepted.
    auto ok = parse_config(kBase, "base.yaml",
                           {"estimator.proxy.null_gravity=true", "estimator.proxy.enabled=true"});
    EXPECT_TRUE(ok.ok()) << ok.error();
}

TEST(ConfigOverride, LoadConfigAppliesOverridesToTheFile) {
    auto c = load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml",
                         {"mapping.filter_size_surf=1.0", "preprocess.blind=0.7"});
    ASSERT_TRUE(c.ok()) << c.error();
    // An override of an alias wins over the canonical key in the file.
    EXPECT_DOUBLE_EQ(c->preprocess.filter_size_surf_m, 1.0);
    EXPECT_DOUBLE_EQ(c->preprocess.blind_m, 0.7);
    auto missing = load_config("/nonexistent/plumb.yaml", {"mapping.acc_cov=1"});
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("/nonexistent/plumb.yaml"), std::string::npos);
}

}  // namespace
}  // namespace plumb::io
