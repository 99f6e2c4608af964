// The point-to-plane measurement: plane fit and its tests, and the Jacobian H checked by
// perturbation on the p, theta, extR and extT columns.
#include "plumb/core/point_to_plane.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "plumb/core/state.hpp"

namespace plumb::core {
namespace {

// A tilted plane n.p + c = 0 sampled densely into a map.
struct PlaneMap {
    Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
    double c = -1.5;
    VoxelMap map;

    explicit PlaneMap(const std::string& matcher = "knn") : map(make_config(matcher)) {
        const Eigen::Vector3d a = n.unitOrthogonal();
        const Eigen::Vector3d b = n.cross(a);
        std::vector<Eigen::Vector3f> pts;
        for (double u = -20.0; u <= 20.0; u += 0.25) {
            for (double v = -20.0; v <= 20.0; v += 0.25) {
                pts.push_back((-c * n + u * a + v * b).cast<float>());
            }
        }
        map.insert(pts.data(), pts.size());
    }
    static MapConfig make_config(const std::string& matcher) {
        MapConfig m;
        m.matcher = matcher;
        m.filter_size_map_m = 0.2;
        m.max_points_per_voxel = 40;
        return m;
    }
    double distance(const Eigen::Vector3d& p) const { return n.dot(p) + c; }
};

NavState pose() {
    NavState x;
    x.pos_world_m = Eigen::Vector3d(0.5, -1.0, 0.3);
    x.R_world_imu = so3_exp(Eigen::Vector3d(0.1, -0.05, 0.7));
    x.R_imu_lidar = so3_exp(Eigen::Vector3d(0.02, 0.01, -0.03));
    x.t_imu_lidar_m = Eigen::Vector3d(0.25, -0.05, 0.18);
    return x;
}

// A LiDAR-frame point whose world image lies `offset_m` off the plane at state x.
Eigen::Vector3f lidar_point_near_plane(const PlaneMap& pm, const NavState& x, double offset_m) {
    const Eigen::Vector3d target = -pm.c * pm.n + Eigen::Vector3d(3.0, 2.0, 0.0) -
                                   pm.n * pm.n.dot(Eigen::Vector3d(3.0, 2.0, 0.0)) +
                                   offset_m * pm.n;
    const Eigen::Vector3d p_imu = x.R_world_imu.transpose() * (target - x.pos_world_m);
    return (x.R_imu_lidar.transpose() * (p_imu - x.t_imu_lidar_m)).cast<float>();
}

// The plane map, the pose and a matcher that has searched the map for one LiDAR point p.
struct OnePointSearch {
    // p is `offset_m` off the plane.
    explicit OnePointSearch(double offset_m) : p(lidar_point_near_plane(pm, x, offset_m)) {
        m.search(x, &p, 1, pm.map);
    }
    explicit OnePointSearch(const Eigen::Vector3f& point) : p(point) { m.search(x, &p, 1, pm.map); }

    const PlaneMap pm;
    const NavState x = pose();
    const Eigen::Vector3f p;
    const UpdateConfig cfg;
    PointToPlane m{cfg, 1};
};

TEST(PointToPlane, JacobianMatchesNumericalDifferentiation) {
    OnePointSearch one(0.03);
    ASSERT_EQ(one.m.planes_found(), 1);
    NormalEquations ne;
    one.m.accumulate(one.x, true, &ne);
    ASSERT_EQ(ne.effective, 1);
    // One point: hth = h h^T / R and htz = -d h / R, so h = -htz R / d.
    const double d = std::sqrt(ne.sum_sq_residual_m2);
    const double signed_d = one.pm.distance(
        one.x.R_world_imu * (one.x.R_imu_lidar * one.p.cast<double>() + one.x.t_imu_lidar_m) +
        one.x.pos_world_m);
    ASSERT_NEAR(std::abs(signed_d), d, 1e-3);
    const Eigen::Matrix<double, 12, 1> h = -ne.htz * one.cfg.lidar_meas_cov_m2 / signed_d;
    EXPECT_LT((h * h.transpose() / one.cfg.lidar_meas_cov_m2 - ne.hth).norm(),
              1e-6 * ne.hth.norm());

    // Numerical d(n . p_world)/d(dx) with the fitted plane, over the 12 measurement columns of
    // the 23D layout (p, theta, extR, extT are its leading blocks).
    using L = LayoutOnline;
    constexpr double kEps = 1e-6;
    for (int i = 0; i < 12; ++i) {
        Tangent<L> dx = Tangent<L>::Zero();
        dx(i) = kEps;
        const NavState xp = boxplus<L>(one.x, dx);
        const auto world = [&](const NavState& s) {
            return s.R_world_imu * (s.R_imu_lidar * one.p.cast<double>() + s.t_imu_lidar_m) +
                   s.pos_world_m;
        };
        const double numeric = (one.pm.distance(world(xp)) - one.pm.distance(world(one.x))) / kEps;
        EXPECT_NEAR(h(i), numeric, 2e-4 * std::max(1.0, std::abs(numeric))) << "column " << i;
    }

    // Without online extrinsic estimation the extrinsic columns are exactly zero.
    one.m.accumulate(one.x, false, &ne);
    EXPECT_EQ((ne.hth.block<6, 6>(6, 6).norm()), 0.0);
    EXPECT_EQ(ne.htz.segment<6>(6).norm(), 0.0);
}

TEST(PointToPlane, ScoreTestRejectsFarFromPlanePoints) {
    // |d| = 0.5 m at a few metres range: s = 1 - 0.9 |d| / sqrt(|p|) < 0.9.
    OnePointSearch one(0.5);
    NormalEquations ne;
    one.m.accumulate(one.x, false, &ne);
    EXPECT_EQ(ne.effective, 0);
}

TEST(PointToPlane, NoNeighboursMeansNoPlane) {
    OnePointSearch one(Eigen::Vector3f(500.0F, 500.0F, 500.0F));
    EXPECT_EQ(one.m.planes_found(), 0);
}

// The same scan of points near the plane, searched with each matcher: every matcher finds the
// plane for (nearly) every point and the normal equations agree, since on one plane the cell
// planes and the per-query k-NN fits estimate the same n and c.
TEST(PointToPlane, VoxelPlaneMatchersAgreeWithKnnOnAPlane) {
    const NavState x = pose();
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-8.0, 8.0);
    std::normal_distribution<double> noise(0.0, 0.01);
    const PlaneMap geometry;
    const Eigen::Vector3d a = geometry.n.unitOrthogonal();
    const Eigen::Vector3d b = geometry.n.cross(a);
    std::vector<Eigen::Vector3f> scan;
    for (int i = 0; i < 500; ++i) {
        const Eigen::Vector3d w =
            -geometry.c * geometry.n + u(rng) * a + u(rng) * b + noise(rng) * geometry.n;
        const Eigen::Vector3d p_imu = x.R_world_imu.transpose() * (w - x.pos_world_m);
        scan.push_back((x.R_imu_lidar.transpose() * (p_imu - x.t_imu_lidar_m)).cast<float>());
    }
    const UpdateConfig cfg;
    NormalEquations reference;
    for (const char* name : {"knn", "voxel_plane", "voxel_plane_knn"}) {
        SCOPED_TRACE(name);
        const PlaneMap pm(name);
        PointToPlane m(cfg, scan.size());
        m.search(x, scan.data(), scan.size(), pm.map);
        // A cell the plane only clips at a corner holds fewer than 5 points: no plane there.
        const int min_found = std::string(name) == "voxel_plane" ? 480 : 495;
        EXPECT_GE(m.planes_found(), min_found);
        NormalEquations ne;
        m.accumulate(x, true, &ne);
        EXPECT_GE(ne.effective, min_found);
        // RMS residual: the 1 cm noise, whichever plane estimate.
        EXPECT_NEAR(std::sqrt(ne.sum_sq_residual_m2 / ne.effective), 0.01, 0.002);
        if (std::string(name) == "knn") {
            reference = ne;
        } else {
            EXPECT_LT((ne.hth - reference.hth).norm(), 0.02 * reference.hth.norm());
        }
    }
}

TEST(PointToPlane, VoxelPlaneFindsNothingWhereTheCellHasNoPlaneButKnnFallbackDoes) {
    // A point lifted off the plane until its own cell is empty: voxel_plane gives no plane
    // there, voxel_plane_knn falls back to k-NN, which still reaches the plane's points.
    const NavState x = pose();
    const PlaneMap cells("voxel_plane");
    const PlaneMap fallback("voxel_plane_knn");
    PointToPlane m(UpdateConfig{}, 1);
    double lifted_m = 0.0;
    for (double offset_m = 0.3; offset_m < 1.5 && lifted_m == 0.0; offset_m += 0.05) {
        const Eigen::Vector3f p = lidar_point_near_plane(cells, x, offset_m);
        m.search(x, &p, 1, cells.map);
        if (m.planes_found() == 0) lifted_m = offset_m;
    }
    ASSERT_GT(lifted_m, 0.0) << "no offset left the point's cell empty";
    const Eigen::Vector3f p = lidar_point_near_plane(fallback, x, lifted_m);
    m.search(x, &p, 1, fallback.map);
    EXPECT_EQ(m.planes_found(), 1) << "offset " << lifted_m << " m";
}

TEST(FitPlane, RecoversPlaneAndRejectsOutliersAndLines) {
    std::array<Eigen::Vector3f, 5> pts = {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(1, 0, 1),
                                          Eigen::Vector3f(0, 1, 1), Eigen::Vector3f(1, 1, 1),
                                          Eigen::Vector3f(0.5F, 0.5F, 1)};
    Eigen::Vector3d n;
    double off = 0.0;
    ASSERT_TRUE(fit_plane(pts.data(), 5, 0.1, &n, &off));
    EXPECT_NEAR(std::abs(n.z()), 1.0, 1e-9);
    EXPECT_NEAR(n.z() * 1.0 + off, 0.0, 1e-9);
    pts[4].z() = 1.3F;  // one neighbour 0.3 m off: FAST-LIO2's 0.1 m test fails
    EXPECT_FALSE(fit_plane(pts.data(), 5, 0.1, &n, &off));
    std::array<Eigen::Vector3f, 5> line;
    for (int i = 0; i < 5; ++i) line[static_cast<std::size_t>(i)] = Eigen::Vector3f(i, 2 * i, 0);
    EXPECT_FALSE(fit_plane(line.data(), 5, 0.1, &n, &off));
}

}  // namespace
}  // namespace plumb::core
