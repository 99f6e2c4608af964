// Gaussian conditioning on the trailing block against a dense reference (explicit inverse) on
// random SPD matrices of several sizes and condition numbers, the marginal control, and the
// refusals.
#include "plumb/core/conditioning.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <random>

namespace plumb::core {
namespace {

// P = Q diag(lambda) Q^T with eigenvalues log-spaced over `decades`, Q a random rotation.
template <int kN>
Eigen::Matrix<double, kN, kN> random_spd(std::mt19937* rng, double decades) {
    std::normal_distribution<double> normal(0.0, 1.0);
    Eigen::Matrix<double, kN, kN> a;
    for (int i = 0; i < kN; ++i) {
        for (int j = 0; j < kN; ++j) a(i, j) = normal(*rng);
    }
    const Eigen::HouseholderQR<Eigen::Matrix<double, kN, kN>> qr(a);
    const Eigen::Matrix<double, kN, kN> q = qr.householderQ();
    Eigen::Matrix<double, kN, 1> lambda;
    for (int i = 0; i < kN; ++i) lambda(i) = 1e-3 * std::pow(10.0, decades * i / (kN - 1));
    Eigen::Matrix<double, kN, kN> p = q * lambda.asDiagonal() * q.transpose();
    return 0.5 * (p + p.transpose());
}

template <int kN, int kK>
void check_against_dense_reference(unsigned seed, double decades) {
    constexpr int kX = kN - kK;
    std::mt19937 rng(seed);
    for (int trial = 0; trial < 20; ++trial) {
        const Eigen::Matrix<double, kN, kN> p = random_spd<kN>(&rng, decades);
        Eigen::Matrix<double, kX, kX> out;
        const auto rep = condition_on_trailing<kN, kK>(p, ConditioningMode::kConditioned, &out);
        ASSERT_TRUE(rep.accepted) << (rep.refusal ? rep.refusal : "");
        const Eigen::Matrix<double, kK, kK> p_gg = p.template bottomRightCorner<kK, kK>();
        const Eigen::Matrix<double, kX, kK> p_xg = p.template topRightCorner<kX, kK>();
        const Eigen::Matrix<double, kX, kX> ref =
            p.template topLeftCorner<kX, kX>() - p_xg * p_gg.inverse() * p_xg.transpose();
        // Backward-stable solves: the error scales with the conditioning of the problem.
        const double scale = p.norm() * std::pow(10.0, decades);
        EXPECT_LT((out - ref).norm(), 1e-13 * scale) << "N=" << kN << " decades=" << decades;
        EXPECT_EQ(out, out.transpose());
        EXPECT_EQ(rep.p_gg, p_gg);
        EXPECT_NEAR(rep.cross_norm_f, p_xg.norm(), 1e-15 * p.norm());
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kX, kX>> eig(ref);
        EXPECT_NEAR(rep.min_eigenvalue, eig.eigenvalues()(0), 1e-12 * scale);
        // Conditioning never adds uncertainty: P_xx - P_x|g is positive semi-definite.
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kX, kX>> shrink(
            p.template topLeftCorner<kX, kX>() - out);
        EXPECT_GT(shrink.eigenvalues()(0), -1e-12 * scale);

        Eigen::Matrix<double, kX, kX> marginal;
        const auto m = condition_on_trailing<kN, kK>(p, ConditioningMode::kMarginal, &marginal);
        ASSERT_TRUE(m.accepted);
        EXPECT_EQ(marginal, (p.template topLeftCorner<kX, kX>()));
    }
}

TEST(Conditioning, MatchesTheDenseReferenceOnRandomSpdMatrices) {
    for (double decades : {0.0, 3.0, 6.0}) {
        check_against_dense_reference<5, 2>(1, decades);
        check_against_dense_reference<8, 3>(2, decades);
        check_against_dense_reference<17, 2>(3, decades);
        check_against_dense_reference<23, 2>(4, decades);
    }
}

TEST(Conditioning, KnownTwoByTwoCase) {
    // x and g with correlation 0.8: var(x | g) = 1 - 0.8^2 = 0.36.
    Eigen::Matrix3d p;
    p << 1.0, 0.8, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0, 2.0;
    Eigen::Matrix<double, 1, 1> out;
    const auto rep = condition_on_trailing<3, 2>(p, ConditioningMode::kConditioned, &out);
    ASSERT_TRUE(rep.accepted);
    EXPECT_NEAR(out(0, 0), 0.36, 1e-15);
    EXPECT_NEAR(rep.min_eigenvalue, 0.36, 1e-15);
    EXPECT_NEAR(rep.cross_norm_f, 0.8, 1e-15);
}

TEST(Conditioning, RefusesWithoutTouchingTheOutput) {
    Eigen::Matrix<double, 1, 1> out;
    out(0, 0) = 42.0;
    // P_gg = I but the Schur complement is 1 - 2 = -1: P itself is indefinite.
    Eigen::Matrix3d indefinite;
    indefinite << 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0;
    auto rep = condition_on_trailing<3, 2>(indefinite, ConditioningMode::kConditioned, &out);
    EXPECT_FALSE(rep.accepted);
    ASSERT_NE(rep.refusal, nullptr);
    EXPECT_STREQ(rep.refusal, "conditioned covariance not positive definite");
    EXPECT_NEAR(rep.min_eigenvalue, -1.0, 1e-15);
    EXPECT_EQ(out(0, 0), 42.0);
    // The marginal control only looks at P_xx, which is fine here.
    EXPECT_TRUE(
        (condition_on_trailing<3, 2>(indefinite, ConditioningMode::kMarginal, &out).accepted));
    EXPECT_EQ(out(0, 0), 1.0);

    out(0, 0) = 42.0;
    Eigen::Matrix3d singular_gg = Eigen::Matrix3d::Identity();
    singular_gg(2, 2) = 0.0;
    rep = condition_on_trailing<3, 2>(singular_gg, ConditioningMode::kConditioned, &out);
    EXPECT_FALSE(rep.accepted);
    EXPECT_STREQ(rep.refusal, "P_gg not positive definite");
    EXPECT_EQ(out(0, 0), 42.0);

    Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
    nan(0, 1) = nan(1, 0) = std::nan("");
    rep = condition_on_trailing<3, 2>(nan, ConditioningMode::kConditioned, &out);
    EXPECT_FALSE(rep.accepted);
    EXPECT_STREQ(rep.refusal, "covariance not finite");

    // Perfectly correlated x and g: var(x | g) = 0 is not a covariance a filter can carry.
    Eigen::Matrix3d degenerate;
    degenerate << 4.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0;
    rep = condition_on_trailing<3, 2>(degenerate, ConditioningMode::kConditioned, &out);
    EXPECT_FALSE(rep.accepted);
    EXPECT_LE(rep.min_eigenvalue, 0.0);
}

TEST(Conditioning, NamesRoundTrip) {
    ConditioningMode m = ConditioningMode::kMarginal;
    EXPECT_TRUE(parse_conditioning("conditioned", &m));
    EXPECT_EQ(m, ConditioningMode::kConditioned);
    EXPECT_TRUE(parse_conditioning(conditioning_name(ConditioningMode::kMarginal), &m));
    EXPECT_EQ(m, ConditioningMode::kMarginal);
    EXPECT_FALSE(parse_conditioning("schur", &m));
}

}  // namespace
}  // namespace plumb::core
