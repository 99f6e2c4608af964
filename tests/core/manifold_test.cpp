// Manifold operations of every layout: boxplus/boxminus round trips and the S2 tangent basis.
#include <gtest/gtest.h>

#include <random>

#include "plumb/core/layout.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/state.hpp"
#include "support/io_layout_types.hpp"

namespace plumb::core {
namespace {

NavState random_state(std::mt19937* rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto vec = [&] { return Eigen::Vector3d(u(*rng), u(*rng), u(*rng)); };
    NavState x;
    x.pos_world_m = 10.0 * vec();
    x.R_world_imu = so3_exp(2.0 * vec());
    x.R_imu_lidar = so3_exp(0.3 * vec());
    x.t_imu_lidar_m = vec();
    x.vel_world_mps = 5.0 * vec();
    x.bias_gyr_radps = 0.01 * vec();
    x.bias_acc_mps2 = 0.1 * vec();
    x.gravity_world_mps2 = vec().normalized() * 9.809;
    return x;
}

template <class L>
class ManifoldTest : public ::testing::Test {};

TYPED_TEST_SUITE(ManifoldTest, test::AllLayouts);

TYPED_TEST(ManifoldTest, BoxplusThenBoxminusRecoversTheStep) {
    using L = TypeParam;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    for (int trial = 0; trial < 50; ++trial) {
        const NavState x = random_state(&rng);
        Tangent<L> dx;
        for (int i = 0; i < L::kDim; ++i) dx(i) = u(rng);
        const NavState y = boxplus<L>(x, dx);
        const Tangent<L> back = boxminus<L>(y, x);
        EXPECT_LT((back - dx).norm(), 1e-9) << "trial " << trial;
        EXPECT_NEAR(y.gravity_world_mps2.norm(), 9.809, 1e-12);
        EXPECT_LT((y.R_world_imu.transpose() * y.R_world_imu - Eigen::Matrix3d::Identity()).norm(),
                  1e-12);
    }
}

TYPED_TEST(ManifoldTest, BoxminusThenBoxplusRecoversTheState) {
    using L = TypeParam;
    std::mt19937 rng(11);
    for (int trial = 0; trial < 50; ++trial) {
        const NavState x = random_state(&rng);
        Tangent<L> dx;
        std::uniform_real_distribution<double> u(-0.3, 0.3);
        for (int i = 0; i < L::kDim; ++i) dx(i) = u(rng);
        const NavState y = boxplus<L>(x, dx);
        const NavState z = boxplus<L>(x, boxminus<L>(y, x));
        EXPECT_LT((z.pos_world_m - y.pos_world_m).norm(), 1e-9);
        EXPECT_LT((z.R_world_imu - y.R_world_imu).norm(), 1e-9);
        EXPECT_LT((z.gravity_world_mps2 - y.gravity_world_mps2).norm(), 1e-9);
    }
}

TYPED_TEST(ManifoldTest, RemovedBlocksAreUntouchedByBoxplus) {
    using L = TypeParam;
    std::mt19937 rng(3);
    const NavState x = random_state(&rng);
    Tangent<L> dx = Tangent<L>::Constant(0.2);
    const NavState y = boxplus<L>(x, dx);
    if constexpr (!L::kHasG) {
        EXPECT_EQ(y.gravity_world_mps2, x.gravity_world_mps2);
    }
    if constexpr (!L::kHasBa) {
        EXPECT_EQ(y.bias_acc_mps2, x.bias_acc_mps2);
    }
    if constexpr (!L::kHasExt) {
        EXPECT_EQ(y.R_imu_lidar, x.R_imu_lidar);
        EXPECT_EQ(y.t_imu_lidar_m, x.t_imu_lidar_m);
    }
    // Retained blocks move.
    EXPECT_NE(y.pos_world_m, x.pos_world_m);
    EXPECT_NE(y.bias_gyr_radps, x.bias_gyr_radps);
}

TEST(S2, TangentBasisIsOrthonormalAndOrthogonalToG) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int trial = 0; trial < 200; ++trial) {
        const Eigen::Vector3d g = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 9.8;
        const Eigen::Matrix<double, 3, 2> b = s2_basis(g);
        EXPECT_LT((b.transpose() * b - Eigen::Matrix2d::Identity()).norm(), 1e-12);
        EXPECT_LT((b.transpose() * g.normalized()).norm(), 1e-12);
    }
    // The usual case, gravity straight down.
    const Eigen::Matrix<double, 3, 2> b = s2_basis(Eigen::Vector3d(0, 0, -9.809));
    EXPECT_LT((b.transpose() * Eigen::Vector3d::UnitZ()).norm(), 1e-12);
}

TEST(So3, RightJacobianAndItsInverse) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 50; ++trial) {
        const Eigen::Vector3d w(u(rng), u(rng), u(rng));
        EXPECT_LT((so3_jr(w) * so3_jr_inv(w) - Eigen::Matrix3d::Identity()).norm(), 1e-9);
        // Exp(w + dw) ~= Exp(w) Exp(Jr(w) dw).
        const Eigen::Vector3d dw = 1e-6 * Eigen::Vector3d(u(rng), u(rng), u(rng));
        const Eigen::Matrix3d lhs = so3_exp(w + dw);
        const Eigen::Matrix3d rhs = so3_exp(w) * so3_exp(so3_jr(w) * dw);
        EXPECT_LT((lhs - rhs).norm(), 1e-11);
        EXPECT_LT((so3_log(so3_exp(w)) - w).norm(), 1e-12);
    }
}

TEST(Layouts, NamesParseAndDimensionsMatch) {
    for (int i = 0; i < kNumLayouts; ++i) {
        const auto id = static_cast<LayoutId>(i);
        LayoutId parsed{};
        ASSERT_TRUE(parse_layout(layout_name(id), &parsed));
        EXPECT_EQ(parsed, id);
    }
    LayoutId parsed{};
    EXPECT_FALSE(parse_layout("online23", &parsed));
    EXPECT_EQ(layout_dim(LayoutId::kOnline), LayoutOnline::kDim);
    EXPECT_EQ(layout_dim(LayoutId::kFixGBaNoExt), LayoutFixGBaNoExt::kDim);
}

}  // namespace
}  // namespace plumb::core
