// The daemon pipeline without DDS: a fake reader (this test thread) pushes a synthetic rig's
// IMU and scans into the rings, a fake sink collects what the publisher hands out.
// - the trajectory equals the one the driver gives when called directly (bit for bit);
// - overflow of small rings is counted exactly, a late scan is dropped whole;
// - after warm-up the whole process allocates nothing while the pipeline runs;
// - stop() returns within a bounded time with the threads joined.
#include "plumb/service/pipeline.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "common/counting_new.hpp"
#include "core/synthetic_rig.hpp"
#include "plumb/io/preprocess.hpp"
#include "plumb/service/ring_source.hpp"
#include "support/service_recording.hpp"

namespace plumb::service {
namespace {

using core::testing::SyntheticRig;
using plumb::test_support::g_allocations;
using test_support::feed;
using test_support::kEpoch;
using test_support::make_recording;
using test_support::Pose;
using test_support::Recording;
using test_support::rig_config;
using Clock = std::chrono::steady_clock;

bool same(const Pose& a, const Pose& b) {
    return a.stamp_s == b.stamp_s && a.p == b.p && a.q.coeffs() == b.q.coeffs() &&
           a.status == b.status;
}

class CollectingHandler final : public DriverSink {
  public:
    void on_result(const AnyEstimator& est, const ScanOutcome& o) override {
        const core::NavState& x = est.state();
        poses.push_back({o.result.stamp_s, x.pos_world_m,
                         Eigen::Quaterniond(x.R_world_imu).normalized(), o.result.status});
    }
    std::vector<Pose> poses;
};

// Publisher-side fake; reserves its storage so that it allocates nothing per result.
class CollectingSink final : public OutputSink {
  public:
    explicit CollectingSink(std::size_t capacity) { poses.reserve(capacity); }
    void publish(const OutputRecord& r, const PublishInfo& info) override {
        if (poses.size() < poses.capacity()) {
            poses.push_back({r.stamp_s, r.pos_world_m, r.q_world_imu, r.result.status});
        }
        last_info = info;
    }
    void finish(const CountersSnapshot& c) override {
        finished = true;
        final_counters = c;
    }
    void publish_cloud(const CloudRecord& c) override {
        ++clouds;
        last_cloud_points = c.points_world_m.size();
        last_cloud_matches_a_pose = false;
        for (const Pose& pose : poses) {
            if (pose.stamp_s == c.stamp_s && pose.status == core::ScanStatus::kCorrected) {
                last_cloud_matches_a_pose = true;
            }
        }
    }
    // Read by the test thread while the publisher runs (the window start): atomic.
    std::atomic<std::size_t> clouds{0};
    std::size_t last_cloud_points = 0;
    bool last_cloud_matches_a_pose = false;
    std::vector<Pose> poses;
    PublishInfo last_info;
    bool finished = false;
    CountersSnapshot final_counters;
};

// Direct path: the same driver, one thread, no rings; scans preprocessed by the driver.
std::vector<Pose> run_direct(const io::PlumbConfig& config, const Recording& rec) {
    CollectingHandler handler;
    Driver driver(config, DriverOptions{}, &handler);
    io::SourceEvent ev;
    ev.scan.points.reserve(config.estimator.max_scan_points);
    for (const auto& e : rec.order) {
        if (e.is_scan) {
            ev.kind = io::EventKind::kScan;
            ev.scan = rec.scans[e.index];
            ev.scan_preprocessed = false;
        } else {
            ev.kind = io::EventKind::kImu;
            ev.imu = rec.imu[e.index];
        }
        driver.handle(ev);
    }
    driver.finish();
    return handler.poses;
}

// Each published pose equals the direct run's (same(): bit for bit); the number of corrected
// scans among them.
std::size_t expect_same_poses(const std::vector<Pose>& published, const std::vector<Pose>& direct) {
    std::size_t corrected = 0;
    for (std::size_t i = 0; i < direct.size() && i < published.size(); ++i) {
        EXPECT_TRUE(same(published[i], direct[i]))
            << "pose " << i << " at " << direct[i].stamp_s << ": " << published[i].p.transpose()
            << " vs " << direct[i].p.transpose();
        if (direct[i].status == core::ScanStatus::kCorrected) ++corrected;
    }
    return corrected;
}

TEST(Pipeline, SameTrajectoryAsTheEstimatorCalledDirectly) {
    const io::PlumbConfig config = rig_config();
    const Recording rec = make_recording(8.0);
    const std::vector<Pose> direct = run_direct(config, rec);
    ASSERT_GE(direct.size(), 60U);

    Pipeline p(config);
    CollectingSink sink(1000);
    p.add_sink(&sink);
    test_support::run_through(p, rec);

    ASSERT_EQ(sink.poses.size(), direct.size());
    const std::size_t corrected = expect_same_poses(sink.poses, direct);
    EXPECT_GE(corrected, direct.size() - 12);  // the rig is well conditioned after init
    const CountersSnapshot c = sink.final_counters;
    EXPECT_TRUE(sink.finished);
    EXPECT_EQ(c.drops(), 0U);
    EXPECT_EQ(c.imu_in, rec.imu.size());
    EXPECT_EQ(c.imu_processed, rec.imu.size());
    EXPECT_EQ(c.scan_in, rec.scans.size());
    EXPECT_EQ(c.published, direct.size());
    EXPECT_EQ(c.scans_processed, direct.size());
}

// estimator.kind smoother behind the same rings and threads: the pipeline publishes what the
// driver gives when called directly (bit for bit with the solver's time limit lifted, the one
// input that could make two runs differ), with the smoother's health in every record.
TEST(Pipeline, SmootherPublishesTheDirectTrajectory) {
    if (!service::smoother_built()) GTEST_SKIP() << "this build has no smoother (no Ceres)";
    io::PlumbConfig config = rig_config();
    config.estimator_kind = "smoother";
    config.estimator.layout = core::LayoutId::kFixG;
    config.smoother.max_solve_time_s = 10.0;
    const Recording rec = make_recording(8.0);
    const std::vector<Pose> direct = run_direct(config, rec);
    ASSERT_GE(direct.size(), 60U);

    Pipeline p(config);
    EXPECT_TRUE(p.estimator().is_smoother());
    CollectingSink sink(1000);
    p.add_sink(&sink);
    test_support::run_through(p, rec);

    ASSERT_EQ(sink.poses.size(), direct.size());
    const std::size_t corrected = expect_same_poses(sink.poses, direct);
    EXPECT_GE(corrected, direct.size() - 12);
    EXPECT_EQ(p.estimator().resets(), 0U);
    EXPECT_EQ(p.estimator().health().corrections, corrected);
    EXPECT_EQ(sink.final_counters.published, direct.size());
}

// The health monitor runs inside the daemon's estimator: a corrupted IMU burst arriving through
// the rings is detected, reset once, published with the result, and healthy corrections follow.
class HealthSink final : public OutputSink {
  public:
    HealthSink() { records.reserve(1000); }
    void publish(const OutputRecord& r, const PublishInfo&) override {
        if (records.size() < records.capacity()) {
            records.push_back({r.result.status, r.health.resets, r.health.level, r.result.reset,
                               r.result.reset_reason});
        }
    }
    struct Row {
        core::ScanStatus status;
        std::uint64_t resets;
        core::HealthLevel level;
        bool reset;
        core::DivergenceReason reason;
    };
    std::vector<Row> records;
};

TEST(Pipeline, CorruptedImuBurstIsResetOnceAndPublished) {
    const io::PlumbConfig config = rig_config();
    Recording rec = make_recording(12.0);
    // 0.1 s of a 2000 m/s^2 accelerometer spike at 6 s: 200 m/s of false velocity.
    for (core::ImuSample& s : rec.imu) {
        const double t = s.stamp_s - kEpoch;
        if (t >= 6.0 && t < 6.1) s.acc_mps2.x() += 2000.0;
    }
    Pipeline p(config);
    HealthSink sink;
    p.add_sink(&sink);
    test_support::run_through(p, rec);

    ASSERT_GE(sink.records.size(), 100U);
    int reset_records = 0;
    std::size_t first_reset = sink.records.size();
    for (std::size_t i = 0; i < sink.records.size(); ++i) {
        if (sink.records[i].reset) {
            ++reset_records;
            first_reset = std::min(first_reset, i);
            EXPECT_EQ(sink.records[i].level, core::HealthLevel::kError);
            EXPECT_EQ(sink.records[i].reason, core::DivergenceReason::kSpeed);
        }
    }
    EXPECT_EQ(reset_records, 1);  // counted once
    ASSERT_LT(first_reset, sink.records.size());
    EXPECT_EQ(sink.records.back().resets, 1U);
    // Healthy again: the last 3 s are corrected scans at level OK.
    const std::size_t tail = 30;
    ASSERT_GT(sink.records.size() - first_reset, tail);
    for (std::size_t i = sink.records.size() - tail; i < sink.records.size(); ++i) {
        EXPECT_EQ(sink.records[i].status, core::ScanStatus::kCorrected) << i;
        EXPECT_EQ(sink.records[i].level, core::HealthLevel::kOk) << i;
    }
}

TEST(Pipeline, OverflowOfSmallRingsIsCountedExactly) {
    io::PlumbConfig config = rig_config();
    config.service.imu_ring_capacity = 8;
    config.service.scan_ring_capacity = 2;
    config.service.max_scan_points = 6000;
    const Recording rec = make_recording(1.0);
    Pipeline p(config);
    CollectingSink sink(100);
    p.add_sink(&sink);
    // Not started: nothing consumes, so a burst of 20 samples fills the 8 slots and the other
    // 12 are refused and counted.
    int refused = 0;
    for (int i = 0; i < 20; ++i)
        refused += p.push_imu(rec.imu[static_cast<std::size_t>(i)]) ? 0 : 1;
    EXPECT_EQ(refused, 12);
    // Scans: 2 slots, 3 more refused; one with more raw points than max_scan_points dropped.
    core::Scan big = rec.scans[0];
    big.points.resize(6001);
    EXPECT_FALSE(p.push_scan(big));
    for (int k = 0; k < 5; ++k)
        static_cast<void>(p.push_scan(rec.scans[static_cast<std::size_t>(k)]));
    const CountersSnapshot before = snapshot(p.counters());
    EXPECT_EQ(before.imu_in, 20U);
    EXPECT_EQ(before.imu_ring_full, 12U);
    EXPECT_EQ(before.scan_in, 6U);
    EXPECT_EQ(before.scan_oversized, 1U);
    EXPECT_EQ(before.scan_ring_full, 3U);
    static_cast<void>(p.start());
    p.close_input();
    ASSERT_TRUE(p.wait_finished(10.0));
    const CountersSnapshot after = snapshot(p.counters());
    EXPECT_EQ(after.imu_processed, 8U);  // what the ring held, no more and no less
    EXPECT_EQ(after.imu_in, after.imu_processed + after.imu_ring_full);
}

TEST(Pipeline, LateScanIsDroppedWholeAndCounted) {
    io::PlumbConfig config = rig_config();
    config.service.late_scan_s = 0.5;
    Pipeline p(config);
    CollectingSink sink(100);
    p.add_sink(&sink);
    static_cast<void>(p.start());
    SyntheticRig rig(42);
    // 3 s of IMU, handed on before any scan arrives.
    for (int i = 0; i <= 600; ++i) {
        core::ImuSample s = rig.imu(0.005 * i);
        s.stamp_s += kEpoch;
        ASSERT_TRUE(p.push_imu(s));
    }
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (p.counters().imu_processed.load() < 601 && Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_EQ(p.counters().imu_processed.load(), 601U);
    SyntheticRig scan_rig(43);
    core::Scan late = scan_rig.scan(2.0);  // ends at 2.1 s, 0.9 s behind the IMU: late
    late.start_stamp_s += kEpoch;
    core::Scan fresh = scan_rig.scan(2.6);  // ends at 2.7 s, 0.3 s behind: in time
    fresh.start_stamp_s += kEpoch;
    ASSERT_TRUE(p.push_scan(late));
    ASSERT_TRUE(p.push_scan(fresh));
    p.close_input();
    ASSERT_TRUE(p.wait_finished(10.0));
    const PipelineCounters& c = p.counters();
    EXPECT_EQ(c.scan_late.load(), 1U);
    // Only the fresh scan reached the estimator (add_scan saw exactly one scan).
    std::uint64_t seen = 0;
    for (const auto& n : c.scan_queue_status) seen += n.load();
    EXPECT_EQ(seen, 1U);
}

// Everything pushed so far went through the estimator and the publisher.
bool wait_idle(const Pipeline& p, double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
        const PipelineCounters& c = p.counters();
        const bool idle = c.imu_processed.load() == c.imu_in.load() && p.scan_queued() == 0 &&
                          c.published.load() == c.scans_processed.load();
        if (idle) return true;
        if (Clock::now() > deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
}

// Runs a 9 s recording through the pipeline and counts allocations while the scans after the
// warm-up go through; `clouds` is the number of registered clouds the sink got in that window.
void run_counting_allocations(const io::PlumbConfig& config, std::size_t* allocations,
                              std::size_t* clouds) {
    const Recording rec = make_recording(9.0);
    // Preprocess up front (in the daemon it runs on the reader thread; its own count is
    // VoxelGrid.PreprocessingAllocatesNothingAfterWarmUp), so that the counter below covers
    // every thread of the process: feeder, estimator, publisher.
    io::Preprocessor pre(config.preprocess, config.estimator.max_scan_points);
    std::vector<core::Scan> down(rec.scans.size());
    std::vector<ScanFacts> facts(rec.scans.size());
    for (std::size_t k = 0; k < rec.scans.size(); ++k) {
        down[k].points.reserve(config.estimator.max_scan_points);
        facts[k].points_raw = pre.run(rec.scans[k], &down[k]).points_in;
    }
    Pipeline p(config);
    CollectingSink sink(1000);
    p.add_sink(&sink);
    static_cast<void>(p.start());
    constexpr std::size_t kWarmupScans = 30;
    std::size_t clouds_before = 0;
    std::size_t scans_in_window = 0;
    bool counting = false;
    for (const auto& e : rec.order) {
        if (e.is_scan) {
            if (e.index == kWarmupScans) {
                // Let the warm-up scans through the estimator before the window opens.
                ASSERT_TRUE(wait_idle(p, 30.0));
                g_allocations.store(0);
                clouds_before = sink.clouds;
                counting = true;
            }
            while (p.scan_queued() >= p.scan_capacity()) std::this_thread::yield();
            ASSERT_TRUE(p.push_preprocessed(down[e.index], facts[e.index]));
            if (counting) ++scans_in_window;
        } else {
            ASSERT_TRUE(p.push_imu(rec.imu[e.index]));
        }
    }
    // Wait for the estimator and publisher to go through every scan, then close the window.
    ASSERT_TRUE(wait_idle(p, 60.0));
    *allocations = g_allocations.load();
    *clouds = sink.clouds - clouds_before;
    p.stop();
    EXPECT_GE(scans_in_window, 50U);
    EXPECT_GE(p.counters().corrected.load(), 60U);
    EXPECT_EQ(p.counters().cloud_ring_full.load(), 0U);
}

TEST(Pipeline, NoAllocationAfterWarmUp) {
    std::size_t allocations = 1;
    std::size_t clouds = 1;
    run_counting_allocations(rig_config(), &allocations, &clouds);
    EXPECT_EQ(allocations, 0U) << "allocations while the scans went through the pipeline";
    EXPECT_EQ(clouds, 0U);
}

// With the matching lent a WorkerPool (estimator.threads 2, as the shipped configs): the pool's
// threads exist before the scans, and a pass allocates nothing.
TEST(Pipeline, NoAllocationAfterWarmUpWithTwoMatchingThreads) {
    io::PlumbConfig config = rig_config();
    config.estimator.threads = 2;
    std::size_t allocations = 1;
    std::size_t clouds = 1;
    run_counting_allocations(config, &allocations, &clouds);
    EXPECT_EQ(allocations, 0U) << "allocations while the scans went through the pipeline";
}

// The registered cloud is copied into a reserved ring slot on the estimator thread: still
// nothing allocated, with a cloud for every corrected scan.
TEST(Pipeline, NoAllocationAfterWarmUpWithRegisteredClouds) {
    io::PlumbConfig config = rig_config();
    config.service.cloud_every_n = 1;
    std::size_t allocations = 1;
    std::size_t clouds = 0;
    run_counting_allocations(config, &allocations, &clouds);
    EXPECT_EQ(allocations, 0U) << "allocations while the scans and clouds went through";
    EXPECT_GE(clouds, 50U);
}

// Every n-th corrected scan gives one cloud, placed in the world frame with the scan's state.
TEST(Pipeline, RegisteredCloudEveryNthCorrectedScan) {
    io::PlumbConfig config = rig_config();
    config.service.cloud_every_n = 3;
    const Recording rec = make_recording(5.0);
    Pipeline p(config);
    CollectingSink sink(1000);
    p.add_sink(&sink);
    static_cast<void>(p.start());
    for (const auto& e : rec.order) {
        if (e.is_scan) {
            while (p.scan_queued() >= p.scan_capacity()) std::this_thread::yield();
            ASSERT_TRUE(p.push_scan(rec.scans[e.index]));
        } else {
            ASSERT_TRUE(p.push_imu(rec.imu[e.index]));
        }
    }
    p.close_input();
    ASSERT_TRUE(p.wait_finished(30.0));
    p.stop();
    const std::uint64_t corrected = p.counters().corrected.load();
    ASSERT_GE(corrected, 30U);
    EXPECT_EQ(sink.clouds.load(), corrected / 3);
    EXPECT_EQ(p.counters().clouds_published.load(), corrected / 3);
    EXPECT_GT(sink.last_cloud_points, 100U);
    // The cloud's stamp is the scan end of a published corrected pose.
    EXPECT_TRUE(sink.last_cloud_matches_a_pose);
}

TEST(Pipeline, StopReturnsWithinABoundedTimeWhileInputFlows) {
    const io::PlumbConfig config = rig_config();
    const Recording rec = make_recording(4.0);
    Pipeline p(config);
    CollectingSink sink(1000);
    p.add_sink(&sink);
    static_cast<void>(p.start());
    std::atomic<bool> run{true};
    std::thread feeder([&] {
        // Real-time-ish input that never ends on its own.
        std::size_t i = 0;
        while (run.load()) {
            core::ImuSample s = rec.imu[i % rec.imu.size()];
            s.stamp_s += 100.0 * static_cast<double>(i / rec.imu.size());
            static_cast<void>(p.push_imu(s));
            ++i;
            std::this_thread::sleep_for(std::chrono::microseconds(500));
        }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto t0 = Clock::now();
    run.store(false);
    feeder.join();
    p.stop(0.5);
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_LT(s, 1.0);
    EXPECT_TRUE(sink.finished);  // final counters handed to the sinks
    EXPECT_GT(p.counters().imu_processed.load(), 100U);
    EXPECT_GT(p.heartbeat(), 0U);
}

// RingSource alone: events leave in the recording's order however the rings were filled.
// Two rings and the RingSource over them; `sync_wait_s` the scan's longest wait for IMU.
struct Rings {
    explicit Rings(double sync_wait_s, std::size_t imu_capacity)
        : imu(imu_capacity),
          scans(4, [](ScanRecord& r) { r.scan.points.reserve(16); }),
          src(&imu, &scans, &bell, &counters, options(sync_wait_s)) {}
    static RingSourceOptions options(double sync_wait_s) {
        RingSourceOptions o;
        o.sync_wait_s = sync_wait_s;
        return o;
    }
    // A scan covering [0.0, 0.1] s.
    bool push_scan() {
        ScanRecord s;
        s.scan.start_stamp_s = 0.0;
        s.scan.duration_s = 0.1;
        return scans.try_push(s);
    }
    SpscRing<ImuRecord> imu;
    SpscRing<ScanRecord> scans;
    Doorbell bell;
    PipelineCounters counters;
    RingSource src;
};

TEST(RingSource, MergesRingsInRecordedOrder) {
    Rings rings(0.05, 64);
    SpscRing<ImuRecord>& imu = rings.imu;
    RingSource& src = rings.src;
    // A scan [0.0, 0.1] pushed before any IMU, then IMU at 0.00 .. 0.20 every 0.05.
    ASSERT_TRUE(rings.push_scan());
    for (int i = 0; i <= 4; ++i) {
        ImuRecord r;
        r.imu.stamp_s = 0.05 * i;
        ASSERT_TRUE(imu.try_push(r));
    }
    src.close();
    io::SourceEvent ev;
    ev.scan.points.reserve(16);
    std::vector<double> order;  // IMU stamps, and -1 for the scan
    while (src.next(&ev)) order.push_back(ev.kind == io::EventKind::kScan ? -1.0 : ev.imu.stamp_s);
    EXPECT_EQ(order, (std::vector<double>{0.0, 0.05, 0.05 * 2, -1.0, 0.05 * 3, 0.05 * 4}));
}

TEST(RingSource, ScanWaitsForImuAtMostSyncWait) {
    Rings rings(0.1, 8);
    RingSource& src = rings.src;
    ImuRecord r;
    r.imu.stamp_s = 0.05;
    ASSERT_TRUE(rings.imu.try_push(r));
    ASSERT_TRUE(rings.push_scan());
    io::SourceEvent ev;
    ASSERT_TRUE(src.next(&ev));
    EXPECT_EQ(ev.kind, io::EventKind::kImu);
    // IMU has not reached 0.1 s: the scan waits sync_wait_s, then goes in anyway.
    const auto t0 = Clock::now();
    ASSERT_TRUE(src.next(&ev));
    const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_EQ(ev.kind, io::EventKind::kScan);
    EXPECT_GE(waited, 0.09);
    EXPECT_LT(waited, 1.0);
    src.request_stop();
    EXPECT_FALSE(src.next(&ev));
}

}  // namespace
}  // namespace plumb::service
