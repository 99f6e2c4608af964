// The simulator as a Source: determinism, geometry of every return, sweep layout per rig, and
// agreement with config/<rig>.yaml. Its bags are tests/bench/write_bag_test.cpp's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/sim/simulator.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::sim {
namespace {

using test::drain;
using test::short_spec;

bool same_points(const core::Scan& a, const core::Scan& b) {
    if (a.points.size() != b.points.size() || a.start_stamp_s != b.start_stamp_s) return false;
    for (std::size_t i = 0; i < a.points.size(); ++i) {
        const auto& p = a.points[i];
        const auto& q = b.points[i];
        if (p.x_m != q.x_m || p.y_m != q.y_m || p.z_m != q.z_m || p.time_s != q.time_s ||
            p.intensity != q.intensity || p.ring != q.ring) {
            return false;
        }
    }
    return true;
}

TEST(SimSource, SameSeedSameStreamOtherSeedOtherNoise) {
    const SimSpec spec = short_spec(LidarKind::kVlp16);
    const auto a = drain(spec);
    const auto b = drain(spec);
    SimSpec other = spec;
    other.seed = 22;
    const auto c = drain(other);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_EQ(a.size(), c.size());
    // 101 IMU samples and their ground truth, 5 sweeps.
    EXPECT_EQ(a.size(), 101U * 2U + 5U);
    int imu_differs = 0;
    int scans_differ = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].kind, b[i].kind);
        ASSERT_EQ(a[i].kind, c[i].kind);
        switch (a[i].kind) {
            case io::EventKind::kImu:
                EXPECT_EQ(a[i].imu.stamp_s, b[i].imu.stamp_s);
                EXPECT_EQ(a[i].imu.gyr_radps, b[i].imu.gyr_radps);
                EXPECT_EQ(a[i].imu.acc_mps2, b[i].imu.acc_mps2);
                imu_differs += a[i].imu.acc_mps2 != c[i].imu.acc_mps2;
                break;
            case io::EventKind::kGroundTruth:
                EXPECT_EQ(a[i].ground_truth.pos_world_m, b[i].ground_truth.pos_world_m);
                EXPECT_EQ(a[i].ground_truth.q_world_body.coeffs(),
                          b[i].ground_truth.q_world_body.coeffs());
                break;
            case io::EventKind::kScan:
                EXPECT_TRUE(same_points(a[i].scan, b[i].scan));
                scans_differ += !same_points(a[i].scan, c[i].scan);
                break;
        }
    }
    EXPECT_EQ(imu_differs, 101);
    EXPECT_EQ(scans_differ, 5);
}

TEST(SimSource, EventsAreInTimeOrderWithScansAtTheirEnd) {
    const auto ev = drain(short_spec(LidarKind::kOs1_64, 0.3));
    double last = 0.0;
    int scans = 0;
    for (std::size_t i = 0; i < ev.size(); ++i) {
        double t = 0.0;
        if (ev[i].kind == io::EventKind::kImu) t = ev[i].imu.stamp_s;
        if (ev[i].kind == io::EventKind::kGroundTruth) {
            t = ev[i].ground_truth.stamp_s;
            ASSERT_EQ(ev[i - 1].kind, io::EventKind::kImu);
            EXPECT_EQ(t, ev[i - 1].imu.stamp_s);
        }
        if (ev[i].kind == io::EventKind::kScan) {
            t = ev[i].scan.start_stamp_s + 0.1;
            // The IMU sample at the sweep's end came before it.
            EXPECT_NEAR(ev[i - 1].ground_truth.stamp_s, t, 1e-6);
            EXPECT_NEAR(ev[i].scan.start_stamp_s, Simulator::kEpoch_s + 0.1 * scans, 1e-6);
            ++scans;
        }
        EXPECT_GE(t, last - 1e-6);
        last = t;
    }
    EXPECT_EQ(scans, 3);
}

struct RigCase {
    LidarKind lidar;
    std::size_t rays_per_sweep;
    int rings;
    std::size_t min_points;
};

// Noise off: every return, placed in the world with the true pose at its own time and the rig
// extrinsic, lies on a scene surface.
TEST(SimGeometry, EveryReturnLiesOnASurfaceAndSweepsAreAsSpecified) {
    const RigCase cases[] = {{LidarKind::kVlp16, 16U * 1800U, 16, 12000},
                             {LidarKind::kOs1_64, 64U * 1024U, 64, 30000},
                             {LidarKind::kAvia, 24000U, 6, 15000}};
    for (const auto& c : cases) {
        SimSpec spec = short_spec(c.lidar, 0.3);
        spec.noise_scale = 0.0;
        spec.dropout_fraction = 0.0;
        auto sim = Simulator::create(spec);
        ASSERT_TRUE(sim.ok()) << sim.error();
        Simulator& s = **sim;
        const double four_sigma = 4.0 * s.rig().range_sigma_m;
        io::SourceEvent ev;
        int scans = 0;
        double worst = 0.0;
        while (s.next(&ev)) {
            if (ev.kind != io::EventKind::kScan) continue;
            ++scans;
            const core::Scan& scan = ev.scan;
            EXPECT_GE(scan.points.size(), c.min_points) << to_string(c.lidar);
            EXPECT_LE(scan.points.size(), c.rays_per_sweep);
            std::set<int> rings;
            float last_t = 0.0F;
            for (std::size_t i = 0; i < scan.points.size(); ++i) {
                const auto& p = scan.points[i];
                ASSERT_GE(p.time_s, 0.0F);
                ASSERT_LT(p.time_s, 0.1F);
                ASSERT_GE(p.time_s, last_t) << "sweep order";
                last_t = p.time_s;
                rings.insert(p.ring);
                if (i % 7 != 0) continue;  // a seventh of the points keeps the test quick
                const Eigen::Isometry3d T_wl =
                    s.T_world_imu(scan.start_stamp_s + p.time_s) * s.T_imu_lidar();
                const Eigen::Vector3d pw = T_wl * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
                const double d = s.scene().distance_to_surface(pw, 1.0);
                worst = std::max(worst, d);
                ASSERT_LT(d, four_sigma) << to_string(c.lidar) << " point " << i;
            }
            EXPECT_EQ(static_cast<int>(rings.size()), c.rings) << to_string(c.lidar);
            EXPECT_EQ(*rings.rbegin(), c.rings - 1);
            EXPECT_DOUBLE_EQ(scan.duration_s, static_cast<double>(last_t));
        }
        EXPECT_EQ(scans, 3);
        EXPECT_EQ(s.summary().rays, static_cast<std::int64_t>(3 * c.rays_per_sweep));
        std::printf("%s: %.0f points/sweep, worst point-to-surface %.2e m, %.2f ms CPU/sweep\n",
                    to_string(c.lidar), s.summary().mean_points_per_scan(), worst,
                    s.summary().ms_per_scan());
    }
}

TEST(SimGeometry, RangeNoiseAndDropoutsAreAsSpecified) {
    SimSpec spec = short_spec(LidarKind::kVlp16, 0.3);
    spec.scene = SceneKind::kHall;
    spec.motion = MotionKind::kHandheld;
    auto sim = Simulator::create(spec);
    ASSERT_TRUE(sim.ok());
    Simulator& s = **sim;
    io::SourceEvent ev;
    double sum2 = 0.0;
    int n = 0;
    while (s.next(&ev)) {
        if (ev.kind != io::EventKind::kScan) continue;
        for (std::size_t i = 0; i < ev.scan.points.size(); i += 5) {
            const auto& p = ev.scan.points[i];
            const Eigen::Isometry3d T_wl =
                s.T_world_imu(ev.scan.start_stamp_s + p.time_s) * s.T_imu_lidar();
            const Eigen::Vector3d pl(p.x_m, p.y_m, p.z_m);
            // Distance along the ray to the surface it was cast at: re-cast without noise.
            RayHit hit;
            if (!s.scene().cast(T_wl.translation(), T_wl.linear() * pl.normalized(), 150.0, &hit))
                continue;
            const double e = pl.norm() - hit.range_m;
            sum2 += e * e;
            ++n;
        }
    }
    ASSERT_GT(n, 10000);
    EXPECT_NEAR(std::sqrt(sum2 / n), 0.02, 0.002);
    const double dropped = static_cast<double>(s.summary().dropped_returns) /
                           static_cast<double>(s.summary().dropped_returns + s.summary().points);
    EXPECT_NEAR(dropped, 0.01, 0.002);
}

TEST(SimLidar, AviaRosetteNeverRepeatsAndStaysInItsFieldOfView) {
    const LidarRig& rig = lidar_rig(LidarKind::kAvia);
    std::vector<LidarRay> a;
    std::vector<LidarRay> b;
    sweep_rays(rig, 0, &a);
    sweep_rays(rig, 1, &b);
    ASSERT_EQ(a.size(), 24000U);
    ASSERT_EQ(b.size(), 24000U);
    int same = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        same += (a[i].dir - b[i].dir).norm() < 1e-3;
        const double az = std::atan2(a[i].dir.y(), a[i].dir.x()) * 180.0 / M_PI;
        const double el = std::asin(a[i].dir.z()) * 180.0 / M_PI;
        EXPECT_LE(std::abs(az), 35.2 + 1e-6);
        EXPECT_LE(std::abs(el), 38.6 + 1e-6);
    }
    EXPECT_LT(same, 240);  // under 1% coincide
}

TEST(SimRig, MatchesConfigFiles) {
    for (const LidarKind k : {LidarKind::kVlp16, LidarKind::kOs1_64, LidarKind::kAvia}) {
        const LidarRig& rig = lidar_rig(k);
        const std::string path = std::string(PLUMB_SOURCE_DIR) + "/" + rig.config_file;
        const auto cfg = io::load_config(path);
        ASSERT_TRUE(cfg.ok()) << cfg.error();
        EXPECT_EQ(cfg->common.lid_topic, rig.lidar_topic);
        EXPECT_EQ(cfg->common.imu_topic, rig.imu_topic);
        EXPECT_EQ(cfg->common.gt_topic, kGroundTruthTopic);
        EXPECT_EQ(cfg->preprocess.scan_line, rig.rings);
        EXPECT_DOUBLE_EQ(cfg->preprocess.blind_m, rig.min_range_m);
        EXPECT_DOUBLE_EQ(cfg->preprocess.det_range_m, rig.max_range_m);
        EXPECT_EQ(cfg->estimator.R_imu_lidar, rig.R_imu_lidar) << rig.name;
        EXPECT_EQ(cfg->estimator.t_imu_lidar_m, rig.t_imu_lidar_m) << rig.name;
        // The stated matrices are rotations to the printed precision.
        EXPECT_LT((rig.R_imu_lidar * rig.R_imu_lidar.transpose() - Eigen::Matrix3d::Identity())
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-9);
    }
}

TEST(SimSpecCheck, BadSpecsAreRefusedWithAMessage) {
    SimSpec s;
    s.imu_rate_hz = 250;
    EXPECT_FALSE(validate(s).ok());
    EXPECT_NE(validate(s).error().find("200 or 400"), std::string::npos);
    s = SimSpec{};
    s.duration_s = -1.0;
    EXPECT_FALSE(Simulator::create(s).ok());
    s = SimSpec{};
    s.gravity_mps2 = std::nan("");
    EXPECT_FALSE(validate(s).ok());
    EXPECT_FALSE(parse_scene("forest").ok());
    EXPECT_FALSE(parse_lidar("hdl64").ok());
    EXPECT_TRUE(validate(SimSpec{}).ok());
}

TEST(SimSuite, CoreCoversMotionsLidarsScenesAndStarts) {
    const auto suite = core_suite();
    ASSERT_GE(suite.size(), 12U);
    std::set<std::string> names;
    std::set<int> motions, lidars, scenes, starts;
    double shortest = 1e9;
    double longest = 0.0;
    for (const auto& e : suite) {
        names.insert(e.name);
        motions.insert(static_cast<int>(e.spec.motion));
        lidars.insert(static_cast<int>(e.spec.lidar));
        scenes.insert(static_cast<int>(e.spec.scene));
        starts.insert(static_cast<int>(e.spec.start));
        EXPECT_TRUE(validate(e.spec).ok());
        // Path length from the speed law alone: no scene needed.
        const Trajectory t(e.spec.motion, e.spec.start, e.spec.seed, e.spec.duration_s);
        const double len = t.arc_length(e.spec.duration_s);
        shortest = std::min(shortest, len);
        longest = std::max(longest, len);
    }
    EXPECT_EQ(names.size(), suite.size());
    EXPECT_EQ(motions.size(), 3U);
    EXPECT_EQ(lidars.size(), 3U);
    EXPECT_EQ(scenes.size(), 4U);
    EXPECT_EQ(starts.size(), 2U);
    EXPECT_LT(shortest, 45.0);
    EXPECT_GT(longest, 2500.0);
}

}  // namespace
}  // namespace plumb::sim
