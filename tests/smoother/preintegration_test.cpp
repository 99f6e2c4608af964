// Preintegration (Forster et al.) against brute-force integration of the navigation state, its
// bias Jacobians against finite differences of a re-integration, and its covariance against the
// noise Jacobians found by perturbing each step's input.
#include "plumb/smoother/preintegration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/state.hpp"

namespace {

using plumb::core::ImuNoiseConfig;
using plumb::core::ImuStep;
using plumb::core::NavState;
using plumb::core::so3_exp;
using plumb::core::so3_log;
using plumb::smoother::Preintegration;

struct Input {
    Eigen::Vector3d gyr;
    Eigen::Vector3d acc;
    double dt;
};

// A rotating, accelerating motion sampled at 200 Hz: n steps of 5 ms.
std::vector<Input> motion(int n) {
    std::vector<Input> out;
    for (int k = 0; k < n; ++k) {
        const double t = 0.005 * k;
        out.push_back({Eigen::Vector3d(0.3 * std::sin(t), 0.5 * std::cos(2.0 * t), 0.8 - t),
                       Eigen::Vector3d(1.0 + std::sin(3.0 * t), 0.5 * std::cos(t),
                                       9.8 + 0.3 * std::sin(5.0 * t)),
                       0.005});
    }
    return out;
}

Preintegration integrate(const std::vector<Input>& in, const Eigen::Vector3d& bg,
                         const Eigen::Vector3d& ba) {
    Preintegration pre(bg, ba, ImuNoiseConfig{});
    for (const auto& u : in) EXPECT_TRUE(pre.integrate(u.gyr, u.acc, u.dt));
    return pre;
}

TEST(Preintegration, MatchesBruteForceIntegrationOfTheState) {
    const auto in = motion(200);  // 1 s
    const Eigen::Vector3d bg(0.01, -0.02, 0.005);
    const Eigen::Vector3d ba(0.1, 0.05, -0.08);
    NavState x;
    x.R_world_imu = so3_exp(Eigen::Vector3d(0.1, -0.2, 0.7));
    x.vel_world_mps = Eigen::Vector3d(2.0, -1.0, 0.3);
    x.pos_world_m = Eigen::Vector3d(5.0, 3.0, -1.0);
    x.bias_gyr_radps = bg;
    x.bias_acc_mps2 = ba;
    const NavState x0 = x;
    for (const auto& u : in) plumb::core::propagate_mean(ImuStep{u.gyr, u.acc, u.dt}, &x);

    const Preintegration pre = integrate(in, bg, ba);
    const double T = pre.dt_s();
    EXPECT_NEAR(T, 1.0, 1e-12);
    EXPECT_EQ(pre.steps(), 200);
    const Eigen::Vector3d g = x0.gravity_world_mps2;
    const Eigen::Matrix3d R_pred = x0.R_world_imu * pre.delta_R();
    const Eigen::Vector3d v_pred = x0.vel_world_mps + g * T + x0.R_world_imu * pre.delta_v_mps();
    const Eigen::Vector3d p_pred =
        x0.pos_world_m + x0.vel_world_mps * T + 0.5 * g * T * T + x0.R_world_imu * pre.delta_p_m();
    EXPECT_LT(so3_log(R_pred.transpose() * x.R_world_imu).norm(), 1e-9);
    EXPECT_LT((v_pred - x.vel_world_mps).norm(), 1e-9);
    EXPECT_LT((p_pred - x.pos_world_m).norm(), 1e-9);
    // Not trivially small: the motion moved and turned.
    EXPECT_GT(so3_log(pre.delta_R()).norm(), 0.3);
    EXPECT_GT(pre.delta_p_m().norm(), 0.5);
}

TEST(Preintegration, BiasJacobiansMatchFiniteDifferences) {
    const auto in = motion(100);
    const Eigen::Vector3d bg(0.01, -0.02, 0.005);
    const Eigen::Vector3d ba(0.1, 0.05, -0.08);
    const Preintegration pre = integrate(in, bg, ba);
    const double eps = 1e-6;
    for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d d = Eigen::Vector3d::Unit(i) * eps;
        const Preintegration pg = integrate(in, bg + d, ba);
        const Eigen::Vector3d num_R = so3_log(pre.delta_R().transpose() * pg.delta_R()) / eps;
        const Eigen::Vector3d num_vg = (pg.delta_v_mps() - pre.delta_v_mps()) / eps;
        const Eigen::Vector3d num_pg = (pg.delta_p_m() - pre.delta_p_m()) / eps;
        EXPECT_LT((num_R - pre.dR_dbg().col(i)).norm(), 1e-4) << "dR/dbg col " << i;
        EXPECT_LT((num_vg - pre.dv_dbg().col(i)).norm(), 1e-4) << "dv/dbg col " << i;
        EXPECT_LT((num_pg - pre.dp_dbg().col(i)).norm(), 1e-4) << "dp/dbg col " << i;
        const Preintegration pa = integrate(in, bg, ba + d);
        const Eigen::Vector3d num_va = (pa.delta_v_mps() - pre.delta_v_mps()) / eps;
        const Eigen::Vector3d num_pa = (pa.delta_p_m() - pre.delta_p_m()) / eps;
        EXPECT_LT((num_va - pre.dv_dba().col(i)).norm(), 1e-4) << "dv/dba col " << i;
        EXPECT_LT((num_pa - pre.dp_dba().col(i)).norm(), 1e-4) << "dp/dba col " << i;
        EXPECT_GT(pre.dR_dbg().col(i).norm(), 0.1);
    }
    // First-order correction: a 0.01 rad/s, 0.05 m/s^2 bias change predicted by the Jacobians
    // closely (second-order error), far better than ignoring it.
    const Eigen::Vector3d dbg(0.01, -0.005, 0.008);
    const Eigen::Vector3d dba(0.05, -0.03, 0.02);
    const Preintegration truth = integrate(in, bg + dbg, ba + dba);
    const double err_R =
        so3_log(pre.corrected_delta_R(bg + dbg).transpose() * truth.delta_R()).norm();
    const double err_v = (pre.corrected_delta_v(bg + dbg, ba + dba) - truth.delta_v_mps()).norm();
    const double err_p = (pre.corrected_delta_p(bg + dbg, ba + dba) - truth.delta_p_m()).norm();
    const double raw_v = (pre.delta_v_mps() - truth.delta_v_mps()).norm();
    EXPECT_LT(err_R, 1e-5);
    EXPECT_LT(err_v, 1e-4);
    EXPECT_LT(err_p, 1e-4);
    EXPECT_LT(err_v, 0.01 * raw_v);
}

// Covariance = sum_k J_k Q J_k^T with J_k the Jacobian of the final (dtheta, dv, dp) error with
// respect to the noise of step k, found numerically by re-integrating with a perturbed input.
TEST(Preintegration, CovarianceMatchesNumericalNoiseJacobians) {
    const auto in = motion(30);
    const Eigen::Vector3d bg(0.01, -0.02, 0.005);
    const Eigen::Vector3d ba(0.1, 0.05, -0.08);
    const ImuNoiseConfig noise;
    const Preintegration pre = integrate(in, bg, ba);
    Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();
    const double eps = 1e-6;
    for (std::size_t k = 0; k < in.size(); ++k) {
        Eigen::Matrix<double, 9, 6> J;
        for (int c = 0; c < 6; ++c) {
            auto pert = in;
            // Noise enters the measurement: gyro for c < 3, acc otherwise (sign as n is added to
            // the true value: measured = true + n, so the error is -(effect of +n)).
            if (c < 3) {
                pert[k].gyr(c) += eps;
            } else {
                pert[k].acc(c - 3) += eps;
            }
            const Preintegration p2 = integrate(pert, bg, ba);
            J.block<3, 1>(0, c) = so3_log(pre.delta_R().transpose() * p2.delta_R()) / eps;
            J.block<3, 1>(3, c) = (p2.delta_v_mps() - pre.delta_v_mps()) / eps;
            J.block<3, 1>(6, c) = (p2.delta_p_m() - pre.delta_p_m()) / eps;
        }
        Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
        Q.diagonal().head<3>().setConstant(noise.gyr_cov);
        Q.diagonal().tail<3>().setConstant(noise.acc_cov);
        cov += J * Q * J.transpose();
    }
    const double scale = pre.covariance().norm();
    EXPECT_GT(scale, 1e-6);
    EXPECT_LT((cov - pre.covariance()).norm(), 1e-4 * scale);
    EXPECT_NEAR(pre.bias_gyr_walk_var(), noise.b_gyr_cov * 30 * 0.005 * 0.005, 1e-18);
}

TEST(Preintegration, RefusesNonFiniteAndNonPositiveSteps) {
    Preintegration pre(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), ImuNoiseConfig{});
    const Eigen::Vector3d nan(std::nan(""), 0.0, 0.0);
    EXPECT_FALSE(pre.integrate(nan, Eigen::Vector3d::Zero(), 0.01));
    EXPECT_FALSE(pre.integrate(Eigen::Vector3d::Zero(), nan, 0.01));
    EXPECT_FALSE(pre.integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0));
    EXPECT_FALSE(pre.integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), -0.01));
    EXPECT_EQ(pre.steps(), 0);
    EXPECT_TRUE(pre.delta_p_m().allFinite());
    EXPECT_TRUE(pre.integrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.8), 0.01));
    EXPECT_NEAR(pre.delta_v_mps().z(), 0.098, 1e-12);
}

}  // namespace
