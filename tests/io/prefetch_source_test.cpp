// PrefetchSource: the same events in the same order as the inner source, the inner
// diagnostics once the stream ended, a clean stop when the consumer leaves early, a look-ahead
// of whole scan periods (counted in scans, not events) and a fixed set of point buffers.
#include "plumb/io/prefetch_source.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <set>
#include <string>
#include <thread>

#include "support/io_test_source.hpp"

namespace plumb::io {
namespace {

// Alternates IMU samples and scans whose sizes vary, numbered so order errors show.
class CountingSource final : public test::TestSource {
  public:
    explicit CountingSource(int events) : TestSource("counting"), events_(events) {}
    bool next(SourceEvent* e) override {
        if (produced_ == events_) return false;
        const int i = produced_++;
        if (i % 3 == 2) {
            e->kind = EventKind::kScan;
            e->scan.start_stamp_s = i;
            e->scan.points.assign(static_cast<std::size_t>(1 + (i * 37) % 500), core::LidarPoint{});
            e->scan.points.back().x_m = static_cast<float>(i);
        } else {
            e->kind = EventKind::kImu;
            e->imu.stamp_s = i;
            e->imu.acc_mps2.x() = i;
        }
        if (i % 50 == 0) diag_.reject("test_reason", "/t", i, "every 50th");
        return true;
    }

  private:
    int events_;
    int produced_ = 0;
};

TEST(PrefetchSource, DeliversTheInnerEventsInOrder) {
    constexpr int kEvents = 20000;
    PrefetchSource src(std::make_unique<CountingSource>(kEvents), 4, 2, 512);
    EXPECT_EQ(src.describe(), "counting");
    SourceEvent e;
    int n = 0;
    while (src.next(&e)) {
        if (n % 3 == 2) {
            ASSERT_EQ(e.kind, EventKind::kScan) << n;
            EXPECT_EQ(e.scan.start_stamp_s, n);
            ASSERT_EQ(e.scan.points.size(), static_cast<std::size_t>(1 + (n * 37) % 500));
            EXPECT_EQ(e.scan.points.back().x_m, static_cast<float>(n));
        } else {
            ASSERT_EQ(e.kind, EventKind::kImu) << n;
            EXPECT_EQ(e.imu.stamp_s, n);
            EXPECT_EQ(e.imu.acc_mps2.x(), n);
        }
        ++n;
    }
    EXPECT_EQ(n, kEvents);
    EXPECT_FALSE(src.next(&e));  // stays at the end
    EXPECT_EQ(src.diagnostics().count_of("test_reason"), static_cast<std::uint64_t>(kEvents / 50));
}

TEST(PrefetchSource, StopsCleanlyWhenTheConsumerLeavesEarly) {
    for (int taken = 0; taken < 5; ++taken) {
        PrefetchSource src(std::make_unique<CountingSource>(1000000), 2, 1, 16);
        SourceEvent e;
        for (int i = 0; i < taken; ++i) ASSERT_TRUE(src.next(&e));
        // Before the end the diagnostics are an empty set, not a racing read of the inner one.
        EXPECT_EQ(src.diagnostics().total(), 0U);
    }  // the destructor joins the worker blocked on a full buffer
}

TEST(PrefetchSource, NoInnerSourceIsAnEmptyStream) {
    PrefetchSource src(nullptr, 4, 1, 16);
    SourceEvent e;
    EXPECT_FALSE(src.next(&e));
    EXPECT_EQ(src.diagnostics().total(), 0U);
}

// A replay-like stream: `per_scan` IMU events, then a scan, repeated; counts what it produced.
class PeriodSource final : public test::TestSource {
  public:
    PeriodSource(int per_scan, int scans, std::atomic<int>* produced_scans)
        : TestSource("period"), per_scan_(per_scan), scans_(scans), produced_(produced_scans) {}
    bool next(SourceEvent* e) override {
        if (*produced_ == scans_) return false;
        if (imu_ < per_scan_) {
            e->kind = EventKind::kImu;
            e->imu.stamp_s = imu_++;
            return true;
        }
        imu_ = 0;
        e->kind = EventKind::kScan;
        e->scan.start_stamp_s = *produced_;
        e->scan.points.assign(static_cast<std::size_t>(100 + (*produced_ * 53) % 400),
                              core::LidarPoint{});
        ++*produced_;
        return true;
    }

  private:
    int per_scan_;
    int scans_;
    int imu_ = 0;
    std::atomic<int>* produced_;
};

// Waits up to 5 s for `pred`.
template <class Pred>
bool eventually(Pred pred) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!pred()) {
        if (std::chrono::steady_clock::now() > until) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return true;
}

TEST(PrefetchSource, DecodesTheNextScanWhileTheConsumerHoldsThisOne) {
    // 41 events per scan period (replay's 200 Hz IMU and ground truth at 10 Hz scans): with
    // room for 256 events and 2 scans, the worker reaches the next scans while the consumer
    // still works on the first, and stops at 2 queued (plus the one it is filling).
    std::atomic<int> produced{0};
    PrefetchSource src(std::make_unique<PeriodSource>(40, 100, &produced), 256, 2, 512);
    SourceEvent e;
    do {
        ASSERT_TRUE(src.next(&e));
    } while (e.kind != EventKind::kScan);
    EXPECT_EQ(e.scan.start_stamp_s, 0.0);
    ASSERT_TRUE(eventually([&] { return produced.load() >= 3; })) << produced.load();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_LE(produced.load(), 4);  // scans 1 and 2 queued, 3 filled and waiting for room
    int scans = 1;
    while (src.next(&e)) {
        if (e.kind != EventKind::kScan) continue;
        EXPECT_EQ(e.scan.start_stamp_s, scans);
        EXPECT_EQ(e.scan.points.size(), static_cast<std::size_t>(100 + (scans * 53) % 400));
        ++scans;
    }
    EXPECT_EQ(scans, 100);
}

TEST(PrefetchSource, CirculatesAFixedSetOfPointBuffers) {
    // Every buffer reserves more than the largest scan, so none reallocates: the scans arrive
    // in the 3 queue buffers, the worker's and the consumer's, never in one per slot.
    std::atomic<int> produced{0};
    PrefetchSource src(std::make_unique<PeriodSource>(5, 2000, &produced), 64, 3, 512);
    SourceEvent e;
    e.scan.points.reserve(512);
    std::set<const core::LidarPoint*> buffers;
    int scans = 0;
    while (src.next(&e)) {
        if (e.kind != EventKind::kScan) continue;
        buffers.insert(e.scan.points.data());
        ++scans;
    }
    EXPECT_EQ(scans, 2000);
    EXPECT_LE(buffers.size(), 5U);
    EXPECT_GE(buffers.size(), 2U);
}

}  // namespace
}  // namespace plumb::io
