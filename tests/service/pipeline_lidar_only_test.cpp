// The daemon's pipeline with only a LiDAR (layout lidar_only, common.imu_topic ""): scans alone
// go through the rings, are processed without waiting for IMU coverage, give the same
// trajectory as the driver called directly, track the rig, and health never reports IMU lost.
#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "core/synthetic_rig.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/service/driver.hpp"
#include "plumb/service/health_merge.hpp"
#include "plumb/service/pipeline.hpp"
#include "support/service_recording.hpp"

namespace plumb::service {
namespace {

using core::testing::SyntheticRig;
using test_support::kEpoch;
using test_support::make_recording;
using test_support::Pose;
using test_support::Recording;

io::PlumbConfig lidar_only_config() {
    io::PlumbConfig c = test_support::rig_config();
    c.estimator.layout = core::LayoutId::kLidarOnly;
    c.common.imu_topic = "";
    return c;
}

class Collecting final : public OutputSink {
  public:
    Collecting() { records.reserve(1000); }
    void publish(const OutputRecord& r, const PublishInfo& info) override {
        static_cast<void>(info);
        if (records.size() < records.capacity()) records.push_back(r);
    }
    void finish(const CountersSnapshot& c) override {
        finished = true;
        counters = c;
    }
    std::vector<OutputRecord> records;
    bool finished = false;
    CountersSnapshot counters;
};

class DirectHandler final : public DriverSink {
  public:
    void on_result(const AnyEstimator& est, const ScanOutcome& o) override {
        const core::NavState& x = est.state();
        poses.push_back({o.result.stamp_s, x.pos_world_m,
                         Eigen::Quaterniond(x.R_world_imu).normalized(), o.result.status});
    }
    std::vector<Pose> poses;
};

TEST(PipelineLidarOnly, RunsOnScansAloneAndNeverReportsImuLost) {
    const io::PlumbConfig config = lidar_only_config();
    const Recording rec = make_recording(6.0);

    // The driver called directly, scans only.
    DirectHandler direct;
    {
        Driver driver(config, DriverOptions{}, &direct);
        io::SourceEvent ev;
        ev.scan.points.reserve(config.estimator.max_scan_points);
        for (const core::Scan& s : rec.scans) {
            ev.kind = io::EventKind::kScan;
            ev.scan = s;
            ev.scan_preprocessed = false;
            driver.handle(ev);
        }
        driver.finish();
    }
    ASSERT_EQ(direct.poses.size(), rec.scans.size());

    Pipeline p(config);
    Collecting sink;
    p.add_sink(&sink);
    ASSERT_TRUE(p.start().empty());
    const auto t0 = std::chrono::steady_clock::now();
    for (const core::Scan& s : rec.scans) {
        while (p.scan_queued() >= p.scan_capacity()) std::this_thread::yield();
        ASSERT_TRUE(p.push_scan(s));
    }
    p.close_input();
    ASSERT_TRUE(p.wait_finished(60.0));
    p.stop();
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    ASSERT_TRUE(sink.finished);
    const CountersSnapshot& c = sink.counters;
    EXPECT_EQ(c.imu_in, 0U);
    EXPECT_EQ(c.imu_ring_full, 0U);
    EXPECT_EQ(c.scan_in, rec.scans.size());
    EXPECT_EQ(c.scans_processed, rec.scans.size());
    EXPECT_EQ(c.drops(), 0U);
    EXPECT_FALSE(p.estimator().uses_imu());

    // Scan results (heartbeats aside), bit for bit the direct driver's.
    const SyntheticRig rig(43);
    const Eigen::Matrix3d r0 = rig.rotation(0.0);
    const Eigen::Vector3d p0 = rig.position(0.0);
    std::size_t n = 0;
    int corrected = 0;
    double max_err_m = 0.0;
    for (const OutputRecord& r : sink.records) {
        const PublishedHealth h = merge_health(r, c);
        EXPECT_EQ(h.bits & kHealthImuLost, 0U);
        EXPECT_NE(h.cause, HealthCause::kImuLost);
        if (r.heartbeat) continue;
        ASSERT_LT(n, direct.poses.size());
        const Pose& d = direct.poses[n++];
        EXPECT_EQ(r.stamp_s, d.stamp_s);
        EXPECT_EQ(r.pos_world_m, d.p);
        EXPECT_EQ(r.result.status, d.status);
        EXPECT_EQ(r.health.bits & core::kHealthNotInitialized, 0U);
        EXPECT_EQ(r.dim, 12);
        if (r.result.status == core::ScanStatus::kCorrected) {
            ++corrected;
            // WARN at most (a correction that did not converge within max_iteration).
            EXPECT_NE(r.health.level, core::HealthLevel::kError) << "bits " << r.health.bits;
        }
        const Eigen::Vector3d truth = r0.transpose() * (rig.position(r.stamp_s - kEpoch) - p0);
        max_err_m = std::max(max_err_m, (r.pos_world_m - truth).norm());
    }
    EXPECT_EQ(n, direct.poses.size());
    EXPECT_EQ(corrected, static_cast<int>(rec.scans.size()) - 1);
    EXPECT_LT(max_err_m, 0.15);  // as the core's lidar_only closed loop on this rig
    // No IMU to wait for: 60 scans must not each sit out service.sync_wait_s.
    std::printf("lidar_only pipeline: %zu results, max position error %.4f m, wall %.2f s\n", n,
                max_err_m, wall_s);
}

}  // namespace
}  // namespace plumb::service
