// The study's initial-state perturbations and IMU weighting (issue 6): the tilt of g0 (angle,
// magnitude, axis handling), the coupled b_a that preserves g - R b_a, the constants of the
// layouts that fix g or b_a, bit-identity at zero angle, the InitReport record, and the exact
// scaling of the filter's Q.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/synthetic_rig.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/initializer.hpp"

namespace plumb::core {
namespace {

constexpr double kDeg = M_PI / 180.0;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

InitConfig tilt(double deg, const Eigen::Vector3d& axis, bool coupled) {
    InitConfig c;
    c.gravity_error_deg = deg;
    c.gravity_error_axis = axis;
    c.coupled_bias_acc = coupled;
    return c;
}

TEST(InitPerturbation, TiltsByTheConfiguredAngleAndKeepsTheMagnitude) {
    const Eigen::Vector3d g0(0.0, 0.0, -9.809);
    const Eigen::Matrix3d r0 = so3_exp(Eigen::Vector3d(0.02, -0.01, 0.0));
    for (const double deg : {0.5, 1.0, 2.0, -2.0, 30.0}) {
        const InitPerturbation p = perturb_initial_gravity(
            tilt(deg, Eigen::Vector3d(2.0, 0.0, 0.0), false), r0, g0, Eigen::Vector3d::Zero());
        EXPECT_TRUE(p.applied);
        EXPECT_NEAR(angle_deg(p.gravity0_world_mps2, p.gravity1_world_mps2), std::abs(deg), 1e-12);
        EXPECT_NEAR(p.angle_deg, std::abs(deg), 1e-12);
        EXPECT_NEAR(p.gravity1_world_mps2.norm(), g0.norm(), 1e-12);
        EXPECT_EQ(p.axis_world, Eigen::Vector3d::UnitX());  // normalised
        EXPECT_FALSE(p.axis_replaced);
        // About +x, a positive angle turns -z toward +y.
        EXPECT_EQ(p.gravity1_world_mps2.y() > 0.0, deg > 0.0);
        EXPECT_EQ(p.bias_acc1_mps2, Eigen::Vector3d::Zero());  // not coupled
    }
}

TEST(InitPerturbation, AxisPartAlongGravityIsIgnoredForAnyG0) {
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int k = 0; k < 50; ++k) {
        const Eigen::Vector3d g0 = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized() * 9.809;
        const Eigen::Vector3d axis(n(rng), n(rng), n(rng));
        const InitPerturbation p = perturb_initial_gravity(
            tilt(1.5, axis, false), Eigen::Matrix3d::Identity(), g0, Eigen::Vector3d::Zero());
        EXPECT_NEAR(angle_deg(g0, p.gravity1_world_mps2), 1.5, 1e-10);
        EXPECT_NEAR(p.gravity1_world_mps2.norm(), 9.809, 1e-12);
        EXPECT_NEAR(p.axis_world.dot(g0), 0.0, 1e-12);
        EXPECT_NEAR(p.axis_world.norm(), 1.0, 1e-15);
    }
    // An axis along g0 cannot tilt it: a tangent axis is used, and the report says so.
    const Eigen::Vector3d g0(0.0, 0.0, -9.809);
    const InitPerturbation p =
        perturb_initial_gravity(tilt(1.0, Eigen::Vector3d(0.0, 0.0, 1.0), false),
                                Eigen::Matrix3d::Identity(), g0, Eigen::Vector3d::Zero());
    EXPECT_TRUE(p.axis_replaced);
    EXPECT_NEAR(angle_deg(g0, p.gravity1_world_mps2), 1.0, 1e-12);
}

TEST(InitPerturbation, CoupledBiasPreservesTheAccelerationForAnyMeasurement) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int k = 0; k < 20; ++k) {
        const Eigen::Matrix3d r0 = so3_exp(Eigen::Vector3d(n(rng), n(rng), n(rng)));
        const Eigen::Vector3d g0 =
            Eigen::Vector3d(0.1 * n(rng), 0.1 * n(rng), -1.0).normalized() * 9.809;
        const Eigen::Vector3d ba0(0.03 * n(rng), 0.03 * n(rng), 0.03 * n(rng));
        const InitPerturbation p = perturb_initial_gravity(
            tilt(2.0, Eigen::Vector3d(n(rng), n(rng), 0.0), true), r0, g0, ba0);
        ASSERT_TRUE(p.applied);
        EXPECT_TRUE(p.coupled_bias_acc);
        EXPECT_EQ(p.bias_acc0_mps2, ba0);
        // |b_a1 - b_a0| = |g1 - g0| = 2 |g| sin(1 deg) ~ 0.34 m/s^2.
        EXPECT_NEAR((p.bias_acc1_mps2 - ba0).norm(), 2.0 * 9.809 * std::sin(1.0 * kDeg), 1e-12);
        for (int j = 0; j < 10; ++j) {
            const Eigen::Vector3d a = 10.0 * Eigen::Vector3d(n(rng), n(rng), n(rng));
            const Eigen::Vector3d before = r0 * (a - ba0) + g0;
            const Eigen::Vector3d after = r0 * (a - p.bias_acc1_mps2) + p.gravity1_world_mps2;
            EXPECT_LT((after - before).cwiseAbs().maxCoeff(), 1e-12);
        }
    }
}

TEST(InitPerturbation, ZeroAngleTouchesNothing) {
    const Eigen::Vector3d g0(0.1, -0.2, -9.8);
    const Eigen::Vector3d ba0(0.01, 0.02, 0.03);
    const InitPerturbation p =
        perturb_initial_gravity(tilt(0.0, Eigen::Vector3d(0.0, 1.0, 0.0), true),
                                so3_exp(Eigen::Vector3d(0.1, 0.2, 0.3)), g0, ba0);
    EXPECT_FALSE(p.applied);
    EXPECT_EQ(p.gravity1_world_mps2, g0);
    EXPECT_EQ(p.bias_acc1_mps2, ba0);
    EXPECT_EQ(p.angle_deg, 0.0);
}

// --- through the estimator ---------------------------------------------------------------

using testing::rig_config;
using testing::SyntheticRig;

struct Trace {
    InitReport init;
    NavState first;  // right after initialisation
    std::vector<NavState> states;
    std::vector<Eigen::Matrix<double, 23, 23>> covariances;
};

Trace run(const EstimatorConfig& config, double duration_s) {
    SyntheticRig imu_rig(42);
    SyntheticRig scan_rig(43);
    Estimator est(config);
    Trace out;
    std::size_t i = 0;
    UpdateResult r;
    bool have_first = false;
    for (int k = 0; k < static_cast<int>(duration_s * 10.0); ++k) {
        const Scan scan = scan_rig.scan(0.1 * k);
        for (; 0.005 * static_cast<double>(i) <= scan.end_stamp_s() + 0.006; ++i) {
            est.add_imu(imu_rig.imu(0.005 * static_cast<double>(i)));
            if (est.initialized() && !have_first) {
                have_first = true;
                out.first = est.state();
            }
        }
        est.add_scan(scan);
        while (est.poll(&r)) {
            out.states.push_back(est.state());
            out.covariances.push_back(est.covariance_full());
        }
    }
    out.init = est.init_report();
    return out;
}

void expect_identical(const Trace& a, const Trace& b) {
    ASSERT_EQ(a.states.size(), b.states.size());
    ASSERT_GE(a.states.size(), 20U);
    for (std::size_t k = 0; k < a.states.size(); ++k) {
        EXPECT_EQ(a.states[k].pos_world_m, b.states[k].pos_world_m) << "scan " << k;
        EXPECT_EQ(a.states[k].R_world_imu, b.states[k].R_world_imu) << "scan " << k;
        EXPECT_EQ(a.states[k].gravity_world_mps2, b.states[k].gravity_world_mps2) << k;
        EXPECT_EQ(a.states[k].bias_acc_mps2, b.states[k].bias_acc_mps2) << "scan " << k;
        EXPECT_EQ(a.covariances[k], b.covariances[k]) << "scan " << k;
    }
}

TEST(InitPerturbationEstimator, ZeroAngleIsBitIdenticalToNoPerturbation) {
    const EstimatorConfig base = rig_config(LayoutId::kOnline);
    EstimatorConfig zero = base;
    zero.init.gravity_error_deg = 0.0;
    zero.init.gravity_error_axis = Eigen::Vector3d(0.3, 0.7, 0.1);
    zero.init.coupled_bias_acc = true;
    const Trace a = run(base, 3.0);
    const Trace b = run(zero, 3.0);
    expect_identical(a, b);
    EXPECT_FALSE(b.init.perturbation.applied);
    EXPECT_EQ(b.init.perturbation.gravity1_world_mps2, b.first.gravity_world_mps2);
}

TEST(InitPerturbationEstimator, InitialStateCarriesTheTiltAndTheReportRecordsIt) {
    for (const LayoutId layout :
         {LayoutId::kOnline, LayoutId::kFixG, LayoutId::kFixBa, LayoutId::kFixGBa}) {
        EstimatorConfig c = rig_config(layout);
        c.init.gravity_error_deg = 1.0;
        c.init.gravity_error_axis = Eigen::Vector3d(0.0, 1.0, 0.0);
        c.init.coupled_bias_acc = true;
        c.bias_acc0_mps2 = Eigen::Vector3d(0.01, 0.0, -0.02);
        const Trace t = run(c, 3.0);
        const InitPerturbation& p = t.init.perturbation;
        SCOPED_TRACE(std::string(layout_name(layout)));
        ASSERT_TRUE(p.applied);
        EXPECT_EQ(p.gravity_error_deg, 1.0);
        EXPECT_NEAR(p.angle_deg, 1.0, 1e-12);
        EXPECT_EQ(p.axis_world, Eigen::Vector3d::UnitY());
        // Gravity-aligned world: g0 is straight down; the state starts from g1 and b_a1.
        EXPECT_EQ(p.gravity0_world_mps2, Eigen::Vector3d(0.0, 0.0, -SyntheticRig::kGravity));
        EXPECT_EQ(t.first.gravity_world_mps2, p.gravity1_world_mps2);
        EXPECT_EQ(t.first.bias_acc_mps2, p.bias_acc1_mps2);
        EXPECT_EQ(p.bias_acc0_mps2, c.bias_acc0_mps2);
        const Eigen::Vector3d preserved =
            t.first.R_world_imu * (t.init.mean_acc_mps2 - p.bias_acc1_mps2) + p.gravity1_world_mps2;
        const Eigen::Vector3d original =
            t.first.R_world_imu * (t.init.mean_acc_mps2 - p.bias_acc0_mps2) + p.gravity0_world_mps2;
        EXPECT_LT((preserved - original).norm(), 1e-12);
        // Layouts that fix g or b_a keep the perturbed value as their constant, bit-exact.
        const bool has_g = layout == LayoutId::kOnline || layout == LayoutId::kFixBa;
        const bool has_ba = layout == LayoutId::kOnline || layout == LayoutId::kFixG;
        if (has_g) {
            EXPECT_NE(t.states.back().gravity_world_mps2, p.gravity1_world_mps2);
        } else {
            EXPECT_EQ(t.states.back().gravity_world_mps2, p.gravity1_world_mps2);
        }
        if (!has_ba) {
            EXPECT_EQ(t.states.back().bias_acc_mps2, p.bias_acc1_mps2);
        }
    }
}

// --- IMU weighting -----------------------------------------------------------------------

TEST(ImuWeighting, EffectiveNoiseScalesExactlyAndRunsMatchPreScaledCovariances) {
    EstimatorConfig scaled = rig_config(LayoutId::kOnline);
    scaled.imu_noise_scale = 4.0;
    scaled.bias_walk_scale = 0.25;
    const Estimator est(scaled);
    const ImuNoiseConfig& q = est.effective_noise();
    const ImuNoiseConfig raw;
    EXPECT_EQ(q.gyr_cov, raw.gyr_cov * 4.0);
    EXPECT_EQ(q.acc_cov, raw.acc_cov * 4.0);
    EXPECT_EQ(q.b_gyr_cov, raw.b_gyr_cov * 0.25);
    EXPECT_EQ(q.b_acc_cov, raw.b_acc_cov * 0.25);
    // The same run as with the covariances multiplied in the config (powers of two: exact).
    EstimatorConfig premultiplied = rig_config(LayoutId::kOnline);
    premultiplied.noise.gyr_cov *= 4.0;
    premultiplied.noise.acc_cov *= 4.0;
    premultiplied.noise.b_gyr_cov *= 0.25;
    premultiplied.noise.b_acc_cov *= 0.25;
    expect_identical(run(scaled, 3.0), run(premultiplied, 3.0));
}

TEST(ImuWeighting, QOfOnePropagationStepScalesExactly) {
    // From P = 0 one step leaves P = F_w Q F_w^T dt^2: each diagonal block is its covariance
    // times dt^2, so scaling the covariance scales that block by the same factor.
    ImuStep step;
    step.dt_s = 0.005;
    step.acc_mps2 = Eigen::Vector3d(0.1, -0.2, 9.8);
    step.gyr_radps = Eigen::Vector3d(0.01, 0.02, -0.03);
    const NavState x;
    for (const double s : {0.01, 0.1, 3.0, 10.0}) {
        EstimatorConfig c;
        c.imu_noise_scale = s;
        c.bias_walk_scale = 2.0 * s;
        const Estimator est(c);
        Cov<LayoutOnline> p = Cov<LayoutOnline>::Zero();
        propagate_covariance<LayoutOnline>(step, x, est.effective_noise(), &p);
        Cov<LayoutOnline> p1 = Cov<LayoutOnline>::Zero();
        propagate_covariance<LayoutOnline>(step, x, ImuNoiseConfig{}, &p1);
        const double dt2 = step.dt_s * step.dt_s;
        using L = LayoutOnline;
        for (int i = 0; i < 3; ++i) {
            EXPECT_DOUBLE_EQ(p(L::kRot + i, L::kRot + i), s * p1(L::kRot + i, L::kRot + i));
            EXPECT_DOUBLE_EQ(p(L::kVel + i, L::kVel + i), s * p1(L::kVel + i, L::kVel + i));
            EXPECT_DOUBLE_EQ(p(L::kBiasGyr + i, L::kBiasGyr + i),
                             2.0 * s * p1(L::kBiasGyr + i, L::kBiasGyr + i));
            EXPECT_DOUBLE_EQ(p(L::kBiasAcc + i, L::kBiasAcc + i),
                             2.0 * s * ImuNoiseConfig{}.b_acc_cov * dt2);
        }
        const Eigen::Matrix2d p_gg = p.block<2, 2>(L::kGravity, L::kGravity);
        EXPECT_EQ(p_gg, Eigen::Matrix2d::Zero());
    }
}

}  // namespace
}  // namespace plumb::core
