// Stream modifiers on a scripted source: dropout windows (default and legacy rule, offset),
// range cap and FoV sector remove exactly what they should, IMU and ground truth pass
// untouched, counts are right, and the spec parser refuses bad text.
#include "plumb/io/modifiers.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace plumb::io {
namespace {

// 10 Hz scans with 20 Hz IMU and 10 Hz ground truth from t = 100 s for `duration_s`.
class ScriptedSource final : public Source {
  public:
    explicit ScriptedSource(double duration_s) {
        for (int i = 0; i * 0.05 < duration_s; ++i) {
            SourceEvent e;
            const double t = 100.0 + 0.05 * i;
            e.kind = EventKind::kImu;
            e.imu.stamp_s = t;
            events_.push_back(e);
            if (i % 2 == 0) {
                SourceEvent s;
                s.kind = EventKind::kScan;
                s.scan.start_stamp_s = t;
                // Points on a ring of radius r at 8 azimuths, r = 5, 15, 25 m.
                for (double r : {5.0, 15.0, 25.0}) {
                    for (int a = 0; a < 8; ++a) {
                        const double az = -M_PI + M_PI / 8 + a * M_PI / 4;
                        core::LidarPoint p;
                        p.x_m = static_cast<float>(r * std::cos(az));
                        p.y_m = static_cast<float>(r * std::sin(az));
                        p.z_m = 1.0F;
                        s.scan.points.push_back(p);
                    }
                }
                events_.push_back(s);
                SourceEvent g;
                g.kind = EventKind::kGroundTruth;
                g.ground_truth.stamp_s = t;
                events_.push_back(g);
            }
        }
    }
    bool next(SourceEvent* event) override {
        if (next_ >= events_.size()) return false;
        *event = events_[next_++];
        return true;
    }
    const Diagnostics& diagnostics() const override { return diag_; }
    std::string describe() const override { return "scripted"; }

  private:
    std::vector<SourceEvent> events_;
    std::size_t next_ = 0;
    Diagnostics diag_;
};

struct Counts {
    int imu = 0, scans = 0, gt = 0;
    std::size_t points = 0;
    std::vector<double> scan_stamps;
};

Counts drain(Source& s) {
    Counts c;
    SourceEvent e;
    while (s.next(&e)) {
        if (e.kind == EventKind::kImu) ++c.imu;
        if (e.kind == EventKind::kGroundTruth) ++c.gt;
        if (e.kind == EventKind::kScan) {
            ++c.scans;
            c.points += e.scan.points.size();
            c.scan_stamps.push_back(e.scan.start_stamp_s);
        }
    }
    return c;
}

TEST(Dropout, RemovesWholeScansInTheFirstGSecondsOfEachPeriodAfterTheOffset) {
    ScriptedSource inner(60.0);  // 600 scans, 1200 IMU
    DropoutSpec spec;
    spec.gap_s = 3.0;
    spec.period_s = 20.0;
    spec.offset_s = 5.0;
    DropoutSource d(inner, spec);
    const Counts c = drain(d);
    EXPECT_EQ(c.imu, 1200);
    EXPECT_EQ(c.gt, 600);
    // Windows [5, 8), [25, 28), [45, 48) after t0 = 100: 3 x 30 scans.
    EXPECT_EQ(c.scans, 600 - 90);
    for (double t : c.scan_stamps) {
        const double u = t - 100.0;
        EXPECT_FALSE((u >= 5.0 - 1e-9 && u < 8.0 - 1e-9) || (u >= 25.0 - 1e-9 && u < 28.0 - 1e-9) ||
                     (u >= 45.0 - 1e-9 && u < 48.0 - 1e-9))
            << u;
    }
    EXPECT_EQ(d.report().scans_seen, 600U);
    EXPECT_EQ(d.report().scans_removed, 90U);
    EXPECT_EQ(d.report().points_removed, 90U * 24U);
    EXPECT_EQ(d.report().params, "3/20@5");
    EXPECT_EQ(d.describe(), "scripted + dropout 3/20@5");
}

TEST(Dropout, LegacyRuleRemovesTheLastGSecondsOfEachPeriod) {
    DropoutSpec spec;
    spec.gap_s = 2.0;
    spec.period_s = 20.0;
    spec.legacy_last = true;
    EXPECT_FALSE(DropoutSource::dropped(spec, 100.0, 100.0));
    EXPECT_FALSE(DropoutSource::dropped(spec, 100.0, 117.9));
    EXPECT_TRUE(DropoutSource::dropped(spec, 100.0, 118.0));
    EXPECT_TRUE(DropoutSource::dropped(spec, 100.0, 119.95));
    EXPECT_FALSE(DropoutSource::dropped(spec, 100.0, 120.0));
    EXPECT_TRUE(DropoutSource::dropped(spec, 100.0, 139.0));
    spec.legacy_last = false;
    EXPECT_TRUE(DropoutSource::dropped(spec, 100.0, 100.0));
    EXPECT_TRUE(DropoutSource::dropped(spec, 100.0, 121.9));
    EXPECT_FALSE(DropoutSource::dropped(spec, 100.0, 122.0));
    ScriptedSource inner(40.0);
    spec.legacy_last = true;
    DropoutSource d(inner, spec);
    EXPECT_EQ(drain(d).scans, 400 - 40);
}

TEST(Dropout, ParsesGapPeriodAndOffset) {
    auto a = parse_dropout("3/20");
    ASSERT_TRUE(a.ok()) << a.error();
    EXPECT_EQ(a->gap_s, 3.0);
    EXPECT_EQ(a->period_s, 20.0);
    EXPECT_EQ(a->offset_s, 0.0);
    auto b = parse_dropout("2.5/20@7.5");
    ASSERT_TRUE(b.ok()) << b.error();
    EXPECT_EQ(b->gap_s, 2.5);
    EXPECT_EQ(b->offset_s, 7.5);
    for (const char* bad : {"", "3", "3/", "/20", "20/3", "3/20@", "3/20@-1", "a/b", "3/20@1x"}) {
        EXPECT_FALSE(parse_dropout(bad).ok()) << bad;
    }
    EXPECT_NE(parse_dropout("20/3").error().find("0 < G < P"), std::string::npos);
}

TEST(RangeCap, KeepsPointsCloserThanTheCap) {
    ScriptedSource inner(1.0);
    RangeCapSource r(inner, 20.0);
    const Counts c = drain(r);
    EXPECT_EQ(c.scans, 10);
    EXPECT_EQ(c.imu, 20);
    // Radii 5 and 15 m in the xy plane at z = 1 stay; 25 m goes.
    EXPECT_EQ(c.points, 10U * 16U);
    EXPECT_EQ(r.report().points_seen, 240U);
    EXPECT_EQ(r.report().points_removed, 80U);
    EXPECT_EQ(r.report().scans_removed, 0U);
}

TEST(Fov, KeepsTheSectorAroundTheForwardAxis) {
    ScriptedSource inner(1.0);
    // Azimuths +-22.5, +-67.5, +-112.5, +-157.5 deg: +-60 keeps the two at +-22.5.
    FovSource f(inner, 60.0);
    const Counts c = drain(f);
    EXPECT_EQ(c.points, 10U * 3U * 2U);
    EXPECT_EQ(f.report().points_removed, 10U * 3U * 6U);
    ScriptedSource inner2(1.0);
    FovSource wide(inner2, 180.0);
    EXPECT_EQ(drain(wide).points, 240U);
}

TEST(ModifierChain, ChainsInOrderAndReportsEach) {
    ScriptedSource inner(40.0);
    ModifierSpec spec;
    EXPECT_TRUE(spec.empty());
    spec.dropout_enabled = true;
    spec.dropout.gap_s = 5.0;
    spec.dropout.period_s = 20.0;
    spec.range_cap_m = 20.0;
    spec.fov_half_deg = 60.0;
    ModifierChain chain(inner, spec);
    const Counts c = drain(chain);
    EXPECT_EQ(c.scans, 400 - 100);
    // 16 points within 20 m, of which the 4 at +-22.5 deg.
    EXPECT_EQ(c.points, 300U * 4U);
    const auto reports = chain.reports();
    ASSERT_EQ(reports.size(), 3U);
    EXPECT_EQ(reports[0].name, "dropout");
    EXPECT_EQ(reports[0].scans_removed, 100U);
    EXPECT_EQ(reports[1].name, "range_cap");
    EXPECT_EQ(reports[1].scans_seen, 300U);  // only what the dropout let through
    EXPECT_EQ(reports[1].points_removed, 300U * 8U);
    EXPECT_EQ(reports[2].points_removed, 300U * 12U);
    EXPECT_EQ(chain.describe(), "scripted + dropout 5/20@0 + range_cap 20 m + fov +-60 deg");
    ScriptedSource plain(1.0);
    ModifierChain none(plain, ModifierSpec{});
    EXPECT_EQ(drain(none).points, 240U);
    EXPECT_TRUE(none.reports().empty());
}

TEST(StartOffset, RemovesImuAndScansBeforeTheOffsetAndKeepsGroundTruth) {
    ScriptedSource inner(40.0);  // 800 IMU, 400 scans, 400 ground-truth poses from t = 100 s
    StartOffsetSource offset(inner, 12.5);
    const Counts c = drain(offset);
    EXPECT_EQ(c.imu, 800 - 250);  // IMU at 100.00 .. 112.45 s removed
    EXPECT_EQ(c.scans, 400 - 125);
    EXPECT_EQ(c.gt, 400);
    ASSERT_FALSE(c.scan_stamps.empty());
    EXPECT_GE(c.scan_stamps.front(), 112.5 - 1e-9);
    EXPECT_LT(c.scan_stamps.front(), 112.5 + 0.1);
    const ModifierReport& r = offset.report();
    EXPECT_EQ(r.name, "start_offset");
    EXPECT_EQ(r.scans_seen, 400U);
    EXPECT_EQ(r.scans_removed, 125U);
    EXPECT_EQ(r.points_removed, 125U * 24U);
    EXPECT_EQ(r.imu_seen, 800U);
    EXPECT_EQ(r.imu_removed, 250U);
}

TEST(StartOffset, DropoutWindowsCountFromTheOffsetStart) {
    ScriptedSource inner(40.0);
    ModifierSpec spec;
    spec.start_offset_s = 10.0;
    spec.dropout_enabled = true;
    spec.dropout.gap_s = 5.0;
    spec.dropout.period_s = 20.0;
    EXPECT_FALSE(spec.empty());
    ModifierChain chain(inner, spec);
    const Counts c = drain(chain);
    // 300 scans from 110 s; windows [110, 115) and [130, 135) remove 50 + 50.
    EXPECT_EQ(c.scans, 200);
    const auto reports = chain.reports();
    ASSERT_EQ(reports.size(), 2U);
    EXPECT_EQ(reports[0].name, "start_offset");
    EXPECT_EQ(reports[1].name, "dropout");
    EXPECT_EQ(reports[1].scans_seen, 300U);
    EXPECT_EQ(reports[1].scans_removed, 100U);
    for (double t : c.scan_stamps) {
        EXPECT_FALSE((t >= 110.0 && t < 115.0 - 1e-9) || (t >= 130.0 && t < 135.0 - 1e-9)) << t;
    }
}

}  // namespace
}  // namespace plumb::io
