// Ray caster, distances and the simulator's PRNG.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "plumb/io/sim/rng.hpp"
#include "plumb/io/sim/scene.hpp"
#include "plumb/io/sim/world.hpp"

namespace plumb::sim {
namespace {

TEST(SimRng, SameSeedSameSequenceOtherStreamDiffers) {
    Rng a(42, RngStream::kImuNoise);
    Rng b(42, RngStream::kImuNoise);
    Rng c(42, RngStream::kRangeNoise);
    Rng d(43, RngStream::kImuNoise);
    int same_c = 0;
    int same_d = 0;
    for (int i = 0; i < 1000; ++i) {
        const std::uint64_t x = a.next_u64();
        EXPECT_EQ(x, b.next_u64());
        same_c += x == c.next_u64();
        same_d += x == d.next_u64();
    }
    EXPECT_EQ(same_c, 0);
    EXPECT_EQ(same_d, 0);
}

TEST(SimRng, NormalHasUnitMomentsAndUniformStaysInRange) {
    Rng r(7);
    const int n = 200000;
    double sum = 0.0;
    double sum2 = 0.0;
    double sum4 = 0.0;
    for (int i = 0; i < n; ++i) {
        const double x = r.normal();
        sum += x;
        sum2 += x * x;
        sum4 += x * x * x * x;
    }
    EXPECT_NEAR(sum / n, 0.0, 0.01);
    EXPECT_NEAR(sum2 / n, 1.0, 0.015);
    EXPECT_NEAR(sum4 / n, 3.0, 0.08);  // Gaussian kurtosis
    for (int i = 0; i < 10000; ++i) {
        const double u = r.uniform();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        const int k = r.uniform_int(2, 3);
        ASSERT_TRUE(k == 2 || k == 3);
    }
}

TEST(SimPrimitives, IntersectionsLandOnTheSurface) {
    const std::vector<Primitive> prims = {
        Primitive::box(10.0, 0.0, 1.0, 2.0, 0.0, 3.0, 0.3, 0.5F),
        Primitive::cylinder(10.0, 0.0, 0.5, 0.0, 3.0, 0.5F),
        Primitive::sphere(Eigen::Vector3d(10.0, 0.0, 1.0), 1.5, 0.5F),
        Primitive::triangle(Eigen::Vector3d(10.0, -5.0, -1.0), Eigen::Vector3d(10.0, 5.0, -1.0),
                            Eigen::Vector3d(10.0, 0.0, 6.0), 0.5F),
    };
    const Eigen::Vector3d o(0.0, 0.0, 1.0);
    Rng rng(3);
    for (const auto& p : prims) {
        int hits = 0;
        for (int i = 0; i < 500; ++i) {
            const Eigen::Vector3d d =
                Eigen::Vector3d(10.0, rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)).normalized();
            double t = 0.0;
            Eigen::Vector3d n;
            if (!intersect(p, o, d, 100.0, &t, &n)) continue;
            ++hits;
            EXPECT_LT(distance_to(p, o + t * d), 1e-9);
            EXPECT_NEAR(n.norm(), 1.0, 1e-12);
            EXPECT_LE(n.dot(d), 0.0);                            // faces the ray
            EXPECT_FALSE(intersect(p, o, d, t - 1e-6, &t, &n));  // nothing nearer
        }
        EXPECT_GT(hits, 20);
    }
    // Known values: a ray along +x hits the axis-aligned box face at x = 9.
    double t = 0.0;
    Eigen::Vector3d n;
    ASSERT_TRUE(intersect(Primitive::box(10.0, 0.0, 1.0, 1.0, 0.0, 3.0, 0.0, 0.5F), o,
                          Eigen::Vector3d::UnitX(), 100.0, &t, &n));
    EXPECT_NEAR(t, 9.0, 1e-12);
    EXPECT_NEAR(n.x(), -1.0, 1e-12);
    ASSERT_TRUE(intersect(prims[1], o, Eigen::Vector3d::UnitX(), 100.0, &t, &n));
    EXPECT_NEAR(t, 9.5, 1e-12);
    EXPECT_FALSE(intersect(prims[1], o, -Eigen::Vector3d::UnitX(), 100.0, &t, &n));
    EXPECT_NEAR(distance_to(prims[2], Eigen::Vector3d(10.0, 0.0, 4.0)), 1.5, 1e-12);
}

// The grid traversal must find exactly what testing every primitive and tile finds.
TEST(SimScene, GridCastMatchesBruteForce) {
    GroundShape g;
    g.waves = {{1.5, 0.2, 0.0, 0.1}, {0.8, 0.0, 0.3, 0.7}};
    Scene scene("test", Eigen::Vector2d(-30.0, -30.0), Eigen::Vector2d(30.0, 30.0), 2.0, g, 0.3F);
    Rng rng(11);
    std::vector<Primitive> prims;
    for (int i = 0; i < 60; ++i) {
        const double x = rng.uniform(-28.0, 28.0);
        const double y = rng.uniform(-28.0, 28.0);
        if (std::hypot(x, y) < 4.0) continue;
        switch (i % 3) {
            case 0:
                prims.push_back(Primitive::box(x, y, rng.uniform(0.2, 3.0), rng.uniform(0.2, 3.0),
                                               -3.0, rng.uniform(1.0, 8.0), rng.uniform(0.0, 3.0),
                                               0.5F));
                break;
            case 1:
                prims.push_back(Primitive::cylinder(x, y, rng.uniform(0.1, 1.0), -3.0, 5.0, 0.5F));
                break;
            default:
                prims.push_back(Primitive::sphere(Eigen::Vector3d(x, y, 4.0), 1.5, 0.5F));
        }
        scene.add(prims.back());
    }
    scene.finalize();
    const Eigen::Vector3d o(0.0, 0.0, g.height(0.0, 0.0) + 1.8);
    int hits = 0;
    for (int i = 0; i < 3000; ++i) {
        const double az = rng.uniform(-M_PI, M_PI);
        const double el = rng.uniform(-0.5, 0.4);
        const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
        RayHit hit;
        const bool found = scene.cast(o, d, 60.0, &hit);
        double best = 60.0;
        bool brute = false;
        for (const auto& p : prims) {
            double t = 0.0;
            Eigen::Vector3d n;
            if (intersect(p, o, d, best, &t, &n)) {
                best = t;
                brute = true;
            }
        }
        // Ground: march finely for the first crossing of the tiled surface, then compare.
        for (double t = 0.01; t < best; t += 0.01) {
            const Eigen::Vector3d q = o + t * d;
            const double z = scene.tile_height(q.x(), q.y());
            if (std::isnan(z)) break;
            if (q.z() <= z) {
                best = t;
                brute = true;
                break;
            }
        }
        ASSERT_EQ(found, brute) << "ray " << i;
        if (found) {
            ++hits;
            EXPECT_NEAR(hit.range_m, best, 0.011) << "ray " << i;
            EXPECT_LT(scene.distance_to_surface(o + hit.range_m * d, 1.0), 1e-6);
        }
    }
    EXPECT_GT(hits, 2000);
}

TEST(SimWorld, UrbanVehicleRouteClimbsTensOfMetres) {
    auto w = build_world(SceneKind::kUrban, MotionKind::kVehicle, 1, 3000.0);
    ASSERT_TRUE(w.ok()) << w.error();
    double zmin = 1e9;
    double zmax = -1e9;
    for (const auto& p : w->path.sample(3000.0, 5.0)) {
        const double z = w->scene.ground().height(p.x(), p.y());
        zmin = std::min(zmin, z);
        zmax = std::max(zmax, z);
        // The route runs on the tiled ground the LiDAR sees, never inside an object.
        EXPECT_NEAR(w->scene.tile_height(p.x(), p.y()), z, 5e-3);  // 4 m tiles of H
        EXPECT_GT(w->scene.distance_to_surface(Eigen::Vector3d(p.x(), p.y(), z + 1.9), 2.0), 1.5);
    }
    EXPECT_GE(zmax - zmin, 20.0);
    EXPECT_GT(w->scene.primitives().size(), 1000U);
}

TEST(SimWorld, TunnelIsLongNarrowAndUniformAlongItsAxis) {
    auto w = build_world(SceneKind::kTunnel, MotionKind::kHandheld, 1, 80.0);
    ASSERT_TRUE(w.ok()) << w.error();
    const Eigen::Vector2d span = w->scene.max_xy() - w->scene.min_xy();
    EXPECT_GT(span.x(), 50.0 * span.y());
    std::vector<double> section;  // ranges across the corridor at x = 0
    for (const double x : {0.0, 20.0, 55.0, 80.0}) {
        const Eigen::Vector3d o(x, 0.0, 1.3);
        RayHit hit;
        ASSERT_TRUE(w->scene.cast(o, Eigen::Vector3d::UnitY(), 100.0, &hit));
        EXPECT_NEAR(hit.range_m, 1.2, 1e-9);
        // Along the axis nothing within any rig's range: the degenerate direction.
        EXPECT_FALSE(w->scene.cast(o, Eigen::Vector3d::UnitX(), 190.0, &hit));
        EXPECT_FALSE(w->scene.cast(o, -Eigen::Vector3d::UnitX(), 190.0, &hit));
        // The cross-section is the same everywhere.
        for (int k = 0; k < 36; ++k) {
            const double a = 2.0 * M_PI * k / 36.0;
            const Eigen::Vector3d d(0.3, std::cos(a), std::sin(a));
            ASSERT_TRUE(w->scene.cast(o, d.normalized(), 100.0, &hit));
            if (x == 0.0) {
                section.push_back(hit.range_m);
            } else {
                EXPECT_NEAR(hit.range_m, section[static_cast<std::size_t>(k)], 1e-9);
            }
        }
    }
}

TEST(SimWorld, CorridorHasSparseFittingsAlongItsAxis) {
    auto w = build_world(SceneKind::kCorridor, MotionKind::kHandheld, 1, 80.0);
    ASSERT_TRUE(w.ok()) << w.error();
    // The 8 shell primitives plus one fitting every 3-9 m over the 580 m long shell.
    EXPECT_GE(w->scene.primitives().size(), 8U + 580U / 9U);
    EXPECT_LE(w->scene.primitives().size(), 8U + 580U / 3U + 1U);
    int textured = 0;
    for (double x = 0.0; x <= 80.0; x += 0.5) {
        RayHit hit;
        // Along the axis the ends stay out of range.
        const Eigen::Vector3d o(x, 0.0, 1.3);
        EXPECT_FALSE(w->scene.cast(o, Eigen::Vector3d::UnitX(), 190.0, &hit));
        // The walk stays clear of the fittings (at most 0.25 m from the walls).
        for (const double sy : {-1.0, 1.0}) {
            ASSERT_TRUE(w->scene.cast(o, sy * Eigen::Vector3d::UnitY(), 10.0, &hit));
            EXPECT_GE(hit.range_m, 0.95 - 1e-9);
        }
        // A fan of rays across the section: does anything differ from the bare shell?
        bool differs = false;
        for (int k = 0; k < 72 && !differs; ++k) {
            const double a = 2.0 * M_PI * k / 72.0;
            const Eigen::Vector3d d(0.0, std::cos(a), std::sin(a));
            RayHit h;
            const Eigen::Vector3d lo(x, 0.0, 0.3);
            for (const Eigen::Vector3d& origin : {o, lo}) {
                if (!w->scene.cast(origin, d, 10.0, &h)) continue;
                const Eigen::Vector3d p = origin + h.range_m * d;
                const bool on_wall = std::abs(std::abs(p.y()) - 1.2) < 1e-6;
                const bool on_ceiling = std::abs(p.z() - 2.8) < 1e-6;
                const bool on_floor = std::abs(p.z()) < 0.05;
                const bool on_trim = (p.z() < 0.13 || (p.z() > 2.44 && p.z() < 2.56)) &&
                                     std::abs(p.y()) > 0.6;  // baseboard, cable tray
                if (!on_wall && !on_ceiling && !on_floor && !on_trim) differs = true;
            }
        }
        if (differs) ++textured;
    }
    // Sparse: some sections carry a fitting, most are bare shell.
    EXPECT_GE(textured, 5);
    EXPECT_LE(textured, 80);
}

}  // namespace
}  // namespace plumb::sim
