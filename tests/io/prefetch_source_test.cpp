// PrefetchSource: the same events in the same order as the inner source, the inner
// diagnostics once the stream ended, and a clean stop when the consumer leaves early.
#include "plumb/io/prefetch_source.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>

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
    PrefetchSource src(std::make_unique<CountingSource>(kEvents), 4, 512);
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
        PrefetchSource src(std::make_unique<CountingSource>(1000000), 2, 16);
        SourceEvent e;
        for (int i = 0; i < taken; ++i) ASSERT_TRUE(src.next(&e));
        // Before the end the diagnostics are an empty set, not a racing read of the inner one.
        EXPECT_EQ(src.diagnostics().total(), 0U);
    }  // the destructor joins the worker blocked on a full buffer
}

TEST(PrefetchSource, NoInnerSourceIsAnEmptyStream) {
    PrefetchSource src(nullptr, 4, 16);
    SourceEvent e;
    EXPECT_FALSE(src.next(&e));
    EXPECT_EQ(src.diagnostics().total(), 0U);
}

}  // namespace
}  // namespace plumb::io
