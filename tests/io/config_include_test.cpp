// The config loader's `include:`: a base file whose keys the including file overrides, nested
// and listed includes, and errors (cycle, depth, missing file, bad keys in an included file)
// that name the file and line that hold the problem.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/config.hpp"
#include "support/temp_dir.hpp"

namespace plumb::io {
namespace {

using test::contains;

class ConfigInclude : public ::testing::Test {
  protected:
    test::TempDir dir_{"config_include"};

    std::string write(const std::string& name, const std::string& text) {
        return dir_.write(name, text);
    }
    PlumbConfig load_ok(const std::string& path) {
        auto c = load_config(path);
        EXPECT_TRUE(c.ok()) << c.error();
        return c.ok() ? *c : PlumbConfig{};
    }
    // The error of loading `path`, expected to start with "FILE:LINE: error: " of `file`.
    std::string load_error(const std::string& path, const std::string& file, int line) {
        auto c = load_config(path);
        EXPECT_FALSE(c.ok()) << "accepted " << path;
        if (c.ok()) return {};
        EXPECT_TRUE(contains(c.error(), dir_ / file + ":" + std::to_string(line) + ": error: "));
        return c.error();
    }
};

TEST_F(ConfigInclude, IncludingFileOverridesItsBase) {
    write("base.yaml",
          "mapping:\n  acc_cov: 0.2\n  gyr_cov: 0.3\npreprocess:\n  point_filter_num: 2\n");
    const std::string top = write("top.yaml",
                                  "include: base.yaml\nmapping:\n  acc_cov: 0.5\n"
                                  "point_filter_num: 6\n");  // an alias still wins over the base
    const PlumbConfig c = load_ok(top);
    EXPECT_DOUBLE_EQ(c.estimator.noise.acc_cov, 0.5);
    EXPECT_DOUBLE_EQ(c.estimator.noise.gyr_cov, 0.3);
    EXPECT_EQ(c.preprocess.point_filter_num, 6);
    EXPECT_EQ(c.source_file, top);
    // The resolved config dumps without the include and reads back the same.
    const std::string dump = dump_config(c);
    EXPECT_EQ(dump.find("include"), std::string::npos);
    const auto again = parse_config(dump, "dump.yaml");
    ASSERT_TRUE(again.ok()) << again.error();
    EXPECT_EQ(dump_config(*again), dump);
}

TEST_F(ConfigInclude, NestedIncludesResolveAgainstTheIncludingFile) {
    write("rigs/sensor.yaml", "preprocess:\n  scan_line: 32\n  blind: 1.5\n  det_range: 80\n");
    write("rigs/rig.yaml", "include: sensor.yaml\npreprocess:\n  blind: 2.5\n");
    const std::string top = write("use/top.yaml",
                                  "include: ../rigs/rig.yaml\n"
                                  "preprocess:\n  det_range: 60\n");
    const PlumbConfig c = load_ok(top);
    EXPECT_EQ(c.preprocess.scan_line, 32);           // from the innermost file
    EXPECT_DOUBLE_EQ(c.preprocess.blind_m, 2.5);     // the middle file overrides it
    EXPECT_DOUBLE_EQ(c.preprocess.det_range_m, 60);  // the top file overrides both
}

TEST_F(ConfigInclude, ListedIncludesApplyInOrder) {
    write("a.yaml", "mapping:\n  acc_cov: 0.1\n  gyr_cov: 0.1\n");
    write("b.yaml", "mapping:\n  acc_cov: 0.7\n");
    const PlumbConfig c = load_ok(write("top.yaml", "include: [a.yaml, b.yaml]\n"));
    EXPECT_DOUBLE_EQ(c.estimator.noise.acc_cov, 0.7);
    EXPECT_DOUBLE_EQ(c.estimator.noise.gyr_cov, 0.1);
    // An absolute path is taken as it is.
    const PlumbConfig d = load_ok(write("sub/abs.yaml", "include: " + dir_ / "b.yaml" + "\n"));
    EXPECT_DOUBLE_EQ(d.estimator.noise.acc_cov, 0.7);
}

TEST_F(ConfigInclude, CycleIsAnErrorNamingFileAndLine) {
    write("a.yaml", "# a\ninclude: b.yaml\n");
    write("b.yaml", "mapping:\n  acc_cov: 0.1\ninclude: a.yaml\n");
    const std::string e = load_error(dir_ / "a.yaml", "b.yaml", 3);
    EXPECT_TRUE(contains(e, "include: include cycle: ")) << e;
    EXPECT_TRUE(contains(e, "a.yaml -> ")) << e;
    const std::string self = load_error(write("self.yaml", "include: self.yaml\n"), "self.yaml", 1);
    EXPECT_TRUE(contains(self, "include cycle")) << self;
}

TEST_F(ConfigInclude, DepthIsBounded) {
    for (int i = 0; i < 12; ++i) {
        write("d" + std::to_string(i) + ".yaml", "include: d" + std::to_string(i + 1) + ".yaml\n");
    }
    write("d12.yaml", "");
    const auto c = load_config(dir_ / "d0.yaml");
    ASSERT_FALSE(c.ok());
    EXPECT_TRUE(contains(c.error(), "deeper than 8 files")) << c.error();
    // Eight files deep is fine.
    EXPECT_TRUE(load_config(dir_ / "d5.yaml").ok());
}

TEST_F(ConfigInclude, MissingFileIsAnErrorNamingFileAndLine) {
    const std::string e = load_error(
        write("top.yaml", "mapping:\n  acc_cov: 0.1\ninclude: rigs/nope.yaml\n"), "top.yaml", 3);
    EXPECT_TRUE(contains(e, "cannot read included file '" + dir_ / "rigs/nope.yaml" + "'")) << e;
    EXPECT_TRUE(contains(e, "No such file or directory")) << e;
}

TEST_F(ConfigInclude, ProblemsInAnIncludedFileNameThatFile) {
    write("unknown.yaml", "mapping:\n  acc_cov: 0.1\n  acc_covv: 0.2\n");
    std::string e = load_error(write("t1.yaml", "include: unknown.yaml\n"), "unknown.yaml", 3);
    EXPECT_TRUE(contains(e, "mapping.acc_covv: unknown key")) << e;

    write("range.yaml", "\nmapping:\n  acc_cov: -1\n");
    e = load_error(write("t2.yaml", "include: range.yaml\n"), "range.yaml", 3);
    EXPECT_TRUE(contains(e, "mapping.acc_cov: expected a number >= 0")) << e;

    write("syntax.yaml", "mapping:\n  acc_cov: 0.1\n gyr_cov: 0.1\n");
    e = load_error(write("t3.yaml", "include: syntax.yaml\n"), "syntax.yaml", 3);
    EXPECT_TRUE(contains(e, "YAML syntax error")) << e;

    // A rule over several keys blames the key in the file that wrote it.
    write("proxy.yaml", "estimator:\n  proxy:\n    null_gravity: true\n");
    e = load_error(write("t4.yaml", "include: proxy.yaml\nmapping:\n  acc_cov: 0.1\n"),
                   "proxy.yaml", 3);
    EXPECT_TRUE(contains(e, "estimator.proxy.null_gravity: correction nulling needs")) << e;

    // The including file's own problems still name it.
    e = load_error(write("t5.yaml", "include: range.yaml\nmapping:\n  acc_cov: 1\n  bad: 1\n"),
                   "t5.yaml", 4);
    EXPECT_TRUE(contains(e, "mapping.bad: unknown key")) << e;
}

TEST_F(ConfigInclude, IncludeMustNameFiles) {
    std::string e = load_error(write("t.yaml", "include: {a: 1}\n"), "t.yaml", 1);
    EXPECT_TRUE(contains(e, "include: expected a file name or a sequence of file names")) << e;
    e = load_error(write("u.yaml", "include: [a.yaml, [b.yaml]]\n"), "u.yaml", 1);
    EXPECT_TRUE(contains(e, "a sequence of 1")) << e;
    // Only the top level includes: deeper, it is an unknown key as before.
    e = load_error(write("v.yaml", "mapping:\n  include: a.yaml\n"), "v.yaml", 2);
    EXPECT_TRUE(contains(e, "mapping.include: unknown key")) << e;
}

TEST_F(ConfigInclude, OverridesApplyAfterEveryIncludedFile) {
    write("base.yaml", "mapping:\n  acc_cov: 0.2\n");
    const auto c = load_config(write("top.yaml", "include: base.yaml\n"), {"mapping.acc_cov=0.9"});
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_DOUBLE_EQ(c->estimator.noise.acc_cov, 0.9);
}

}  // namespace
}  // namespace plumb::io
