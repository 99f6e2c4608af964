// The health monitor: correction accounting (intervals, reasons, longest gap, histogram), the
// pure divergence checks and levels, and divergences forced through the Estimator on the
// synthetic rig (a corrupted IMU burst, a 30 s LiDAR absence, a run of point-less scans): each
// detected with its reason, counted once, healthy corrections afterwards, no allocation.
#include "plumb/core/health.hpp"

#include <gtest/gtest.h>

#include <functional>

#include "common/counting_new.hpp"
#include "core/synthetic_rig.hpp"
#include "plumb/core/estimator.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

using testing::SyntheticRig;

TEST(CorrectionAccounting, IntervalsBetweenAcceptedCorrectionsNotPackets) {
    CorrectionAccounting a;
    EXPECT_EQ(a.current_gap_s(5.0), 0.0);  // nothing anchored yet
    EXPECT_EQ(a.on_map_initialized(1.0), 0.0);
    EXPECT_NEAR(a.on_correction(1.1, true), 0.1, 1e-12);
    EXPECT_NEAR(a.on_rejection(1.2, RejectReason::kTooFewPoints), 0.1, 1e-12);
    EXPECT_NEAR(a.on_rejection(1.3, RejectReason::kNoPoints), 0.2, 1e-12);
    EXPECT_NEAR(a.current_gap_s(1.35), 0.25, 1e-12);
    // The rejections did not end the gap: the next correction closes a 0.3 s interval.
    EXPECT_NEAR(a.on_correction(1.4, false), 0.3, 1e-12);
    EXPECT_NEAR(a.on_correction(4.4, true), 3.0, 1e-12);
    EXPECT_NEAR(a.on_rejection(4.5, RejectReason::kNonFinite), 0.1, 1e-12);
    const CorrectionStats& s = a.stats();
    EXPECT_EQ(s.corrections, 3U);
    EXPECT_EQ(s.corrections_not_converged, 1U);
    EXPECT_EQ(s.rejections_total, 4U);
    EXPECT_EQ(s.rejections[static_cast<int>(RejectReason::kTooFewPoints)], 1U);
    EXPECT_EQ(s.rejections[static_cast<int>(RejectReason::kNoPoints)], 1U);
    EXPECT_EQ(s.rejections[static_cast<int>(RejectReason::kNonFinite)], 1U);
    EXPECT_EQ(s.rejections[static_cast<int>(RejectReason::kNoMap)], 1U);
    EXPECT_NEAR(s.longest_gap_s, 3.0, 1e-12);
    EXPECT_NEAR(s.last_interval_s, 3.0, 1e-12);
    EXPECT_EQ(s.last_anchor_s, 4.4);
    // Bins: 0.1 -> [0, 0.15), 0.3 -> [0.25, 0.5), 3.0 -> [2, 5).
    std::array<std::uint64_t, kNumGapBins> expected{};
    expected[0] = 1;
    expected[2] = 1;
    expected[5] = 1;
    EXPECT_EQ(s.gap_histogram, expected);
    EXPECT_EQ(CorrectionAccounting::bin_of(0.15), 1);
    EXPECT_EQ(CorrectionAccounting::bin_of(1e9), kNumGapBins - 1);
}

TEST(DivergenceCheck, EachLimitGivesItsReasonInOrder) {
    HealthConfig c;
    NavState x;
    HealthSample s;
    s.state = &x;
    EXPECT_FALSE(check_divergence(s, c).diverged);
    auto reason = [&]() {
        const DivergenceVerdict v = check_divergence(s, c);
        EXPECT_TRUE(v.diverged);
        return v.reason;
    };
    x.vel_world_mps = Eigen::Vector3d(0.0, 71.0, 0.0);
    EXPECT_EQ(reason(), DivergenceReason::kSpeed);
    EXPECT_NEAR(check_divergence(s, c).value, 71.0, 1e-12);
    EXPECT_EQ(check_divergence(s, c).limit, c.max_speed_mps);
    x.vel_world_mps.setZero();
    x.bias_acc_mps2 = Eigen::Vector3d(2.0, 2.0, 2.0);  // 3.46 > 3
    EXPECT_EQ(reason(), DivergenceReason::kBiasAcc);
    x.bias_acc_mps2.setZero();
    x.bias_gyr_radps = Eigen::Vector3d(0.0, 0.0, -1.5);
    EXPECT_EQ(reason(), DivergenceReason::kBiasGyr);
    x.bias_gyr_radps.setZero();
    s.low_point_scans = c.max_low_point_scans;
    EXPECT_EQ(reason(), DivergenceReason::kLowPoints);
    s.low_point_scans = c.max_low_point_scans - 1;
    EXPECT_FALSE(check_divergence(s, c).diverged);
    s.innovation_nis = 2.0 * c.max_innovation_nis;
    EXPECT_EQ(reason(), DivergenceReason::kInnovation);
    s.covariance_pd = false;  // earlier in the order than the innovation
    EXPECT_EQ(reason(), DivergenceReason::kCovNotPd);
    x.pos_world_m.x() = std::nan("");
    EXPECT_EQ(reason(), DivergenceReason::kNonFinite);
    x.pos_world_m.x() = 0.0;
    s.covariance_finite = false;
    EXPECT_EQ(reason(), DivergenceReason::kNonFinite);
}

TEST(HealthLevel, BitsMapToLevels) {
    EXPECT_EQ(level_of(0), HealthLevel::kOk);
    EXPECT_EQ(level_of(kHealthSwitched), HealthLevel::kOk);
    EXPECT_EQ(level_of(kHealthCorrectionGap | kHealthSwitched), HealthLevel::kWarn);
    EXPECT_EQ(level_of(kHealthSwitchRefused), HealthLevel::kWarn);
    EXPECT_EQ(level_of(divergence_bit(DivergenceReason::kSpeed)), HealthLevel::kError);
    EXPECT_EQ(level_of(kHealthReset | kHealthRejected), HealthLevel::kError);
    EXPECT_STREQ(to_string(HealthLevel::kWarn), "WARN");
    EXPECT_STREQ(to_string(DivergenceReason::kCorrectionGap), "correction_gap");
    SwitchTrigger t = SwitchTrigger::kNever;
    EXPECT_TRUE(parse_switch_trigger("first_correction_gap_s", &t));
    EXPECT_EQ(t, SwitchTrigger::kFirstCorrectionGap);
    EXPECT_FALSE(parse_switch_trigger("always", &t));
    // sigma of diag(a, b) is the larger sqrt, in degrees.
    const double r = M_PI / 180.0;
    EXPECT_NEAR(sigma_deg_of(Eigen::Vector2d(r * r, 4.0 * r * r).asDiagonal()), 2.0, 1e-12);
}

// --- divergences forced through the estimator ------------------------------------------------

constexpr double kT0 = 1.7e9;

struct Fed {
    std::vector<UpdateResult> results;
    std::vector<ResetEvent> resets;
    std::array<std::uint64_t, kNumDivergenceReasons> by_reason{};
    long allocations_after_warmup = -1;
    HealthStatus final_health;
    CorrectionStats stats;
    std::vector<Eigen::Vector3d> positions;
};

// Runs `n_scans` of the rig; `edit_imu(t, &sample)` corrupts IMU, `edit_scan(k, &scan)` returns
// false to drop scan k (and may change it).
Fed feed(int n_scans, const HealthConfig& health,
         const std::function<void(double, ImuSample*)>& edit_imu,
         const std::function<bool(int, Scan*)>& edit_scan) {
    SyntheticRig imu_rig(42);
    SyntheticRig scan_rig(43);
    EstimatorConfig c;
    c.R_imu_lidar = imu_rig.R_imu_lidar;
    c.t_imu_lidar_m = imu_rig.t_imu_lidar;
    c.max_scan_points = 8000;
    c.map.capacity_voxels = 40000;
    Estimator est(c, health);
    Fed out;
    out.results.reserve(static_cast<std::size_t>(n_scans));
    out.positions.reserve(static_cast<std::size_t>(n_scans));
    int next_imu = 0;
    Scan scan;
    scan.points.reserve(8000);
    UpdateResult r;
    std::size_t allocations = 0;
    for (int k = 0; k < n_scans; ++k) {
        // The scan is simulated before the warm-up window closes (its vector allocates).
        const Scan s = scan_rig.scan(0.1 * k);
        const bool counting = k >= 30;  // the estimator's calls after warm-up
        scan.start_stamp_s = s.start_stamp_s + kT0;
        scan.duration_s = s.duration_s;
        scan.points.assign(s.points.begin(), s.points.end());
        const double end = scan.end_stamp_s();
        for (; kT0 + 0.005 * next_imu <= end + 0.006; ++next_imu) {
            ImuSample sample = imu_rig.imu(0.005 * next_imu);
            if (edit_imu) edit_imu(sample.stamp_s, &sample);
            sample.stamp_s += kT0;
            const std::size_t before = g_allocations.load();
            est.add_imu(sample);
            if (counting) allocations += g_allocations.load() - before;
        }
        if (edit_scan && !edit_scan(k, &scan)) continue;
        const std::size_t before = g_allocations.load();
        est.add_scan(scan);
        bool got = est.poll(&r);
        if (counting) allocations += g_allocations.load() - before;
        while (got) {
            out.results.push_back(r);
            out.positions.push_back(est.state().pos_world_m);
            const std::size_t b = g_allocations.load();
            got = est.poll(&r);
            if (counting) allocations += g_allocations.load() - b;
        }
    }
    out.allocations_after_warmup = static_cast<long>(allocations);
    for (const ResetEvent& e : est.reset_events()) out.resets.push_back(e);
    out.by_reason = est.resets_by_reason();
    out.final_health = est.health();
    out.stats = est.corrections();
    return out;
}

// After the reset: only accepted corrections (after at most one map rebuild), level OK, and a
// travelled distance that matches the rig over the last 3 s.
void expect_healthy_tail(const Fed& f, double (*truth_dist)(double, double)) {
    ASSERT_GE(f.results.size(), 40U);
    const std::size_t n = f.results.size();
    for (std::size_t i = n - 30; i < n; ++i) {
        EXPECT_EQ(f.results[i].status, ScanStatus::kCorrected) << "scan " << i;
        EXPECT_EQ(f.results[i].health_level, HealthLevel::kOk) << "scan " << i;
        EXPECT_FALSE(f.results[i].reset);
    }
    const double est = (f.positions[n - 1] - f.positions[n - 31]).norm();
    const double gt = truth_dist(f.results[n - 31].stamp_s - kT0, f.results[n - 1].stamp_s - kT0);
    EXPECT_NEAR(est, gt, 0.05 + 0.02 * gt);
    EXPECT_EQ(f.final_health.level, HealthLevel::kOk);
}

double rig_distance(double t0, double t1) {
    const SyntheticRig rig;
    return (rig.position(t1) - rig.position(t0)).norm();
}

const UpdateResult* first_reset(const Fed& f) {
    for (const UpdateResult& r : f.results) {
        if (r.reset) return &r;
    }
    return nullptr;
}

TEST(Divergence, CorruptedImuBurstIsASpeedDivergenceResetOnce) {
    // 0.1 s of a 2000 m/s^2 accelerometer spike: 200 m/s of false velocity.
    const Fed f = feed(
        120, HealthConfig{},
        [](double t, ImuSample* s) {
            if (t >= 6.0 && t < 6.1) s->acc_mps2.x() += 2000.0;
        },
        nullptr);
    ASSERT_EQ(f.resets.size(), 1U);
    EXPECT_EQ(f.resets[0].reason, DivergenceReason::kSpeed);
    EXPECT_GT(f.resets[0].value, 70.0);
    EXPECT_TRUE(f.resets[0].map_cleared);
    EXPECT_EQ(f.by_reason[static_cast<int>(DivergenceReason::kSpeed)], 1U);
    EXPECT_EQ(f.final_health.resets, 1U);
    const UpdateResult* r = first_reset(f);
    ASSERT_NE(r, nullptr);
    EXPECT_NEAR(r->stamp_s - kT0, 6.1, 0.05);
    EXPECT_EQ(r->health_level, HealthLevel::kError);
    EXPECT_TRUE(r->health_bits & divergence_bit(DivergenceReason::kSpeed));
    // It restarted from the last healthy pose, the correction just before the burst.
    EXPECT_NEAR(f.resets[0].healthy_stamp_s - kT0, 6.0, 0.05);
    expect_healthy_tail(f, rig_distance);
    EXPECT_EQ(f.allocations_after_warmup, 0) << "the reset allocated";
}

TEST(Divergence, ThirtySecondLidarAbsenceIsAGapDivergenceResetOnce) {
    // Scans from 10 s to 40 s never arrive; the IMU keeps coming (6000 samples, more than the
    // 4096 the ring holds: the estimator propagates them instead of refusing them).
    const Fed f =
        feed(460, HealthConfig{}, nullptr, [](int k, Scan*) { return k < 100 || k >= 400; });
    ASSERT_EQ(f.resets.size(), 1U);
    EXPECT_EQ(f.resets[0].reason, DivergenceReason::kCorrectionGap);
    EXPECT_NEAR(f.resets[0].value, 30.0, 0.2);
    EXPECT_EQ(f.resets[0].limit, 10.0);
    EXPECT_EQ(f.by_reason[static_cast<int>(DivergenceReason::kCorrectionGap)], 1U);
    const UpdateResult* r = first_reset(f);
    ASSERT_NE(r, nullptr);
    EXPECT_NEAR(r->stamp_s - kT0, 40.1, 1e-3);
    EXPECT_EQ(r->status, ScanStatus::kMapInitialized);  // the cleared map is rebuilt
    EXPECT_NEAR(f.stats.longest_gap_s, 30.1, 0.05);
    expect_healthy_tail(f, rig_distance);
    EXPECT_EQ(f.allocations_after_warmup, 0) << "the propagation or the reset allocated";
}

TEST(Divergence, ADivergenceRightAfterAGapResetIsResetAgainInTheSameScan) {
    // Scans from 10 s to 25 s never arrive (a gap reset at the next scan, 25.1 s) and the IMU
    // just before that scan's end carries a 2000 m/s^2 burst: the restart is corrupted by the
    // frame's own IMU, and the speed check must reset again instead of leaving it live.
    const Fed f = feed(
        320, HealthConfig{},
        [](double t, ImuSample* s) {
            if (t >= 24.95 && t < 25.1) s->acc_mps2.x() += 2000.0;
        },
        [](int k, Scan*) { return k < 100 || k >= 250; });
    ASSERT_EQ(f.resets.size(), 2U);
    EXPECT_EQ(f.resets[0].reason, DivergenceReason::kCorrectionGap);
    EXPECT_EQ(f.resets[1].reason, DivergenceReason::kSpeed);
    EXPECT_GT(f.resets[1].value, 70.0);
    EXPECT_EQ(f.by_reason[static_cast<int>(DivergenceReason::kCorrectionGap)], 1U);
    EXPECT_EQ(f.by_reason[static_cast<int>(DivergenceReason::kSpeed)], 1U);
    const UpdateResult* r = first_reset(f);
    ASSERT_NE(r, nullptr);
    EXPECT_NEAR(r->stamp_s - kT0, 25.1, 1e-3);
    EXPECT_TRUE(r->health_bits & divergence_bit(DivergenceReason::kCorrectionGap));
    EXPECT_TRUE(r->health_bits & divergence_bit(DivergenceReason::kSpeed));
    // What the scan leaves live is the restart, not the burst's 300 m/s.
    const std::size_t i = static_cast<std::size_t>(r - f.results.data());
    EXPECT_LT((f.positions[i] - f.positions[i > 0 ? i - 1 : 0]).norm(), 1.0);
    expect_healthy_tail(f, rig_distance);
    EXPECT_EQ(f.allocations_after_warmup, 0) << "the double reset allocated";
}

TEST(Divergence, ARunOfPointlessScansIsALowPointsDivergence) {
    HealthConfig h;
    // Scans 60..99 arrive with every point NaN: 40 lost scans, the limit is 30.
    const Fed f = feed(160, h, nullptr, [](int k, Scan* s) {
        if (k >= 60 && k < 100) {
            for (auto& p : s->points) p.x_m = std::numeric_limits<float>::quiet_NaN();
        }
        return true;
    });
    ASSERT_EQ(f.resets.size(), 1U);
    EXPECT_EQ(f.resets[0].reason, DivergenceReason::kLowPoints);
    EXPECT_EQ(f.resets[0].value, 30.0);
    const UpdateResult* r = first_reset(f);
    ASSERT_NE(r, nullptr);
    EXPECT_NEAR(r->stamp_s - kT0, 8.9 + 0.1 * 359 / 360, 1e-3);
    EXPECT_EQ(f.stats.rejections[static_cast<int>(RejectReason::kNoPoints)], 40U);
    expect_healthy_tail(f, rig_distance);
}

TEST(Divergence, DetectedButNotResetWhenResetsAreOff) {
    HealthConfig h;
    h.reset_enabled = false;
    const Fed f = feed(
        90, h,
        [](double t, ImuSample* s) {
            if (t >= 6.0 && t < 6.1) s->acc_mps2.x() += 2000.0;
        },
        nullptr);
    EXPECT_TRUE(f.resets.empty());
    EXPECT_EQ(f.results.back().health_level, HealthLevel::kError);
    EXPECT_FALSE(f.results.back().health_bits & kHealthReset);
}

TEST(Divergence, CleanRunNeverResetsAndStaysOk) {
    const Fed f = feed(100, HealthConfig{}, nullptr, nullptr);
    EXPECT_TRUE(f.resets.empty());
    double max_nis = 0.0;
    for (const UpdateResult& r : f.results) max_nis = std::max(max_nis, r.innovation_nis);
    std::printf("clean rig run: max innovation NIS %.3f (limit %.0f)\n", max_nis,
                HealthConfig{}.max_innovation_nis);
    EXPECT_GT(max_nis, 0.0);
    EXPECT_LT(max_nis, HealthConfig{}.max_innovation_nis / 10.0);
    EXPECT_EQ(f.results.back().health_level, HealthLevel::kOk);
    EXPECT_EQ(f.stats.corrections + f.stats.rejections_total, f.results.size());
    EXPECT_EQ(f.stats.gap_histogram[0], f.stats.corrections);
}

}  // namespace
}  // namespace plumb::core
