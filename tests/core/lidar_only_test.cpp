// The IMU-free layout (lidar_only): its slice table, the constant-velocity transition against a
// numerical perturbation, the integrated process noise, and the estimator run on the synthetic
// rig's scans with no IMU at all (initialisation at the first scan, accuracy, no allocation).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/synthetic_rig.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/core/motion_prior.hpp"

// A counting global operator new: the hot path must not allocate after warm-up.
#include "common/counting_new.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

using L = LayoutLidarOnly;
using testing::rig_config;
using testing::SyntheticRig;

TEST(LidarOnlyLayout, SliceTableNameAndDimension) {
    EXPECT_EQ(L::kDim, 12);
    EXPECT_EQ(L::kSlices[static_cast<int>(Block::kAngVel)].index, 9);
    EXPECT_EQ(L::kSlices[static_cast<int>(Block::kBiasGyr)].index, -1);
    EXPECT_EQ(L::kSlices[static_cast<int>(Block::kGravity)].index, -1);
    EXPECT_EQ(LayoutOnline::kSlices[static_cast<int>(Block::kAngVel)].index, -1);
    LayoutId id = LayoutId::kOnline;
    ASSERT_TRUE(parse_layout("lidar_only", &id));
    EXPECT_EQ(id, LayoutId::kLidarOnly);
    EXPECT_EQ(layout_dim(id), 12);
    EXPECT_FALSE(layout_uses_imu(id));
    EXPECT_TRUE(layout_uses_imu(LayoutId::kFixGBaNoExt));
}

NavState moving_state() {
    NavState x;
    x.pos_world_m = Eigen::Vector3d(1.0, -2.0, 0.5);
    x.R_world_imu = so3_exp(Eigen::Vector3d(0.1, -0.3, 0.7));
    x.vel_world_mps = Eigen::Vector3d(8.0, 0.5, -0.2);
    x.angvel_imu_radps = Eigen::Vector3d(0.05, -0.1, 0.4);
    return x;
}

// F by perturbation (manif-style): propagate x ⊞ eps e_i and x, difference in the tangent.
TEST(LidarOnlyLayout, TransitionMatchesPerturbation) {
    const double dt = 0.1;
    const NavState x = moving_state();
    NavState y = x;
    propagate_cv_mean(dt, &y);
    const Cov<L> f = cv_transition<L>(dt, x);
    const double eps = 1e-6;
    for (int i = 0; i < L::kDim; ++i) {
        Tangent<L> d = Tangent<L>::Zero();
        d(i) = eps;
        NavState xp = boxplus<L>(x, d);
        propagate_cv_mean(dt, &xp);
        const Tangent<L> col = boxminus<L>(xp, y) / eps;
        EXPECT_LT((col - f.col(i)).norm(), 1e-5) << "column " << i;
    }
}

// From P = 0 one step adds exactly the white-acceleration noise over dt.
TEST(LidarOnlyLayout, ProcessNoiseIsTheIntegratedWhiteAcceleration) {
    const double dt = 0.1;
    MotionPriorConfig q;
    q.acc_psd = 2.0;
    q.ang_acc_psd = 0.3;
    Cov<L> p = Cov<L>::Zero();
    propagate_cv_covariance<L>(dt, moving_state(), q, &p);
    EXPECT_NEAR(p(L::kVel, L::kVel), 2.0 * dt, 1e-15);
    EXPECT_NEAR(p(L::kPos, L::kPos), 2.0 * dt * dt * dt / 3.0, 1e-15);
    EXPECT_NEAR(p(L::kPos, L::kVel), 2.0 * 0.5 * dt * dt, 1e-15);
    EXPECT_NEAR(p(L::kAngVel + 2, L::kAngVel + 2), 0.3 * dt, 1e-15);
    EXPECT_NEAR(p(L::kRot + 1, L::kAngVel + 1), 0.3 * 0.5 * dt * dt, 1e-15);
    EXPECT_EQ(p(L::kPos, L::kRot), 0.0);
    // The mean: p += v dt, R = R Exp(w dt), v and w unchanged.
    NavState x = moving_state();
    propagate_cv_mean(dt, &x);
    EXPECT_LT(
        (x.pos_world_m - (moving_state().pos_world_m + dt * moving_state().vel_world_mps)).norm(),
        1e-12);
    EXPECT_EQ(x.vel_world_mps, moving_state().vel_world_mps);
    EXPECT_EQ(x.angvel_imu_radps, moving_state().angvel_imu_radps);
}

struct CvRun {
    int corrected = 0;
    int other = 0;
    double max_pos_error_m = 0.0;
    double max_rot_error_deg = 0.0;
    double final_vel_error_mps = 0.0;
    long allocations_after_warmup = -1;
    bool imu_refused = false;
};

// Scans only, every 0.1 s; the estimator's world is the body (IMU) frame at the first scan's
// end, so the truth it is compared with is the rig's motion relative to that pose (the rig
// stands still then: its pose at t = 0).
CvRun run_without_imu(double duration_s, int warmup_scans = 20) {
    SyntheticRig scan_rig(43);
    EstimatorConfig config = rig_config(scan_rig, LayoutId::kLidarOnly);
    Estimator est(config);
    CvRun out;
    const double t_begin = 1.7e9;
    const int n_scans = static_cast<int>(duration_s * 10.0);
    std::vector<Scan> scans;
    for (int k = 0; k < n_scans; ++k) {
        scans.push_back(scan_rig.scan(0.1 * k));
        scans.back().start_stamp_s += t_begin;
    }
    ImuSample imu;
    imu.stamp_s = t_begin;
    out.imu_refused = est.add_imu(imu) == ImuStatus::kRejectedNotUsed;
    const Eigen::Matrix3d r0 = scan_rig.rotation(0.0);
    const Eigen::Vector3d p0 = scan_rig.position(0.0);
    UpdateResult r;
    for (int k = 0; k < n_scans; ++k) {
        if (k == warmup_scans) g_allocations.store(0);
        EXPECT_NE(est.add_scan(scans[static_cast<std::size_t>(k)]),
                  ScanQueueStatus::kRejectedNotInitialized);
        while (est.poll(&r)) {
            if (r.status == ScanStatus::kCorrected) {
                ++out.corrected;
            } else if (r.status != ScanStatus::kMapInitialized) {
                ++out.other;
            }
            const double t = r.stamp_s - t_begin;
            const Eigen::Vector3d p_true = r0.transpose() * (scan_rig.position(t) - p0);
            const Eigen::Matrix3d R_true = r0.transpose() * scan_rig.rotation(t);
            const NavState& x = est.state();
            out.max_pos_error_m = std::max(out.max_pos_error_m, (x.pos_world_m - p_true).norm());
            const double rot_deg =
                so3_log(R_true.transpose() * x.R_world_imu).norm() * 180.0 / M_PI;
            out.max_rot_error_deg = std::max(out.max_rot_error_deg, rot_deg);
            constexpr double h = 1e-4;
            const Eigen::Vector3d v_true =
                r0.transpose() * (scan_rig.position(t + h) - scan_rig.position(t - h)) / (2 * h);
            out.final_vel_error_mps = (x.vel_world_mps - v_true).norm();
        }
    }
    out.allocations_after_warmup = static_cast<long>(g_allocations.load());
    return out;
}

TEST(LidarOnlyEstimator, TracksTheRigWithoutImu) {
    const CvRun s = run_without_imu(8.0);
    std::printf(
        "lidar_only: corrected %d, other %d, max position error %.4f m, max rotation error "
        "%.4f deg, final velocity error %.4f m/s\n",
        s.corrected, s.other, s.max_pos_error_m, s.max_rot_error_deg, s.final_vel_error_mps);
    EXPECT_TRUE(s.imu_refused);
    EXPECT_EQ(s.corrected, 79);  // 80 scans: the first builds the map
    EXPECT_EQ(s.other, 0);
    // Scan-to-map registration alone, with the constant-velocity prior through the rig's
    // accelerations: measured 0.108 m and 1.21 deg at worst (while the rig starts to move,
    // whatever the prior's noise), 0.075 m/s at the end. The IMU layouts' closed loop allows
    // 0.10 m at worst with the gyro and accelerometer.
    EXPECT_LT(s.max_pos_error_m, 0.15);
    EXPECT_LT(s.max_rot_error_deg, 1.5);
    EXPECT_LT(s.final_vel_error_mps, 0.1);
    EXPECT_EQ(s.allocations_after_warmup, 0) << "heap allocations on the hot path";
}

TEST(LidarOnlyEstimator, InitialisesAtTheFirstScanWithZeroMotion) {
    SyntheticRig rig(43);
    Estimator est(rig_config(rig, LayoutId::kLidarOnly));
    EXPECT_FALSE(est.initialized());
    EXPECT_FALSE(est.uses_imu());
    Scan scan = rig.scan(0.0);
    scan.start_stamp_s = 100.0;
    ASSERT_EQ(est.add_scan(scan), ScanQueueStatus::kQueued);
    EXPECT_TRUE(est.initialized());
    EXPECT_EQ(est.init_report().state, InitState::kReady);
    EXPECT_EQ(est.init_report().stamp_s, scan.end_stamp_s());
    EXPECT_EQ(est.init_report().samples, 0);
    EXPECT_EQ(est.state().vel_world_mps, Eigen::Vector3d::Zero());
    EXPECT_EQ(est.state().angvel_imu_radps, Eigen::Vector3d::Zero());
    EXPECT_EQ(est.state().R_world_imu, Eigen::Matrix3d::Identity());
    EXPECT_EQ(est.angular_velocity_covariance()(0, 0), est.config().motion_prior.init_angvel_cov);
    // Processed at once: there is no IMU to wait for.
    UpdateResult r;
    ASSERT_TRUE(est.poll(&r));
    EXPECT_EQ(r.status, ScanStatus::kMapInitialized);
    EXPECT_EQ(r.dim, 12);
    EXPECT_EQ(est.health().bits & kHealthNotInitialized, 0U);
}

}  // namespace
}  // namespace plumb::core
