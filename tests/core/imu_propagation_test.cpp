// Propagation Jacobian F by perturbation for every layout, the block-sparse covariance
// propagation against the dense product, and the real EuRoC V1_02 IMU propagated from ground
// truth (../shared/testdata/euroc_v1_02).
#include "plumb/core/imu_propagation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "support/io_layout_types.hpp"

namespace plumb::core {
namespace {

NavState test_state() {
    NavState x;
    x.pos_world_m = Eigen::Vector3d(1.0, -2.0, 0.5);
    x.R_world_imu = so3_exp(Eigen::Vector3d(0.3, -0.2, 1.1));
    x.R_imu_lidar = so3_exp(Eigen::Vector3d(0.01, 0.02, -0.03));
    x.t_imu_lidar_m = Eigen::Vector3d(0.2, 0.0, 0.1);
    x.vel_world_mps = Eigen::Vector3d(3.0, -1.0, 0.2);
    x.bias_gyr_radps = Eigen::Vector3d(0.01, -0.02, 0.005);
    x.bias_acc_mps2 = Eigen::Vector3d(0.1, -0.05, 0.08);
    x.gravity_world_mps2 = Eigen::Vector3d(0.3, -0.2, -9.8).normalized() * 9.809;
    return x;
}

ImuStep test_step() {
    ImuStep u;
    u.gyr_radps = Eigen::Vector3d(0.4, -0.7, 1.3);
    u.acc_mps2 = Eigen::Vector3d(1.5, -0.4, 9.9);
    u.dt_s = 0.02;
    return u;
}

template <class L>
class PropagationTest : public ::testing::Test {};
TYPED_TEST_SUITE(PropagationTest, test::AllLayouts);

TYPED_TEST(PropagationTest, JacobianMatchesNumericalDifferentiation) {
    using L = TypeParam;
    const NavState x = test_state();
    const ImuStep u = test_step();
    const Cov<L> f = TransitionBlocks<L>(u, x).dense();
    NavState fx = x;
    propagate_mean(u, &fx);
    constexpr double kEps = 1e-6;
    Cov<L> numeric;
    for (int i = 0; i < L::kDim; ++i) {
        Tangent<L> d = Tangent<L>::Zero();
        d(i) = kEps;
        NavState xp = boxplus<L>(x, d);
        propagate_mean(u, &xp);
        numeric.col(i) = boxminus<L>(xp, fx) / kEps;
    }
    EXPECT_LT((numeric - f).cwiseAbs().maxCoeff(), 2e-6) << "F:\n"
                                                         << f << "\nnumeric:\n"
                                                         << numeric;
}

TYPED_TEST(PropagationTest, BlockSparseCovarianceEqualsDenseProduct) {
    using L = TypeParam;
    const NavState x = test_state();
    const ImuStep u = test_step();
    std::mt19937 rng(1);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Matrix<double, L::kDim, L::kDim> a;
    for (int i = 0; i < L::kDim; ++i) {
        for (int j = 0; j < L::kDim; ++j) a(i, j) = n(rng);
    }
    Cov<L> p = a * a.transpose() / L::kDim;
    const Cov<L> p0 = p;
    ImuNoiseConfig q;
    propagate_covariance<L>(u, x, q, &p);
    const Cov<L> f = TransitionBlocks<L>(u, x).dense();
    Cov<L> expected = f * p0 * f.transpose();
    const double dt2 = u.dt_s * u.dt_s;
    for (int k = 0; k < 3; ++k) {
        expected(L::kRot + k, L::kRot + k) += q.gyr_cov * dt2;
        expected(L::kVel + k, L::kVel + k) += q.acc_cov * dt2;
        expected(L::kBiasGyr + k, L::kBiasGyr + k) += q.b_gyr_cov * dt2;
        if constexpr (L::kHasBa) expected(L::kBiasAcc + k, L::kBiasAcc + k) += q.b_acc_cov * dt2;
    }
    EXPECT_LT((p - expected).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(p, p.transpose());
}

// --- EuRoC V1_02: real IMU, ground-truth state, biases from ground truth ----------------

struct GtRow {
    double t_s;
    Eigen::Vector3d p, v, bg, ba;
    Eigen::Quaterniond q;
};
struct ImuRow {
    double t_s;
    Eigen::Vector3d w, a;
};

std::vector<std::vector<double>> read_csv(const std::string& path) {
    std::vector<std::vector<double>> rows;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::stringstream ss(line);
        std::string cell;
        std::vector<double> row;
        while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
        rows.push_back(row);
    }
    return rows;
}

class EurocTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const std::string dir = std::string(PLUMB_SHARED_TESTDATA) + "/euroc_v1_02";
        if (!std::ifstream(dir + "/imu0.csv").good()) {
            GTEST_SKIP() << "EuRoC test data not found at " << dir
                         << " (../shared/testdata is absent)";
        }
        for (const auto& r : read_csv(dir + "/imu0.csv")) {
            imu_.push_back({r[0] * 1e-9, {r[1], r[2], r[3]}, {r[4], r[5], r[6]}});
        }
        for (const auto& r : read_csv(dir + "/groundtruth.csv")) {
            GtRow g;
            g.t_s = r[0] * 1e-9;
            g.p = {r[1], r[2], r[3]};
            g.q = Eigen::Quaterniond(r[4], r[5], r[6], r[7]).normalized();
            g.v = {r[8], r[9], r[10]};
            g.bg = {r[11], r[12], r[13]};
            g.ba = {r[14], r[15], r[16]};
            gt_.push_back(g);
        }
        ASSERT_GT(imu_.size(), 1000U);
        ASSERT_GT(gt_.size(), 1000U);
    }

    // Ground truth linearly interpolated (slerp for attitude) at t.
    GtRow gt_at(double t) const {
        std::size_t i = 1;
        while (i + 1 < gt_.size() && gt_[i].t_s < t) ++i;
        const GtRow& a = gt_[i - 1];
        const GtRow& b = gt_[i];
        const double s = (t - a.t_s) / (b.t_s - a.t_s);
        GtRow g = a;
        g.t_s = t;
        g.p = a.p + s * (b.p - a.p);
        g.v = a.v + s * (b.v - a.v);
        g.q = a.q.slerp(s, b.q);
        return g;
    }

    // Propagates from the ground-truth state at the first IMU sample at or after t_start for
    // horizon_s; returns {position error m, velocity error m/s, attitude error deg}.
    std::array<double, 3> propagate_window(double t_start, double horizon_s) const {
        std::size_t i = 0;
        while (imu_[i].t_s < t_start) ++i;
        const GtRow g0 = gt_at(imu_[i].t_s);
        NavState x;
        x.pos_world_m = g0.p;
        x.R_world_imu = g0.q.toRotationMatrix();
        x.vel_world_mps = g0.v;
        x.bias_gyr_radps = g0.bg;
        x.bias_acc_mps2 = g0.ba;
        x.gravity_world_mps2 = Eigen::Vector3d(0.0, 0.0, -9.81);
        const double t_end = imu_[i].t_s + horizon_s;
        for (; i + 1 < imu_.size() && imu_[i + 1].t_s <= t_end + 1e-9; ++i) {
            ImuStep u;
            u.gyr_radps = 0.5 * (imu_[i].w + imu_[i + 1].w);
            u.acc_mps2 = 0.5 * (imu_[i].a + imu_[i + 1].a);
            u.dt_s = imu_[i + 1].t_s - imu_[i].t_s;
            propagate_mean(u, &x);
        }
        const GtRow g1 = gt_at(imu_[i].t_s);
        const double att = so3_log(g1.q.toRotationMatrix().transpose() * x.R_world_imu).norm();
        return {(x.pos_world_m - g1.p).norm(), (x.vel_world_mps - g1.v).norm(), att * 180.0 / M_PI};
    }

    std::vector<ImuRow> imu_;
    std::vector<GtRow> gt_;
};

TEST_F(EurocTest, OneSecondPositionErrorUnderTenCentimetres) {
    const double t0 = std::max(imu_.front().t_s, gt_.front().t_s);
    for (double offset : {2.0, 8.0, 15.0, 22.0, 30.0}) {
        const auto err = propagate_window(t0 + offset, 1.0);
        EXPECT_LT(err[0], 0.1) << "window at t0+" << offset << " s";
        EXPECT_LT(err[1], 0.25) << "window at t0+" << offset << " s";
        std::printf("EuRoC 1 s from t0+%4.1f s: position %.3f m, velocity %.3f m/s\n", offset,
                    err[0], err[1]);
    }
}

TEST_F(EurocTest, TenSecondGyroAttitudeErrorUnderOneDegree) {
    const double t0 = std::max(imu_.front().t_s, gt_.front().t_s);
    for (double offset : {10.0, 20.0}) {
        const auto err = propagate_window(t0 + offset, 10.0);
        EXPECT_LT(err[2], 1.0) << "window at t0+" << offset << " s";
        std::printf("EuRoC 10 s attitude from t0+%4.1f s: %.3f deg\n", offset, err[2]);
    }
}

}  // namespace
}  // namespace plumb::core
