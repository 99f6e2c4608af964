// Closed loop on synthetic scans for every layout: convergence, accuracy, removed states
// bit-exact, zero heap allocations after warm-up, and malformed input.
#include "plumb/core/estimator.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>

#include "core/synthetic_rig.hpp"
#include "plumb/core/imu_range.hpp"

// A counting global operator new: the hot path must not allocate after warm-up.
#include "common/counting_new.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

using testing::rig_config;
using testing::SyntheticRig;

struct RunSummary {
    int corrected = 0;
    int not_converged = 0;
    int rejected = 0;
    double final_pos_error_m = 0.0;
    double max_pos_error_m = 0.0;
    Eigen::Vector3d final_error_m = Eigen::Vector3d::Zero();
    NavState first_state;  // right after initialisation
    NavState final_state;
    long allocations_after_warmup = -1;
};

// Feeds IMU at 200 Hz and a scan every 0.1 s for `duration_s`, polling after each event.
RunSummary run(LayoutId layout, double duration_s, int warmup_scans = 30,
               const ProxyConfig& proxy = ProxyConfig{}, const std::string& matcher = "knn") {
    SyntheticRig imu_rig(42);
    SyntheticRig scan_rig(43);
    EstimatorConfig config = rig_config(imu_rig, layout);
    config.proxy = proxy;
    config.map.matcher = matcher;
    Estimator est(config);
    RunSummary out;
    const double t_begin = 1.7e9;  // an absolute epoch, as real stamps are
    const int n_scans = static_cast<int>(duration_s * 10.0);
    std::vector<Scan> scans;
    for (int k = 0; k < n_scans; ++k) {
        scans.push_back(scan_rig.scan(0.1 * k));
        scans.back().start_stamp_s += t_begin;
    }
    std::vector<ImuSample> imu;
    for (int i = 0; i <= static_cast<int>(duration_s * 200.0) + 40; ++i) {
        imu.push_back(imu_rig.imu(0.005 * i));
        imu.back().stamp_s += t_begin;
    }
    std::size_t next_imu = 0;
    bool have_first = false;
    UpdateResult r;
    for (int k = 0; k < n_scans; ++k) {
        const Scan& scan = scans[static_cast<std::size_t>(k)];
        if (k == warmup_scans) g_allocations.store(0);
        // IMU up to the scan's end arrives before the scan's message (as in a bag).
        while (next_imu < imu.size() && imu[next_imu].stamp_s <= scan.end_stamp_s() + 0.006) {
            est.add_imu(imu[next_imu++]);
        }
        if (est.initialized() && !have_first) {
            have_first = true;
            out.first_state = est.state();
        }
        est.add_scan(scan);
        while (est.poll(&r)) {
            if (r.status == ScanStatus::kCorrected) {
                ++out.corrected;
                if (!r.converged) ++out.not_converged;
            } else if (r.status != ScanStatus::kMapInitialized) {
                ++out.rejected;
            }
            // The estimator's world is the gravity-aligned frame it initialised in (yaw 0);
            // the rig starts level with yaw 0, so the two differ by the initial attitude
            // estimate R0 (a biased mean acc tilts it by ~b_a/|g|) and the start position.
            const Eigen::Vector3d gt =
                out.first_state.R_world_imu *
                (imu_rig.position(r.stamp_s - t_begin) - imu_rig.position(0.0));
            const double err = (est.state().pos_world_m - gt).norm();
            out.final_pos_error_m = err;
            out.final_error_m = est.state().pos_world_m - gt;
            out.max_pos_error_m = std::max(out.max_pos_error_m, err);
        }
    }
    out.allocations_after_warmup = static_cast<long>(g_allocations.load());
    out.final_state = est.state();
    return out;
}

class ClosedLoop : public ::testing::TestWithParam<LayoutId> {};

TEST_P(ClosedLoop, ConvergesAndTracksWithinFiveCentimetres) {
    const LayoutId layout = GetParam();
    const RunSummary s = run(layout, 20.0);
    std::printf(
        "%-16s corrected %d, not converged %d, rejected %d, final error %.4f m (%+.4f %+.4f "
        "%+.4f), max %.4f m\n",
        std::string(layout_name(layout)).c_str(), s.corrected, s.not_converged, s.rejected,
        s.final_pos_error_m, s.final_error_m.x(), s.final_error_m.y(), s.final_error_m.z(),
        s.max_pos_error_m);
    EXPECT_GE(s.corrected, 170);
    EXPECT_EQ(s.rejected, 0);
    EXPECT_LE(s.not_converged, s.corrected / 10);
    EXPECT_LT(s.final_pos_error_m, 0.05);
    EXPECT_LT(s.max_pos_error_m, 0.10);
    EXPECT_EQ(s.allocations_after_warmup, 0) << "heap allocations on the hot path";
}

// The maintained-plane matchers (issue 19) close the same loop, allocate nothing per scan
// after warm-up, and repeat bit for bit.
TEST(ClosedLoopMatcher, VoxelPlaneMatchersTrackWithoutAllocating) {
    for (const char* matcher : {"voxel_plane", "voxel_plane_knn"}) {
        SCOPED_TRACE(matcher);
        const RunSummary s = run(LayoutId::kOnline, 20.0, 30, ProxyConfig{}, matcher);
        std::printf(
            "%-16s corrected %d, not converged %d, rejected %d, final error %.4f m, "
            "max %.4f m\n",
            matcher, s.corrected, s.not_converged, s.rejected, s.final_pos_error_m,
            s.max_pos_error_m);
        EXPECT_GE(s.corrected, 170);
        EXPECT_EQ(s.rejected, 0);
        EXPECT_LT(s.final_pos_error_m, 0.05);
        EXPECT_LT(s.max_pos_error_m, 0.10);
        EXPECT_EQ(s.allocations_after_warmup, 0) << "heap allocations on the hot path";
        const RunSummary again = run(LayoutId::kOnline, 20.0, 30, ProxyConfig{}, matcher);
        EXPECT_EQ(again.final_state.pos_world_m, s.final_state.pos_world_m);
        EXPECT_EQ(again.final_state.R_world_imu, s.final_state.R_world_imu);
    }
}

TEST_P(ClosedLoop, RemovedStatesStayBitExactRetainedStatesMove) {
    const LayoutId layout = GetParam();
    const RunSummary s = run(layout, 8.0);
    const bool has_g = layout == LayoutId::kOnline || layout == LayoutId::kFixBa ||
                       layout == LayoutId::kOnlineNoExt || layout == LayoutId::kFixBaNoExt;
    const bool has_ba = layout == LayoutId::kOnline || layout == LayoutId::kFixG ||
                        layout == LayoutId::kOnlineNoExt || layout == LayoutId::kFixGNoExt;
    if (has_g) {
        EXPECT_NE(s.final_state.gravity_world_mps2, s.first_state.gravity_world_mps2);
    } else {
        EXPECT_EQ(s.final_state.gravity_world_mps2, s.first_state.gravity_world_mps2);
    }
    if (has_ba) {
        EXPECT_NE(s.final_state.bias_acc_mps2, s.first_state.bias_acc_mps2);
    } else {
        EXPECT_EQ(s.final_state.bias_acc_mps2, s.first_state.bias_acc_mps2);
    }
    // Online extrinsic estimation is off by default: the extrinsic is bit-exact everywhere.
    EXPECT_EQ(s.final_state.R_imu_lidar, s.first_state.R_imu_lidar);
    EXPECT_EQ(s.final_state.t_imu_lidar_m, s.first_state.t_imu_lidar_m);
    EXPECT_NE(s.final_state.bias_gyr_radps, s.first_state.bias_gyr_radps);
    EXPECT_NEAR(s.final_state.gravity_world_mps2.norm(), SyntheticRig::kGravity, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(AllLayouts, ClosedLoop,
                         ::testing::Values(LayoutId::kOnline, LayoutId::kFixG, LayoutId::kFixBa,
                                           LayoutId::kFixGBa, LayoutId::kOnlineNoExt,
                                           LayoutId::kFixGNoExt, LayoutId::kFixBaNoExt,
                                           LayoutId::kFixGBaNoExt),
                         [](const auto& param_info) {
                             return std::string(layout_name(param_info.param));
                         });

// The study's correction-nulling control: 23D, covariance updated, but g and b_a never
// receive a correction, so they stay bit-exact (unlike the online layout above).
TEST(Proxy, NulledBlocksStayBitExactInTheFullState) {
    ProxyConfig proxy;
    proxy.enabled = true;
    proxy.null_gravity = true;
    proxy.null_bias_acc = true;
    const RunSummary s = run(LayoutId::kOnline, 8.0, 30, proxy);
    EXPECT_EQ(s.final_state.gravity_world_mps2, s.first_state.gravity_world_mps2);
    EXPECT_EQ(s.final_state.bias_acc_mps2, s.first_state.bias_acc_mps2);
    EXPECT_NE(s.final_state.bias_gyr_radps, s.first_state.bias_gyr_radps);
    EXPECT_GE(s.corrected, 60);
    EXPECT_LT(s.final_pos_error_m, 0.05);
    ProxyConfig only_g = proxy;
    only_g.null_bias_acc = false;
    const RunSummary g = run(LayoutId::kOnline, 8.0, 30, only_g);
    EXPECT_EQ(g.final_state.gravity_world_mps2, g.first_state.gravity_world_mps2);
    EXPECT_NE(g.final_state.bias_acc_mps2, g.first_state.bias_acc_mps2);
}

// --- malformed input ---------------------------------------------------------------------

class MalformedInput : public ::testing::Test {
  protected:
    void SetUp() override {
        est_ = std::make_unique<Estimator>(rig_config(rig_, LayoutId::kOnline));
        // 1.2 s of static IMU initialises; then two scans build and correct the map.
        for (int i = 0; i <= 300; ++i) est_->add_imu(rig_.imu(0.005 * i));
        ASSERT_TRUE(est_->initialized());
        UpdateResult r;
        ASSERT_EQ(est_->add_scan(rig_.scan(1.2)), ScanQueueStatus::kQueued);
        ASSERT_TRUE(est_->poll(&r));
        EXPECT_EQ(r.status, ScanStatus::kMapInitialized);
        for (int i = 301; i <= 320; ++i) est_->add_imu(rig_.imu(0.005 * i));
        ASSERT_EQ(est_->add_scan(rig_.scan(1.3)), ScanQueueStatus::kQueued);
        ASSERT_TRUE(est_->poll(&r));
        EXPECT_EQ(r.status, ScanStatus::kCorrected);
        next_imu_ = 321;
    }

    void feed_imu_until(double t) {
        while (0.005 * next_imu_ <= t) est_->add_imu(rig_.imu(0.005 * next_imu_++));
    }

    bool state_finite() const {
        const NavState& x = est_->state();
        return x.pos_world_m.allFinite() && x.R_world_imu.allFinite() &&
               x.vel_world_mps.allFinite() && est_->covariance_full().allFinite();
    }

    SyntheticRig rig_;
    std::unique_ptr<Estimator> est_;
    int next_imu_ = 0;
};

TEST_F(MalformedInput, NanAndInfPointsAreDroppedAndFlagged) {
    Scan scan = rig_.scan(1.4);
    for (std::size_t i = 0; i < scan.points.size(); i += 7) {
        scan.points[i].x_m = std::numeric_limits<float>::quiet_NaN();
    }
    scan.points[3].z_m = std::numeric_limits<float>::infinity();
    feed_imu_until(1.52);
    ASSERT_EQ(est_->add_scan(scan), ScanQueueStatus::kQueued);
    UpdateResult r;
    ASSERT_TRUE(est_->poll(&r));
    EXPECT_TRUE(r.flags & kFlagNonFinitePointsDropped);
    EXPECT_LT(r.points_used, r.points_in);
    EXPECT_EQ(r.status, ScanStatus::kCorrected);
    EXPECT_TRUE(state_finite());
}

TEST_F(MalformedInput, AllNanScanIsRejectedAndStateStaysUsable) {
    Scan scan = rig_.scan(1.4);
    for (auto& p : scan.points) p.y_m = std::numeric_limits<float>::quiet_NaN();
    feed_imu_until(1.52);
    ASSERT_EQ(est_->add_scan(scan), ScanQueueStatus::kQueued);
    UpdateResult r;
    ASSERT_TRUE(est_->poll(&r));
    EXPECT_EQ(r.status, ScanStatus::kRejectedNoPoints);
    EXPECT_TRUE(state_finite());
    // The next good scan corrects again.
    feed_imu_until(1.62);
    ASSERT_EQ(est_->add_scan(rig_.scan(1.5)), ScanQueueStatus::kQueued);
    ASSERT_TRUE(est_->poll(&r));
    EXPECT_EQ(r.status, ScanStatus::kCorrected);
}

TEST_F(MalformedInput, EmptyScanAndScanWithoutPointTime) {
    Scan empty;
    empty.start_stamp_s = 1.4;
    EXPECT_EQ(est_->add_scan(empty), ScanQueueStatus::kRejectedEmpty);
    Scan no_time = rig_.scan(1.4);
    no_time.has_point_time = false;
    EXPECT_EQ(est_->add_scan(no_time), ScanQueueStatus::kRejectedNoPointTime);
    EXPECT_EQ(est_->pending_scans(), 0U);
    EXPECT_TRUE(state_finite());
}

TEST_F(MalformedInput, NonIncreasingAndNonFiniteImuAreRejected) {
    feed_imu_until(1.45);
    ImuSample dup = rig_.imu(0.005 * (next_imu_ - 1));
    EXPECT_EQ(est_->add_imu(dup), ImuStatus::kRejectedTimeNotIncreasing);
    ImuSample back = rig_.imu(1.0);
    EXPECT_EQ(est_->add_imu(back), ImuStatus::kRejectedTimeNotIncreasing);
    ImuSample bad = rig_.imu(0.005 * next_imu_);
    bad.acc_mps2.x() = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(est_->add_imu(bad), ImuStatus::kRejectedNonFinite);
    feed_imu_until(1.52);
    ASSERT_EQ(est_->add_scan(rig_.scan(1.4)), ScanQueueStatus::kQueued);
    UpdateResult r;
    ASSERT_TRUE(est_->poll(&r));
    EXPECT_EQ(r.status, ScanStatus::kCorrected);
    EXPECT_TRUE(state_finite());
}

TEST_F(MalformedInput, ImuBeyondTheSensorRangeIsRejected) {
    feed_imu_until(1.45);
    // One axis beyond the configured range (70 rad/s, 2500 m/s^2 by default) refuses the sample;
    // the stream goes on with the next one and the scan still corrects.
    ImuSample huge_acc = rig_.imu(0.005 * next_imu_);
    huge_acc.acc_mps2.z() = 1e30;
    EXPECT_EQ(est_->add_imu(huge_acc), ImuStatus::kRejectedOutOfRange);
    ImuSample huge_gyr = rig_.imu(0.005 * next_imu_);
    huge_gyr.gyr_radps.y() = -71.0;
    EXPECT_EQ(est_->add_imu(huge_gyr), ImuStatus::kRejectedOutOfRange);
    ImuSample at_limit = rig_.imu(0.005 * next_imu_++);
    at_limit.gyr_radps.y() = 0.1;
    EXPECT_EQ(est_->add_imu(at_limit), ImuStatus::kAccepted);
    EXPECT_STREQ(to_string(ImuStatus::kRejectedOutOfRange), "imu_out_of_range");
    feed_imu_until(1.52);
    ASSERT_EQ(est_->add_scan(rig_.scan(1.4)), ScanQueueStatus::kQueued);
    UpdateResult r;
    ASSERT_TRUE(est_->poll(&r));
    EXPECT_EQ(r.status, ScanStatus::kCorrected);
    EXPECT_FALSE(r.reset);
    EXPECT_TRUE(state_finite());
}

// The range check both estimators call (core/imu_range.hpp): each axis against its limit, the
// accelerometer after the g-unit scale, a value at the limit inside.
TEST(ImuRange, EachAxisAgainstItsLimitAfterTheAccScale) {
    EstimatorConfig c;
    c.imu_max_gyr_radps = 10.0;
    c.imu_max_acc_mps2 = 100.0;
    ImuSample s;
    s.gyr_radps = Eigen::Vector3d(0.0, -10.0, 1.0);
    s.acc_mps2 = Eigen::Vector3d(0.0, 0.0, 100.0);
    EXPECT_TRUE(plumb::core::imu_within_range(s, 1.0, c));
    s.gyr_radps.y() = -10.001;
    EXPECT_FALSE(plumb::core::imu_within_range(s, 1.0, c));
    s.gyr_radps.y() = 0.0;
    s.acc_mps2.x() = -100.5;
    EXPECT_FALSE(plumb::core::imu_within_range(s, 1.0, c));
    // 11 g in g units is 107.9 m/s^2 after the 9.809 scale: beyond; 10 g (98.09) is not.
    s.acc_mps2 = Eigen::Vector3d(0.0, 0.0, 11.0);
    EXPECT_TRUE(plumb::core::imu_within_range(s, 1.0, c));
    EXPECT_FALSE(plumb::core::imu_within_range(s, 9.809, c));
    s.acc_mps2.z() = 10.0;
    EXPECT_TRUE(plumb::core::imu_within_range(s, 9.809, c));
}

TEST_F(MalformedInput, ScanGoingBackInTimeIsRejected) {
    EXPECT_EQ(est_->add_scan(rig_.scan(1.25)), ScanQueueStatus::kRejectedTimeBackwards);
}

TEST_F(MalformedInput, YawFallbackDeskewsScansWithoutTimeWhenConfigured) {
    EstimatorConfig c = rig_config(rig_, LayoutId::kOnline);
    c.deskew_yaw_fallback = true;
    Estimator est(c);
    SyntheticRig rig;
    for (int i = 0; i <= 300; ++i) est.add_imu(rig.imu(0.005 * i));
    UpdateResult r;
    for (int k = 0; k < 5; ++k) {
        Scan s = rig.scan(1.2 + 0.1 * k);
        for (auto& p : s.points) p.time_s = 0.0F;
        s.has_point_time = false;
        s.duration_s = 0.0;
        for (int i = 301 + 20 * k; i <= 320 + 20 * k; ++i) est.add_imu(rig.imu(0.005 * i));
        ASSERT_EQ(est.add_scan(s), ScanQueueStatus::kQueued);
        ASSERT_TRUE(est.poll(&r));
        EXPECT_TRUE(r.flags & kFlagNoDeskew);
    }
    EXPECT_EQ(r.status, ScanStatus::kCorrected);
}

TEST(Initialization, DetectsGUnitsAndMotion) {
    SyntheticRig rig(1, false);
    EstimatorConfig c = rig_config(rig, LayoutId::kOnline);
    Estimator est(c);
    for (int i = 0; i <= 250; ++i) {
        ImuSample s = rig.imu(0.005 * i);
        s.acc_mps2 /= SyntheticRig::kGravity;
        est.add_imu(s);
    }
    ASSERT_TRUE(est.initialized());
    EXPECT_TRUE(est.init_report().g_units);
    EXPECT_NEAR(est.init_report().acc_scale, SyntheticRig::kGravity, 1e-12);
    EXPECT_NEAR(est.state().gravity_world_mps2.z(), -SyntheticRig::kGravity, 1e-12);
    EXPECT_LT((est.state().bias_gyr_radps - rig.bias_gyr).norm(), 1e-9);

    // Moving from t0 (turning at 0.5 rad/s with 5 Hz vibration): windows are rejected as
    // moving until give_up_s, then it initialises anyway and says so.
    c.init.give_up_s = 5.0;
    Estimator moving(c);
    for (int i = 0; i <= 1400 && !moving.initialized(); ++i) {
        const double t = 0.005 * i;
        ImuSample s = rig.imu(t);
        s.gyr_radps.z() += 0.5;
        s.acc_mps2.x() += 0.8 * std::sin(2.0 * M_PI * 5.0 * t);
        moving.add_imu(s);
    }
    ASSERT_TRUE(moving.initialized());
    EXPECT_EQ(moving.init_report().state, InitState::kReadyGaveUp);
    EXPECT_GE(moving.init_report().moving_windows, 3);
}

}  // namespace
}  // namespace plumb::core
