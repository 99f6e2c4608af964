// The gravity-direction factor: its Jacobians by perturbation on the manifold (online: theta
// and the S2 g tangent; fix_g: theta only), a synthetic update whose LiDAR points carry no
// tilt information (the factor alone pulls R^T g toward d, by the amount its sigma implies),
// and the estimator with the factor off (bit-identical whatever the AHRS settings) and on
// (applied at each correction, residual logged, zero allocations after warm-up).
#include "plumb/core/direction_factor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "common/counting_new.hpp"
#include "core/synthetic_rig.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/core/iekf.hpp"
#include "plumb/core/state.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

constexpr double kDeg = M_PI / 180.0;

// H of the factor in the layout's tangent order, as the IEKF places it.
template <class L>
Eigen::Matrix<double, 2, L::kDim> analytic_h(const Eigen::Vector3d& d, const NavState& x) {
    Eigen::Matrix<double, 2, L::kDim> h = Eigen::Matrix<double, 2, L::kDim>::Zero();
    const DirectionResidual r = direction_residual(d, x.R_world_imu, x.gravity_world_mps2);
    h.template middleCols<3>(L::kRot) = r.j_theta;
    if constexpr (L::kHasG) h.template middleCols<2>(L::kGravity) = r.j_gravity;
    return h;
}

// Central differences of r(x ⊞ e_i h) over every tangent coordinate of the layout.
template <class L>
Eigen::Matrix<double, 2, L::kDim> numeric_h(const Eigen::Vector3d& d, const NavState& x) {
    Eigen::Matrix<double, 2, L::kDim> h;
    constexpr double kStep = 1e-6;
    for (int i = 0; i < L::kDim; ++i) {
        Tangent<L> e = Tangent<L>::Zero();
        e(i) = kStep;
        const NavState xp = boxplus<L>(x, e);
        const NavState xm = boxplus<L>(x, -e);
        h.col(i) = (direction_residual(d, xp.R_world_imu, xp.gravity_world_mps2).r -
                    direction_residual(d, xm.R_world_imu, xm.gravity_world_mps2).r) /
                   (2.0 * kStep);
    }
    return h;
}

// States with arbitrary attitude and gravity, and a down direction a few degrees off R^T g.
std::vector<std::pair<NavState, Eigen::Vector3d>> cases() {
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1.0);
    std::vector<std::pair<NavState, Eigen::Vector3d>> out;
    for (int k = 0; k < 20; ++k) {
        NavState x;
        x.R_world_imu = so3_exp(Eigen::Vector3d(n(rng), n(rng), n(rng)));
        x.gravity_world_mps2 =
            Eigen::Vector3d(0.3 * n(rng), 0.3 * n(rng), -1.0).normalized() * 9.809;
        const Eigen::Vector3d u = x.R_world_imu.transpose() * x.gravity_world_mps2.normalized();
        const Eigen::Vector3d d =
            so3_exp(0.05 * Eigen::Vector3d(n(rng), n(rng), n(rng))) * u;  // ~5 deg off
        out.emplace_back(x, d);
    }
    return out;
}

template <class L>
double worst_relative_error() {
    double worst = 0.0;
    for (const auto& [x, d] : cases()) {
        const auto a = analytic_h<L>(d, x);
        const auto num = numeric_h<L>(d, x);
        worst = std::max(worst, (a - num).norm() / num.norm());
    }
    return worst;
}

TEST(DirectionFactor, JacobianOnlineMatchesPerturbationOnThetaAndGravityTangent) {
    const double err = worst_relative_error<LayoutOnline>();
    std::printf("online: worst relative Jacobian error %.3g\n", err);
    EXPECT_LT(err, 1e-6);
    // The g columns are not zero: the factor informs g when g is online.
    const auto [x, d] = cases().front();
    EXPECT_GT(analytic_h<LayoutOnline>(d, x).template middleCols<2>(LayoutOnline::kGravity).norm(),
              0.5);
}

TEST(DirectionFactor, JacobianFixGMatchesPerturbationOnThetaOnly) {
    const double err = worst_relative_error<LayoutFixG>();
    std::printf("fix_g: worst relative Jacobian error %.3g\n", err);
    EXPECT_LT(err, 1e-6);
    EXPECT_LT(worst_relative_error<LayoutFixGBaNoExt>(), 1e-6);
}

TEST(DirectionFactor, ResidualIsZeroOnTheDirectionAndItsNormIsTheSineOfTheAngle) {
    NavState x;
    x.R_world_imu = so3_exp(Eigen::Vector3d(0.1, -0.2, 0.3));
    const Eigen::Vector3d u = x.R_world_imu.transpose() * x.gravity_world_mps2.normalized();
    EXPECT_LT(direction_residual(u, x.R_world_imu, x.gravity_world_mps2).r.norm(), 1e-15);
    const Eigen::Vector3d d = so3_exp(s2_basis(u).col(0) * (4.0 * kDeg)) * u;
    const DirectionResidual r = direction_residual(d, x.R_world_imu, x.gravity_world_mps2);
    EXPECT_NEAR(r.r.norm(), std::sin(4.0 * kDeg), 1e-14);
    EXPECT_NEAR(direction_angle_deg(d, x.R_world_imu, x.gravity_world_mps2), 4.0, 1e-12);
}

// --- one synthetic update: walls seen only at sensor height carry no tilt information ------

struct WallScene {
    VoxelMap map;
    std::vector<Eigen::Vector3f> scan;  // LiDAR = IMU = world at the true pose

    static MapConfig map_config() {
        MapConfig m;
        m.filter_size_map_m = 0.1;
        m.max_points_per_voxel = 60;
        return m;
    }
    WallScene() : map(map_config()) {
        std::vector<Eigen::Vector3f> wall;
        for (double a = -4.0; a <= 4.0; a += 0.1) {
            for (double z = -2.0; z <= 2.0; z += 0.1) {
                wall.emplace_back(5.0F, static_cast<float>(a), static_cast<float>(z));
                wall.emplace_back(static_cast<float>(a), 4.0F, static_cast<float>(z));
            }
        }
        map.insert(wall.data(), wall.size());
        // One ring at z = 0: for a point p on a wall with normal n, theta enters as
        // theta . (p x n), and p x n is vertical here: only yaw is observed.
        for (double a = -3.0; a <= 3.0; a += 0.1) {
            scan.emplace_back(5.0F, static_cast<float>(a), 0.0F);
            scan.emplace_back(static_cast<float>(a), 4.0F, 0.0F);
        }
    }
};

constexpr double kRotCov = 1e-4;      // rad^2
constexpr double kGravityCov = 1e-5;  // rad^2 on the S2 tangent

template <class L>
Iekf<L> wall_filter() {
    Cov<L> p = Cov<L>::Identity() * 1e-2;
    p.template block<3, 3>(L::kRot, L::kRot) = Eigen::Matrix3d::Identity() * kRotCov;
    if constexpr (L::kHasG) {
        p.template block<2, 2>(L::kGravity, L::kGravity) =
            Eigen::Matrix2d::Identity() * kGravityCov;
    }
    return Iekf<L>(NavState{}, p);
}

// Angle between d and R^T g after one update; `sigma_deg` <= 0: factor off.
template <class L>
double angle_after(WallScene* scene, const Eigen::Vector3d& d, double sigma_deg,
                   IekfUpdateResult* result) {
    Iekf<L> f = wall_filter<L>();
    UpdateConfig cfg;
    PointToPlane matcher(cfg, scene->scan.size());
    DirectionMeasurement m;
    m.down_imu = d;
    m.sigma_rad = sigma_deg * kDeg;
    UpdateInputs in;
    in.matcher = &matcher;
    in.map = &scene->map;
    in.points_lidar = scene->scan.data();
    in.count = scene->scan.size();
    in.config = &cfg;
    in.direction = sigma_deg > 0.0 ? &m : nullptr;
    *result = f.update(in);
    return direction_angle_deg(d, f.state().R_world_imu, f.state().gravity_world_mps2);
}

template <class L>
void check_pull() {
    WallScene scene;
    // The AHRS says the body is tilted by 3 deg (a roll of -3 deg: d = R^T down); the state and
    // the LiDAR say it is level.
    const Eigen::Vector3d d =
        so3_exp(Eigen::Vector3d(3.0 * kDeg, 0.0, 0.0)) * Eigen::Vector3d(0.0, 0.0, -1.0);
    const double before =
        direction_angle_deg(d, Eigen::Matrix3d::Identity(), NavState{}.gravity_world_mps2);
    IekfUpdateResult r;
    const double off = angle_after<L>(&scene, d, 0.0, &r);
    ASSERT_TRUE(r.applied);
    EXPECT_GE(r.effective_points, 100);
    const double tight = angle_after<L>(&scene, d, 0.5, &r);
    ASSERT_TRUE(r.applied);
    const double loose = angle_after<L>(&scene, d, 5.0, &r);
    ASSERT_TRUE(r.applied);
    std::printf("before %.4f deg; after: off %.4f, sigma 0.5 deg %.4f, sigma 5 deg %.4f\n", before,
                off, tight, loose);
    EXPECT_NEAR(before, 3.0, 1e-9);
    EXPECT_NEAR(off, before, 1e-3) << "the walls seen at sensor height carry no tilt";
    // Linear-Gaussian fusion of the prior tilt (theta, and g when estimated) with d: the
    // remaining angle is before * sigma_d^2 / (sigma_d^2 + sigma_prior^2).
    const double prior = kRotCov + (L::kHasG ? kGravityCov : 0.0);
    for (const auto& [sigma_deg, after] : {std::pair{0.5, tight}, std::pair{5.0, loose}}) {
        const double s2 = std::pow(sigma_deg * kDeg, 2);
        EXPECT_NEAR(after / before, s2 / (s2 + prior), 0.01) << "sigma " << sigma_deg << " deg";
    }
    EXPECT_LT(tight, 0.5 * before);
    EXPECT_LT(loose, before);
}

TEST(DirectionFactor, UpdatePullsGravityTowardTheAhrsDirectionOnline) {
    check_pull<LayoutOnline>();
}
TEST(DirectionFactor, UpdatePullsAttitudeTowardTheAhrsDirectionFixG) { check_pull<LayoutFixG>(); }

TEST(DirectionFactor, OnlineMovesBothAttitudeAndGravityFixGOnlyAttitude) {
    WallScene scene;
    const Eigen::Vector3d d =
        so3_exp(Eigen::Vector3d(3.0 * kDeg, 0.0, 0.0)) * Eigen::Vector3d(0.0, 0.0, -1.0);
    UpdateConfig cfg;
    PointToPlane matcher(cfg, scene.scan.size());
    DirectionMeasurement m;
    m.down_imu = d;
    m.sigma_rad = 0.5 * kDeg;
    UpdateInputs in;
    in.matcher = &matcher;
    in.map = &scene.map;
    in.points_lidar = scene.scan.data();
    in.count = scene.scan.size();
    in.config = &cfg;
    in.direction = &m;
    Iekf<LayoutOnline> online = wall_filter<LayoutOnline>();
    ASSERT_TRUE(online.update(in).applied);
    Iekf<LayoutFixG> fixed = wall_filter<LayoutFixG>();
    ASSERT_TRUE(fixed.update(in).applied);
    const Eigen::Vector3d g0 = NavState{}.gravity_world_mps2;
    EXPECT_GT(s2_boxminus(online.state().gravity_world_mps2, g0).norm(), 1e-4);
    EXPECT_EQ(fixed.state().gravity_world_mps2, g0);
    // The roll moved toward the AHRS's -3 deg in both; online shares the correction with g.
    const double roll_online = so3_log(online.state().R_world_imu).x();
    const double roll_fixed = so3_log(fixed.state().R_world_imu).x();
    EXPECT_LT(roll_online, -0.5 * kDeg);
    EXPECT_LT(roll_fixed, -0.5 * kDeg);
    EXPECT_LT(roll_fixed, roll_online);
}

// --- the estimator on the synthetic rig --------------------------------------------------

using testing::rig_config;
using testing::SyntheticRig;

struct RigRun {
    std::vector<UpdateResult> results;
    std::vector<NavState> states;
    long allocations_after_warmup = -1;
};

RigRun run(const EstimatorConfig& config, double duration_s, int warmup_scans = 30) {
    SyntheticRig imu_rig(42);
    SyntheticRig scan_rig(43);
    Estimator est(config);
    RigRun out;
    const int n_scans = static_cast<int>(duration_s * 10.0);
    std::vector<Scan> scans;
    for (int k = 0; k < n_scans; ++k) scans.push_back(scan_rig.scan(0.1 * k));
    std::vector<ImuSample> imu;
    for (int i = 0; i <= static_cast<int>(duration_s * 200.0) + 40; ++i) {
        imu.push_back(imu_rig.imu(0.005 * i));
    }
    out.results.reserve(scans.size());
    out.states.reserve(scans.size());
    std::size_t next = 0;
    UpdateResult r;
    for (int k = 0; k < n_scans; ++k) {
        if (k == warmup_scans) g_allocations.store(0);
        const Scan& scan = scans[static_cast<std::size_t>(k)];
        while (next < imu.size() && imu[next].stamp_s <= scan.end_stamp_s() + 0.006) {
            est.add_imu(imu[next++]);
        }
        est.add_scan(scan);
        while (est.poll(&r)) {
            out.results.push_back(r);
            out.states.push_back(est.state());
        }
    }
    out.allocations_after_warmup = static_cast<long>(g_allocations.load());
    return out;
}

TEST(DirectionFactorEstimator, OffIsBitIdenticalWhateverTheAhrsSettings) {
    const EstimatorConfig base = rig_config(LayoutId::kOnline);
    EstimatorConfig other = base;
    other.ahrs.source = "message";
    other.ahrs.gain_per_s = 3.0;
    other.ahrs.acc_gate_mps2 = 5.0;
    other.direction_factor.sigma_deg = 0.1;  // unused while off
    const RigRun a = run(base, 5.0);
    const RigRun b = run(other, 5.0);
    ASSERT_EQ(a.results.size(), b.results.size());
    ASSERT_GE(a.results.size(), 40U);
    for (std::size_t k = 0; k < a.results.size(); ++k) {
        EXPECT_EQ(a.states[k].pos_world_m, b.states[k].pos_world_m) << "scan " << k;
        EXPECT_EQ(a.states[k].R_world_imu, b.states[k].R_world_imu) << "scan " << k;
        EXPECT_EQ(a.states[k].gravity_world_mps2, b.states[k].gravity_world_mps2);
        EXPECT_EQ(a.results[k].innovation_nis, b.results[k].innovation_nis);
        EXPECT_FALSE(a.results[k].direction_applied);
        EXPECT_TRUE(std::isnan(a.results[k].direction_residual_before_deg));
        EXPECT_TRUE(std::isnan(a.results[k].direction_residual_after_deg));
    }
}

TEST(DirectionFactorEstimator, OnIsAppliedAtEachCorrectionTracksAndDoesNotAllocate) {
    for (const LayoutId layout : {LayoutId::kOnline, LayoutId::kFixG}) {
        EstimatorConfig c = rig_config(layout);
        c.direction_factor.enabled = true;
        c.direction_factor.sigma_deg = 2.0;
        const RigRun on = run(c, 10.0);
        int corrected = 0;
        double worst_after_deg = 0.0;
        for (const UpdateResult& r : on.results) {
            if (r.status != ScanStatus::kCorrected) {
                EXPECT_FALSE(r.direction_applied);
                EXPECT_TRUE(std::isnan(r.direction_residual_before_deg));
                continue;
            }
            ++corrected;
            EXPECT_TRUE(r.direction_applied);
            ASSERT_TRUE(std::isfinite(r.direction_residual_before_deg));
            ASSERT_TRUE(std::isfinite(r.direction_residual_after_deg));
            worst_after_deg = std::max(worst_after_deg, r.direction_residual_after_deg);
        }
        std::printf("%s: %d corrections with the factor, worst residual after %.3f deg\n",
                    std::string(layout_name(layout)).c_str(), corrected, worst_after_deg);
        EXPECT_GE(corrected, 85);
        // The rig's AHRS is within 1.3 deg of the truth (ahrs_test), the filter much closer.
        EXPECT_LT(worst_after_deg, 2.0);
        EXPECT_EQ(on.allocations_after_warmup, 0) << "heap allocations with the factor on";
        // It still tracks: the end position matches the factor-off run within centimetres.
        EstimatorConfig off_config = c;
        off_config.direction_factor.enabled = false;
        const RigRun off = run(off_config, 10.0);
        EXPECT_LT((on.states.back().pos_world_m - off.states.back().pos_world_m).norm(), 0.05);
    }
}

TEST(DirectionFactorEstimator, PullsAPerturbedInitialGravityBack) {
    EstimatorConfig c = rig_config(LayoutId::kOnline);
    c.init.gravity_error_deg = 2.0;
    c.direction_factor.enabled = true;
    c.direction_factor.sigma_deg = 0.5;
    const RigRun on = run(c, 6.0);
    const UpdateResult* first = nullptr;
    const UpdateResult* last = nullptr;
    for (const UpdateResult& r : on.results) {
        if (!r.direction_applied) continue;
        if (first == nullptr) first = &r;
        last = &r;
    }
    ASSERT_NE(first, nullptr);
    std::printf("first correction: %.3f -> %.3f deg; last: %.3f -> %.3f deg\n",
                first->direction_residual_before_deg, first->direction_residual_after_deg,
                last->direction_residual_before_deg, last->direction_residual_after_deg);
    // The AHRS starts from the unperturbed window: the first residual is the 2 deg error.
    EXPECT_NEAR(first->direction_residual_before_deg, 2.0, 0.2);
    EXPECT_LT(first->direction_residual_after_deg, first->direction_residual_before_deg);
    EXPECT_LT(last->direction_residual_before_deg, 0.5);
}

}  // namespace
}  // namespace plumb::core
