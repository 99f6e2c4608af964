// The initial covariance follows the start: a window that came to rest gets the FAST-LIO2-like
// priors; one that never did (give_up_s, a dynamic start) gets the wide velocity and narrow
// b_a priors, so the unknown initial speed is not pushed into the accelerometer bias.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "plumb/core/estimator.hpp"

namespace plumb::core {
namespace {

// Full-order error-state indices (DESIGN.md §2): v 12-14, b_a 18-20.
constexpr int kVelIndex = 12;
constexpr int kBiasAccIndex = 18;

EstimatorConfig config_for(LayoutId layout) {
    EstimatorConfig c;
    c.layout = layout;
    c.init.window_s = 0.5;
    c.init.give_up_s = 2.0;
    c.max_scan_points = 1000;
    c.map.capacity_voxels = 1000;
    return c;
}

// 200 Hz IMU at rest (gravity only) with acc noise of `acc_std_mps2` per axis, until the
// estimator initialises; returns the time it took.
double feed_until_initialised(Estimator* e, double acc_std_mps2) {
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, acc_std_mps2);
    for (int i = 0; i < 4000; ++i) {
        ImuSample s;
        s.stamp_s = 100.0 + 0.005 * i;
        s.acc_mps2 = Eigen::Vector3d(noise(rng), noise(rng), 9.809 + noise(rng));
        e->add_imu(s);
        if (e->initialized()) return s.stamp_s - 100.0;
    }
    return -1.0;
}

TEST(InitCovariance, StaticStartUsesTheStaticPriors) {
    for (LayoutId layout : {LayoutId::kOnline, LayoutId::kFixG}) {
        const EstimatorConfig c = config_for(layout);
        Estimator e(c);
        const double t = feed_until_initialised(&e, 0.01);
        ASSERT_GT(t, 0.0);
        EXPECT_LT(t, 0.6);  // the first window was at rest
        EXPECT_EQ(e.init_report().state, InitState::kReady);
        const auto p = e.covariance_full();
        EXPECT_DOUBLE_EQ(p(kVelIndex, kVelIndex), c.init_vel_cov);
        EXPECT_DOUBLE_EQ(p(kBiasAccIndex, kBiasAccIndex), c.init_bias_acc_cov);
    }
}

TEST(InitCovariance, MovingStartUsesTheMovingPriors) {
    for (LayoutId layout : {LayoutId::kOnline, LayoutId::kFixG}) {
        EstimatorConfig c = config_for(layout);
        c.init_moving_vel_cov = 64.0;
        c.init_moving_bias_acc_cov = 4e-4;
        Estimator e(c);
        const double t = feed_until_initialised(&e, 1.0);  // never below max_acc_std
        ASSERT_GT(t, 0.0);
        EXPECT_GE(t, c.init.give_up_s);
        EXPECT_EQ(e.init_report().state, InitState::kReadyGaveUp);
        const auto p = e.covariance_full();
        for (int i = 0; i < 3; ++i) {
            EXPECT_DOUBLE_EQ(p(kVelIndex + i, kVelIndex + i), 64.0);
            EXPECT_DOUBLE_EQ(p(kBiasAccIndex + i, kBiasAccIndex + i), 4e-4);
        }
    }
    // A layout without b_a has no b_a block to widen or narrow.
    EstimatorConfig c = config_for(LayoutId::kFixBa);
    Estimator e(c);
    ASSERT_GT(feed_until_initialised(&e, 1.0), 0.0);
    EXPECT_DOUBLE_EQ(e.covariance_full()(kVelIndex, kVelIndex), c.init_moving_vel_cov);
    EXPECT_EQ(e.covariance_full()(kBiasAccIndex, kBiasAccIndex), 0.0);
}

}  // namespace
}  // namespace plumb::core
