// Committed regression trajectory: one short simulated drive (urban vehicle, VLP-16, 10 s,
// seed 7) through the one driver with config/sim.yaml, every pose compared with the values
// committed in tests/data/regression/. Any numerical change to the estimator, the
// preprocessing or the simulator fails here and names the first scan that moved.
//
// After an intended change, regenerate the file and commit it with the change's reason:
//   PLUMB_REGRESSION_UPDATE=1 build/tests/regression_trajectory_test
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/sim/simulator.hpp"
#include "plumb/service/driver.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kFile =
    PLUMB_SOURCE_DIR "/tests/data/regression/vehicle_urban_vlp16_10s_seed7.txt";
constexpr double kTolerance = 1e-9;  // m, and unit-quaternion components

struct PoseRow {
    double stamp_s = 0.0;
    std::string status;
    double v[7] = {};  // x y z qx qy qz qw
};

class Collect final : public service::DriverSink {
  public:
    void on_result(const service::AnyEstimator& est, const service::ScanOutcome& o) override {
        const core::NavState& x = est.state();
        const Eigen::Quaterniond q(x.R_world_imu);
        PoseRow r;
        r.stamp_s = o.result.stamp_s;
        r.status = core::to_string(o.result.status);
        const double v[7] = {
            x.pos_world_m.x(), x.pos_world_m.y(), x.pos_world_m.z(), q.x(), q.y(), q.z(), q.w()};
        std::copy(v, v + 7, r.v);
        rows.push_back(r);
    }
    std::vector<PoseRow> rows;
};

std::vector<PoseRow> run_sequence(const std::vector<std::string>& overrides = {}) {
    auto config = io::load_config(PLUMB_SOURCE_DIR "/config/sim.yaml", overrides);
    EXPECT_TRUE(config.ok()) << (config.ok() ? "" : config.error());
    sim::SimSpec spec;
    spec.duration_s = 10.0;
    spec.seed = 7;
    auto simulator = sim::Simulator::create(spec);
    EXPECT_TRUE(simulator.ok());
    Collect sink;
    service::Driver driver(*config, service::DriverOptions{}, &sink);
    driver.run(**simulator);
    return sink.rows;
}

std::vector<PoseRow> read_rows(const std::string& path) {
    std::vector<PoseRow> rows;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ss(line);
        PoseRow r;
        ss >> r.stamp_s >> r.status;
        for (double& x : r.v) ss >> x;
        rows.push_back(r);
    }
    return rows;
}

void write_rows(const std::string& path, const std::vector<PoseRow>& rows) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr) << path;
    std::fprintf(f,
                 "# plumb regression trajectory: plumb sim urban vehicle vlp16 static, 10 s, seed "
                 "7,\n# in-memory simulator -> service::Driver with config/sim.yaml.\n"
                 "# Regenerate: PLUMB_REGRESSION_UPDATE=1 build/tests/regression_trajectory_test\n"
                 "# stamp_s status x y z qx qy qz qw (IMU frame in world)\n");
    for (const PoseRow& r : rows) {
        std::fprintf(f, "%.9f %s", r.stamp_s, r.status.c_str());
        for (double x : r.v) std::fprintf(f, " %.17g", x);
        std::fputc('\n', f);
    }
    std::fclose(f);
}

// The run both tests read (the simulator dominates the test's time).
const std::vector<PoseRow>& first_run() {
    static const std::vector<PoseRow> rows = run_sequence();
    return rows;
}

TEST(RegressionTrajectory, EveryPoseAsCommitted) {
    const std::vector<PoseRow>& now = first_run();
    ASSERT_GE(now.size(), 80U);
    if (const char* u = std::getenv("PLUMB_REGRESSION_UPDATE"); u != nullptr && *u == '1') {
        write_rows(kFile, now);
        GTEST_SKIP() << "wrote " << kFile;
    }
    const std::vector<PoseRow> ref = read_rows(kFile);
    ASSERT_FALSE(ref.empty()) << "cannot read " << kFile;
    ASSERT_EQ(now.size(), ref.size()) << "number of processed scans changed";
    for (std::size_t i = 0; i < ref.size(); ++i) {
        double worst = 0.0;
        for (int k = 0; k < 7; ++k) worst = std::max(worst, std::abs(now[i].v[k] - ref[i].v[k]));
        const bool same = now[i].stamp_s == ref[i].stamp_s && now[i].status == ref[i].status &&
                          worst <= kTolerance;
        ASSERT_TRUE(same) << "scan " << i << " (t = " << ref[i].stamp_s
                          << " s) is the first that differs: status " << now[i].status << " vs "
                          << ref[i].status << ", largest pose difference " << worst
                          << " (tolerance " << kTolerance << ")";
    }
}

// The same run twice in one process: bit for bit (the determinism guarantee).
TEST(RegressionTrajectory, RerunIsBitIdentical) {
    const std::vector<PoseRow>& a = first_run();
    const std::vector<PoseRow> b = run_sequence();
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (int k = 0; k < 7; ++k) ASSERT_EQ(a[i].v[k], b[i].v[k]) << "scan " << i;
    }
}

}  // namespace
}  // namespace plumb::bench

namespace plumb::bench {
namespace {

// estimator.threads (issue 19): the matching split over a worker pool gives the same bits as one
// thread, because the core cuts every scan into the same fixed chunks whatever runs them.
// The committed run uses config/sim.yaml's thread count; this one the other of 1 and 2.
TEST(RegressionTrajectory, OneAndTwoMatchingThreadsAreBitIdentical) {
    auto config = io::load_config(PLUMB_SOURCE_DIR "/config/sim.yaml");
    ASSERT_TRUE(config.ok()) << config.error();
    const int other = config->estimator.threads == 1 ? 2 : 1;
    const std::vector<PoseRow>& a = first_run();
    const std::vector<PoseRow> b = run_sequence({"estimator.threads=" + std::to_string(other)});
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].status, b[i].status) << "scan " << i;
        for (int k = 0; k < 7; ++k) ASSERT_EQ(a[i].v[k], b[i].v[k]) << "scan " << i;
    }
}

}  // namespace
}  // namespace plumb::bench
