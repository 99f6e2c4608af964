// The smoother's factors: residuals at consistent states, residual values against the core's
// direction factor and known offsets, and every tangent-space Jacobian (Ceres autodiff times the
// manifold's PlusJacobian) against a numerical perturbation x ⊞ (eps e_k).
#include "plumb/smoother/factors.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "plumb/core/direction_factor.hpp"
#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/state.hpp"

namespace {

using namespace plumb::smoother;  // NOLINT: test file
using plumb::core::NavState;
using plumb::core::so3_exp;

using Block = std::vector<double>;

Block pose_block(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
    const Eigen::Quaterniond q(R);
    return {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
}
Block vec_block(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Checks each block's tangent Jacobian against central differences of the residual.
void expect_jacobians_match(const ceres::CostFunction& f, std::vector<Block> blocks,
                            const std::vector<BlockKind>& kinds, double tol) {
    std::vector<const double*> ptrs;
    for (const auto& b : blocks) ptrs.push_back(b.data());
    FactorEvaluation at;
    ASSERT_TRUE(evaluate_factor(f, ptrs, kinds, &at));
    const double eps = 1e-6;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        const int t = tangent_size(kinds[b]);
        ASSERT_EQ(at.jacobians[b].cols(), t);
        for (int k = 0; k < t; ++k) {
            Eigen::VectorXd r2[2];
            for (int s = 0; s < 2; ++s) {
                std::vector<double> delta(t, 0.0);
                delta[k] = s == 0 ? eps : -eps;
                auto moved = blocks;
                block_plus(kinds[b], blocks[b].data(), delta.data(), moved[b].data());
                std::vector<const double*> mp;
                for (const auto& m : moved) mp.push_back(m.data());
                FactorEvaluation e;
                ASSERT_TRUE(evaluate_factor(f, mp, kinds, &e));
                r2[s] = e.residual;
            }
            const Eigen::VectorXd num = (r2[0] - r2[1]) / (2.0 * eps);
            const double scale = std::max(1.0, num.norm());
            EXPECT_LT((num - at.jacobians[b].col(k)).norm(), tol * scale)
                << "block " << b << " tangent " << k;
        }
    }
}

struct ImuCase {
    Preintegration pre;
    NavState x0, x1;
};

ImuCase imu_case(const Eigen::Vector3d& bg_true, const Eigen::Vector3d& ba_true,
                 const Eigen::Vector3d& bg_lin, const Eigen::Vector3d& ba_lin) {
    ImuCase c;
    c.pre = Preintegration(bg_lin, ba_lin, plumb::core::ImuNoiseConfig{});
    c.x0.R_world_imu = so3_exp(Eigen::Vector3d(0.05, -0.1, 0.4));
    c.x0.vel_world_mps = Eigen::Vector3d(3.0, 0.5, -0.1);
    c.x0.pos_world_m = Eigen::Vector3d(1.0, 2.0, 0.5);
    c.x0.bias_gyr_radps = bg_true;
    c.x0.bias_acc_mps2 = ba_true;
    c.x1 = c.x0;
    for (int k = 0; k < 20; ++k) {  // 0.1 s at 200 Hz
        const double t = 0.005 * k;
        const Eigen::Vector3d gyr(0.2 * std::sin(t), -0.3, 0.6 + t);
        const Eigen::Vector3d acc(0.8, 0.3 * std::cos(t), 9.7);
        plumb::core::propagate_mean({gyr, acc, 0.005}, &c.x1);
        c.pre.integrate(gyr, acc, 0.005);
    }
    return c;
}

std::vector<Block> imu_blocks(const ImuCase& c) {
    const Eigen::Vector3d u = c.x0.gravity_world_mps2.normalized();
    return {pose_block(c.x0.pos_world_m, c.x0.R_world_imu),
            vec_block(c.x0.vel_world_mps),
            vec_block(c.x0.bias_gyr_radps),
            vec_block(c.x0.bias_acc_mps2),
            pose_block(c.x1.pos_world_m, c.x1.R_world_imu),
            vec_block(c.x1.vel_world_mps),
            vec_block(c.x1.bias_gyr_radps),
            vec_block(c.x1.bias_acc_mps2),
            vec_block(u)};
}
const std::vector<BlockKind> kImuKinds = {
    BlockKind::kPose,    BlockKind::kVector3, BlockKind::kVector3,
    BlockKind::kVector3, BlockKind::kPose,    BlockKind::kVector3,
    BlockKind::kVector3, BlockKind::kVector3, BlockKind::kGravityDir};

Eigen::VectorXd eval(const ceres::CostFunction& f, const std::vector<Block>& blocks,
                     const std::vector<BlockKind>& kinds) {
    std::vector<const double*> ptrs;
    for (const auto& b : blocks) ptrs.push_back(b.data());
    FactorEvaluation e;
    EXPECT_TRUE(evaluate_factor(f, ptrs, kinds, &e));
    return e.residual;
}

TEST(ImuFactor, ResidualVanishesOnTheIntegratedTrajectory) {
    const Eigen::Vector3d bg(0.01, 0.0, -0.01), ba(0.05, -0.02, 0.03);
    const ImuCase c = imu_case(bg, ba, bg, ba);
    const FactorPtr f = make_imu_factor(c.pre, c.x0.gravity_world_mps2.norm());
    const Eigen::VectorXd r = eval(*f, imu_blocks(c), kImuKinds);
    ASSERT_EQ(r.size(), 15);
    EXPECT_LT(r.norm(), 1e-4);
    // A 1 cm position error at j is seen (whitened by a sub-millimetre sigma: far above 1).
    auto blocks = imu_blocks(c);
    blocks[4][2] += 0.01;
    EXPECT_GT(eval(*f, blocks, kImuKinds).norm(), 1.0);
}

TEST(ImuFactor, FirstOrderBiasCorrectionKeepsTheResidualSmall) {
    // Preintegrated at zero bias, the truth has biases: the corrected factor at the true
    // biases explains the trajectory to second order, far better than without correction.
    const Eigen::Vector3d bg(0.01, -0.008, 0.006), ba(0.08, -0.05, 0.04);
    const ImuCase c = imu_case(bg, ba, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    const FactorPtr f = make_imu_factor(c.pre, c.x0.gravity_world_mps2.norm());
    const Eigen::VectorXd r_true = eval(*f, imu_blocks(c), kImuKinds);
    auto zero_bias = imu_blocks(c);
    zero_bias[2] = zero_bias[3] = zero_bias[6] = zero_bias[7] = vec_block(Eigen::Vector3d::Zero());
    const Eigen::VectorXd r_zero = eval(*f, zero_bias, kImuKinds);
    EXPECT_LT(r_true.norm(), 0.05);
    EXPECT_GT(r_zero.norm(), 20.0 * r_true.norm());
}

TEST(ImuFactor, JacobiansMatchPerturbation) {
    const Eigen::Vector3d bg(0.01, -0.008, 0.006), ba(0.08, -0.05, 0.04);
    const ImuCase c = imu_case(bg, ba, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    const FactorPtr f = make_imu_factor(c.pre, 9.809);
    auto blocks = imu_blocks(c);
    blocks[4][0] += 0.02;  // away from the zero residual
    blocks[8] = vec_block(Eigen::Vector3d(0.05, -0.03, -1.0).normalized());
    expect_jacobians_match(*f, blocks, kImuKinds, 1e-5);
}

TEST(RelativePoseFactor, ResidualIsTheRelativeErrorAndJacobiansMatch) {
    const Eigen::Matrix3d R_i = so3_exp(Eigen::Vector3d(0.1, 0.2, -0.3));
    const Eigen::Vector3d p_i(1.0, -2.0, 0.3);
    const Eigen::Matrix3d dR = so3_exp(Eigen::Vector3d(0.0, 0.02, 0.1));
    const Eigen::Vector3d dp(0.9, 0.05, 0.0);
    const Eigen::Matrix3d R_j = R_i * dR;
    const Eigen::Vector3d p_j = p_i + R_i * dp;
    const Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Identity();
    const FactorPtr f = make_relative_pose_factor(dR, dp, info);
    const std::vector<BlockKind> kinds = {BlockKind::kPose, BlockKind::kPose};
    EXPECT_LT(eval(*f, {pose_block(p_i, R_i), pose_block(p_j, R_j)}, kinds).norm(), 1e-12);
    // j turned 0.05 rad more about its own z and moved 0.1 m along i's x: the residual says so.
    const Eigen::VectorXd r =
        eval(*f,
             {pose_block(p_i, R_i), pose_block(p_j + R_i * Eigen::Vector3d(0.1, 0, 0),
                                               R_j * so3_exp(Eigen::Vector3d(0, 0, 0.05)))},
             kinds);
    Eigen::Matrix<double, 6, 1> expected;
    expected << 0.1, 0, 0, 0, 0, 0.05;
    EXPECT_LT((r - expected).norm(), 1e-9);
    // Scaled information scales the residual by its square root.
    const FactorPtr f4 = make_relative_pose_factor(dR, dp, 4.0 * info);
    EXPECT_NEAR(
        eval(*f4, {pose_block(p_i, R_i), pose_block(p_j + R_i * Eigen::Vector3d(0.1, 0, 0), R_j)},
             kinds)
            .x(),
        0.2, 1e-9);
    Eigen::Matrix<double, 6, 6> full = Eigen::Matrix<double, 6, 6>::Identity() * 3.0;
    full(0, 4) = full(4, 0) = 0.5;
    const FactorPtr ff = make_relative_pose_factor(dR, dp, full);
    expect_jacobians_match(
        *ff,
        {pose_block(p_i, R_i), pose_block(p_j + Eigen::Vector3d(0.1, -0.2, 0.05),
                                          R_j * so3_exp(Eigen::Vector3d(0.1, 0, -0.2)))},
        kinds, 1e-6);
}

TEST(PosePriorFactor, JacobiansMatchPerturbation) {
    const Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Identity() * 100.0;
    const FactorPtr f =
        make_pose_prior_factor(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), info);
    const Block x =
        pose_block(Eigen::Vector3d(0.1, 0.0, -0.1), so3_exp(Eigen::Vector3d(0.2, -0.1, 0.3)));
    const Eigen::VectorXd r = eval(*f, {x}, {BlockKind::kPose});
    EXPECT_NEAR(r.head<3>().norm(), 10.0 * std::sqrt(0.02), 1e-9);
    EXPECT_NEAR(r.tail<3>().norm(), 10.0 * Eigen::Vector3d(0.2, -0.1, 0.3).norm(), 1e-9);
    expect_jacobians_match(*f, {x}, {BlockKind::kPose}, 1e-6);
}

// The same residual and theta Jacobian as the filter's direction factor (core), whose
// convention (R Exp(dtheta)) the pose block shares; the gravity direction Jacobian by
// perturbation on the sphere.
TEST(DirectionFactor, AgreesWithTheCoreFactorAndPerturbation) {
    const Eigen::Vector3d down = Eigen::Vector3d(0.05, -0.08, -1.0).normalized();
    const Eigen::Matrix3d R = so3_exp(Eigen::Vector3d(0.03, -0.02, 1.2));
    const Eigen::Vector3d g(0.1, 0.05, -9.8);
    const double sigma = 2.0 * M_PI / 180.0;
    const FactorPtr f = make_direction_factor(down, sigma);
    const std::vector<BlockKind> kinds = {BlockKind::kPose, BlockKind::kGravityDir};
    const std::vector<Block> blocks = {pose_block(Eigen::Vector3d(1, 2, 3), R),
                                       vec_block(g.normalized())};
    std::vector<const double*> ptrs = {blocks[0].data(), blocks[1].data()};
    FactorEvaluation e;
    ASSERT_TRUE(evaluate_factor(*f, ptrs, kinds, &e));
    const plumb::core::DirectionResidual core_r = plumb::core::direction_residual(down, R, g);
    EXPECT_LT((e.residual * sigma - core_r.r).norm(), 1e-12);
    EXPECT_LT((e.jacobians[0].rightCols<3>() * sigma - core_r.j_theta).norm(), 1e-9);
    EXPECT_LT(e.jacobians[0].leftCols<3>().norm(), 1e-15);  // position does not enter
    EXPECT_NEAR(std::asin(e.residual.norm() * sigma) * 180.0 / M_PI,
                plumb::core::direction_angle_deg(down, R, g), 1e-6);
    expect_jacobians_match(*f, blocks, kinds, 1e-6);
}

TEST(MarginalPriorFactor, IsAffineInTheTangentAtTheLinearisationPoint) {
    MarginalPrior prior;
    prior.kinds = {BlockKind::kPose, BlockKind::kVector3, BlockKind::kVector3, BlockKind::kVector3,
                   BlockKind::kGravityDir};
    const Block pose = pose_block(Eigen::Vector3d(1, 0, 0), so3_exp(Eigen::Vector3d(0, 0, 0.5)));
    const Block v = vec_block(Eigen::Vector3d(2, 0, 0));
    const Block bg = vec_block(Eigen::Vector3d(0.01, 0, 0));
    const Block ba = vec_block(Eigen::Vector3d(0, 0.02, 0));
    const Block u = vec_block(Eigen::Vector3d(0.01, 0.0, -1.0).normalized());
    for (const Block* b : {&pose, &v, &bg, &ba, &u}) {
        prior.x_lin.push_back(Eigen::Map<const Eigen::VectorXd>(b->data(), b->size()));
    }
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(17, 17);
    prior.sqrt_info = A;
    prior.r0 = Eigen::VectorXd::LinSpaced(17, -1.0, 1.0);
    const FactorPtr f = make_marginal_prior_factor(prior);
    const std::vector<Block> blocks = {pose, v, bg, ba, u};
    std::vector<const double*> ptrs;
    for (const auto& b : blocks) ptrs.push_back(b.data());
    FactorEvaluation e;
    ASSERT_TRUE(evaluate_factor(*f, ptrs, prior.kinds, &e));
    EXPECT_LT((e.residual - prior.r0).norm(), 1e-12);
    Eigen::MatrixXd J(17, 17);
    int col = 0;
    for (const auto& j : e.jacobians) {
        J.middleCols(col, j.cols()) = j;
        col += static_cast<int>(j.cols());
    }
    ASSERT_EQ(col, 17);
    EXPECT_LT((J - A).norm(), 1e-9 * A.norm()) << "column error norms " << (J - A).colwise().norm();
    expect_jacobians_match(*f, blocks, prior.kinds, 1e-5);
}

}  // namespace
