// The shipped configs: every file under config/ loads, and the replay and simulator configs,
// now built from config/base/ and config/rigs/ with `include:`, resolve to exactly the values
// of their self-contained predecessors (tests/io/data/config_before/, copied from the files
// before the split), so the study's results cannot have moved. plumbd.yaml, the field config,
// changed on purpose: the test names each changed value. (config_test checks the rig numbers
// themselves against its table.)
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "plumb/io/config.hpp"

namespace plumb::io {
namespace {

const std::string kConfig = std::string(PLUMB_SOURCE_DIR) + "/config/";
const std::string kBefore = std::string(PLUMB_SOURCE_DIR) + "/tests/io/data/config_before/";

PlumbConfig load_ok(const std::string& path) {
    auto c = load_config(path);
    EXPECT_TRUE(c.ok()) << c.error();
    return c.ok() ? *c : PlumbConfig{};
}

TEST(ShippedConfigs, EveryFileLoads) {
    int files = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(kConfig)) {
        if (e.path().extension() != ".yaml") continue;
        SCOPED_TRACE(e.path().string());
        load_ok(e.path().string());
        ++files;
    }
    EXPECT_GE(files, 9);  // 5 use-case files, 3 rigs, 1 base
}

TEST(ShippedConfigs, ReplayAndSimConfigsResolveAsBefore) {
    for (const char* name : {"vlp16.yaml", "os1-64.yaml", "avia.yaml", "sim.yaml"}) {
        SCOPED_TRACE(name);
        const PlumbConfig now = load_ok(kConfig + name);
        PlumbConfig before = load_ok(kBefore + name);
        // The one addition since: matching on 2 threads (issue 19), the same bits as 1.
        EXPECT_EQ(now.estimator.threads, 2);
        before.estimator.threads = 2;
        EXPECT_EQ(dump_config(now), dump_config(before));
        EXPECT_EQ(now.estimator.scan_period_s, before.estimator.scan_period_s);
    }
}

// The field config keeps the VLP-16's sensor numbers and the daemon's settings; what was tuned to
// the simulator now has real-sensor values.
TEST(ShippedConfigs, FieldConfigDiffersFromTheSimulatorOnlyWhereIntended) {
    const PlumbConfig field = load_ok(kConfig + "plumbd.yaml");
    PlumbConfig expected = load_ok(kBefore + "plumbd.yaml");
    expected.common.gt_topic = "";                               // no ground truth in the field
    expected.preprocess.blind_m = 2.0;                           // vehicle and mount returns
    expected.estimator.t_imu_lidar_m = Eigen::Vector3d::Zero();  // a placeholder mount
    expected.estimator.R_imu_lidar = Eigen::Matrix3d::Identity();
    expected.estimator.threads = 2;  // matching on 2 threads (issue 19), the same bits as 1
    EXPECT_EQ(dump_config(field), dump_config(expected));
    EXPECT_EQ(field.service.status_period_s, 10.0);
    EXPECT_TRUE(field.service.watchdog);
}

}  // namespace
}  // namespace plumb::io
