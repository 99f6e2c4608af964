// Health merges once: DDS Health (make_health_sample) and the CAN heartbeat (heartbeat_status)
// take their level from merge_health over the record and the counters that travelled with it.
// - the merge's rules, case by case;
// - through a real Pipeline, under a CAN fault (bad IMU frames refused at the input, then IMU
//   lost to a full ring), a DDS fault (clouds too large for the buffers) and a LiDAR outage,
//   every published record gives DDS and CAN the same level, and the input's refusals reach
//   Health's imu_rejected without Health asking the input.
#include "plumb/service/health_merge.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "plumb/service/dds_io.hpp"
#include "support/service_recording.hpp"

namespace plumb::service {
namespace {

using test_support::kEpoch;
using test_support::make_recording;
using test_support::Recording;
using test_support::rig_config;

OutputRecord record(core::HealthLevel level, std::uint32_t bits) {
    OutputRecord r;
    r.health.level = level;
    r.health.bits = bits;
    return r;
}

TEST(MergeHealth, MonitorLevelPassesWhenNothingWasLost) {
    const PublishedHealth h = merge_health(record(core::HealthLevel::kOk, 0), CountersSnapshot{});
    EXPECT_EQ(h.level, core::HealthLevel::kOk);
    EXPECT_EQ(h.bits, 0U);
    EXPECT_EQ(h.cause, HealthCause::kOk);
    const OutputRecord warn = record(core::HealthLevel::kWarn, core::kHealthCorrectionGap);
    const PublishedHealth w = merge_health(warn, CountersSnapshot{});
    EXPECT_EQ(w.level, core::HealthLevel::kWarn);
    EXPECT_EQ(w.bits, static_cast<std::uint32_t>(core::kHealthCorrectionGap));
    EXPECT_EQ(health_message(w, warn, CountersSnapshot{}), "health WARN, bits 0x2");
}

TEST(MergeHealth, LostImuIsAnErrorAndDropsAWarning) {
    CountersSnapshot c;
    c.imu_ring_full = 3;
    const OutputRecord ok = record(core::HealthLevel::kOk, 0);
    const PublishedHealth e = merge_health(ok, c);
    EXPECT_EQ(e.level, core::HealthLevel::kError);
    EXPECT_EQ(e.bits, static_cast<std::uint32_t>(kHealthImuLost));
    EXPECT_EQ(health_message(e, ok, c), "3 IMU samples refused (ring full)");
    CountersSnapshot d;
    d.scan_late = 2;
    const PublishedHealth w = merge_health(ok, d);
    EXPECT_EQ(w.level, core::HealthLevel::kWarn);
    EXPECT_EQ(w.bits, static_cast<std::uint32_t>(kHealthInputDropped));
    EXPECT_EQ(health_message(w, ok, d), "2 inputs or results dropped");
    // A monitor ERROR stays an ERROR with drops on top.
    const PublishedHealth r =
        merge_health(record(core::HealthLevel::kError, core::kHealthReset), d);
    EXPECT_EQ(r.level, core::HealthLevel::kError);
    EXPECT_EQ(r.bits, core::kHealthReset | kHealthInputDropped);
}

TEST(MergeHealth, RejectionsOfEveryInputAddUp) {
    CountersSnapshot c;
    c.imu_rejected = 1;        // the estimator's
    c.input_imu_rejected = 4;  // the readers' (decoder, order, wire, CAN frames)
    c.scan_queue_rejected = 2;
    c.input_scans_rejected = 5;
    const PublishedHealth h = merge_health(record(core::HealthLevel::kOk, 0), c);
    EXPECT_EQ(h.imu_rejected, 5U);
    EXPECT_EQ(h.scans_rejected, 7U);
    EXPECT_EQ(h.level, core::HealthLevel::kOk);  // refused input is counted, not a fault
}

// Publisher-side sink: what DDS Health and the CAN heartbeat would each send.
class BothSinks final : public OutputSink {
  public:
    BothSinks() { rows.reserve(4000); }
    void publish(const OutputRecord& r, const PublishInfo& info) override {
        const io::HealthSample dds = make_health_sample(r, info, "imu_link", 0.0);
        const HeartbeatStatus can = heartbeat_status(r, info.counters);
        if (rows.size() < rows.capacity()) {
            rows.push_back({static_cast<int>(dds.level), static_cast<int>(can.level),
                            dds.imu_rejected, r.heartbeat, dds.status_bits});
        }
    }
    struct Row {
        int dds_level;
        int can_level;
        std::uint64_t imu_rejected;
        bool heartbeat;
        std::uint32_t bits;
    };
    std::vector<Row> rows;
};

enum class Fault { kCan, kDds, kLidarOutage };

// 10 s of the rig; the fault covers 4 s .. 6 s.
std::vector<BothSinks::Row> run_with(Fault fault) {
    io::PlumbConfig config = rig_config();
    config.service.health_period_s = 0.2;
    const Recording rec = make_recording(10.0);
    Pipeline p(config);
    BothSinks sink;
    p.add_sink(&sink);
    EXPECT_TRUE(p.start().empty());
    bool burst_done = false;
    for (const auto& e : rec.order) {
        const double t =
            (e.is_scan ? rec.scans[e.index].start_stamp_s : rec.imu[e.index].stamp_s) - kEpoch;
        const bool in_fault = t >= 4.0 && t < 6.0;
        if (e.is_scan) {
            if (in_fault && fault == Fault::kLidarOutage) continue;
            if (in_fault && fault == Fault::kDds) {
                core::Scan big = rec.scans[e.index];
                big.points.resize(p.max_raw_points() + 1, big.points.front());
                EXPECT_FALSE(p.push_scan(big));  // dropped whole, counted
                continue;
            }
            while (p.scan_queued() >= p.scan_capacity()) std::this_thread::yield();
            EXPECT_TRUE(p.push_scan(rec.scans[e.index]));
        } else {
            if (in_fault && fault == Fault::kCan) {
                // A bad frame: refused by the CAN reader and counted forward.
                p.count_input_rejected(1, 0);
                if (!burst_done && t >= 5.0) {
                    // ... then the bus floods: more samples than the IMU ring holds at once.
                    burst_done = true;
                    for (std::size_t i = 0; i < config.service.imu_ring_capacity + 16; ++i) {
                        static_cast<void>(p.push_imu(rec.imu[e.index]));
                    }
                }
                continue;
            }
            while (p.imu_queued() >= 4000) std::this_thread::yield();
            EXPECT_TRUE(p.push_imu(rec.imu[e.index]));
        }
    }
    p.close_input();
    EXPECT_TRUE(p.wait_finished(60.0));
    p.stop();
    return sink.rows;
}

void expect_agreement(const std::vector<BothSinks::Row>& rows, int worst_expected) {
    ASSERT_GE(rows.size(), 50U);
    int worst = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(rows[i].dds_level, rows[i].can_level) << "record " << i;
        worst = std::max(worst, rows[i].dds_level);
    }
    EXPECT_EQ(worst, worst_expected);
}

TEST(HealthAgreement, CanFault) {
    const auto rows = run_with(Fault::kCan);
    expect_agreement(rows, static_cast<int>(core::HealthLevel::kError));
    // 2 s of 200 Hz bad frames reached Health through the pipeline's counters.
    EXPECT_GE(rows.back().imu_rejected, 399U);
    EXPECT_NE(rows.back().bits & kHealthImuLost, 0U);
}

TEST(HealthAgreement, DdsFault) {
    const auto rows = run_with(Fault::kDds);
    expect_agreement(rows, static_cast<int>(core::HealthLevel::kWarn));
    EXPECT_NE(rows.back().bits & kHealthInputDropped, 0U);
}

TEST(HealthAgreement, LidarOutage) {
    const auto rows = run_with(Fault::kLidarOutage);
    expect_agreement(rows, static_cast<int>(core::HealthLevel::kWarn));
    bool warned_heartbeat = false;
    for (const auto& r : rows) {
        warned_heartbeat |=
            r.heartbeat && r.dds_level == static_cast<int>(core::HealthLevel::kWarn);
    }
    EXPECT_TRUE(warned_heartbeat);  // the outage shows while it lasts
}

}  // namespace
}  // namespace plumb::service
