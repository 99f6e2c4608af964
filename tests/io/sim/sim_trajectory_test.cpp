// Motions: the IMU agrees with the ground truth, static starts are static, speeds per motion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "plumb/core/so3.hpp"
#include "plumb/io/sim/simulator.hpp"

namespace plumb::sim {
namespace {

struct Recorded {
    std::vector<core::ImuSample> imu;
    std::vector<io::GroundTruthPose> gt;
};

// Runs the simulator's IMU and ground truth only (a hall: cheap sweeps) or all of it.
Recorded record(const SimSpec& spec) {
    auto sim = Simulator::create(spec);
    EXPECT_TRUE(sim.ok()) << sim.error();
    Recorded r;
    io::SourceEvent ev;
    while ((*sim)->next(&ev)) {
        if (ev.kind == io::EventKind::kImu) r.imu.push_back(ev.imu);
        if (ev.kind == io::EventKind::kGroundTruth) r.gt.push_back(ev.ground_truth);
    }
    return r;
}

SimSpec quiet(MotionKind m, SceneKind s, StartKind start, double duration_s) {
    SimSpec spec;
    spec.motion = m;
    spec.scene = s;
    spec.start = start;
    spec.lidar = LidarKind::kAvia;  // the cheapest sweeps
    spec.duration_s = duration_s;
    spec.imu_rate_hz = 400;
    spec.noise_scale = 0.0;
    spec.imu_initial_biases = false;
    spec.seed = 5;
    return spec;
}

// Strapdown integration of noise-free samples from the true initial state; the samples are
// treated as piecewise linear in time (trapezoid on rate and on world acceleration).
void expect_strapdown_matches(MotionKind m, SceneKind s, StartKind start) {
    const double duration = 10.0;
    const SimSpec spec = quiet(m, s, start, duration);
    auto sim = Simulator::create(spec);
    ASSERT_TRUE(sim.ok()) << sim.error();
    const Trajectory& traj = (*sim)->trajectory();
    const Recorded r = record(spec);
    ASSERT_EQ(r.imu.size(), 4001U);
    const Kinematics k0 = traj.kinematics(0.0);
    Eigen::Matrix3d rot = k0.q_world_body.toRotationMatrix();
    Eigen::Vector3d p = k0.p_world_m;
    Eigen::Vector3d v = k0.v_world_mps;
    const Eigen::Vector3d g = (*sim)->gravity_world();
    const double dt = 1.0 / spec.imu_rate_hz;
    double worst_pos = 0.0;
    double worst_rot = 0.0;
    for (std::size_t i = 0; i + 1 < r.imu.size(); ++i) {
        const Eigen::Vector3d a0 = rot * r.imu[i].acc_mps2 + g;
        const Eigen::Matrix3d rot1 =
            rot * core::so3_exp(0.5 * (r.imu[i].gyr_radps + r.imu[i + 1].gyr_radps) * dt);
        const Eigen::Vector3d a1 = rot1 * r.imu[i + 1].acc_mps2 + g;
        p += v * dt + dt * dt / 6.0 * (2.0 * a0 + a1);
        v += 0.5 * dt * (a0 + a1);
        rot = rot1;
        const io::GroundTruthPose& gt = r.gt[i + 1];
        worst_pos = std::max(worst_pos, (p - gt.pos_world_m).norm());
        worst_rot = std::max(
            worst_rot, core::so3_log(gt.q_world_body.toRotationMatrix().transpose() * rot).norm());
    }
    const double travelled = (r.gt.back().pos_world_m - r.gt.front().pos_world_m).norm();
    std::printf(
        "%s: strapdown over %.1f m in %.0f s: max position error %.2e m, rotation %.2e rad\n",
        to_string(m), travelled, duration, worst_pos, worst_rot);
    EXPECT_LT(worst_pos, 0.05) << to_string(m) << " after " << travelled << " m";
    EXPECT_LT(worst_rot, 1e-3) << to_string(m);
}

TEST(SimImu, StrapdownReproducesGroundTruthVehicle) {
    expect_strapdown_matches(MotionKind::kVehicle, SceneKind::kUrban, StartKind::kDynamic);
}
TEST(SimImu, StrapdownReproducesGroundTruthHandheld) {
    expect_strapdown_matches(MotionKind::kHandheld, SceneKind::kCampus, StartKind::kDynamic);
}
TEST(SimImu, StrapdownReproducesGroundTruthQuadrupedStatic) {
    expect_strapdown_matches(MotionKind::kQuadruped, SceneKind::kHall, StartKind::kStatic);
}

TEST(SimImu, StaticStartIsStillForTwoSeconds) {
    SimSpec spec = quiet(MotionKind::kVehicle, SceneKind::kUrban, StartKind::kStatic, 3.0);
    spec.noise_scale = 1.0;
    spec.imu_initial_biases = true;
    spec.imu_rate_hz = 200;
    const Recorded r = record(spec);
    ASSERT_EQ(r.imu.size(), 601U);
    Eigen::Vector3d gyr = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    int n = 0;
    for (std::size_t i = 0; i < r.imu.size(); ++i) {
        const double t = r.imu[i].stamp_s - Simulator::kEpoch_s;
        if (t >= 2.0 - 1e-6) break;
        EXPECT_EQ((r.gt[i].pos_world_m - r.gt[0].pos_world_m).norm(), 0.0);
        EXPECT_EQ(r.gt[i].q_world_body.angularDistance(r.gt[0].q_world_body), 0.0);
        gyr += r.imu[i].gyr_radps;
        acc += r.imu[i].acc_mps2;
        ++n;
    }
    ASSERT_EQ(n, 400);
    gyr /= n;
    acc /= n;
    // Mean gyro is the initial bias, to its white noise over 400 samples (2.8e-3 / 20 rad/s).
    const ImuNoiseModel model;
    EXPECT_LT((gyr - model.gyr_bias0_radps).norm(), 6e-4);
    // |mean acc| is |g| (plus a bias of 0.09 m/s^2 at most).
    EXPECT_NEAR(acc.norm(), spec.gravity_mps2, 0.1);
    // And it moves afterwards.
    EXPECT_GT((r.gt.back().pos_world_m - r.gt[0].pos_world_m).norm(), 0.05);
}

TEST(SimImu, GUnitsDivideByConfiguredGravity) {
    SimSpec spec = quiet(MotionKind::kHandheld, SceneKind::kHall, StartKind::kDynamic, 1.0);
    spec.noise_scale = 1.0;
    spec.gravity_mps2 = 9.7803;
    const Recorded mps2 = record(spec);
    spec.imu_g_units = true;
    const Recorded g = record(spec);
    ASSERT_EQ(mps2.imu.size(), g.imu.size());
    for (std::size_t i = 0; i < g.imu.size(); ++i) {
        EXPECT_LT((g.imu[i].acc_mps2 * spec.gravity_mps2 - mps2.imu[i].acc_mps2).norm(), 1e-12);
        EXPECT_EQ(g.imu[i].gyr_radps, mps2.imu[i].gyr_radps);
    }
    // At rest on level ground the reading would be exactly 1 g; walking, near it on average.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& s : g.imu) mean += s.acc_mps2;
    EXPECT_NEAR((mean / static_cast<double>(g.imu.size())).norm(), 1.0, 0.05);
}

struct SpeedCase {
    MotionKind motion;
    SceneKind scene;
    double lo_mps;
    double hi_mps;
};

TEST(SimMotion, SpeedsStayInEachMotionsRange) {
    const SpeedCase cases[] = {{MotionKind::kVehicle, SceneKind::kUrban, 5.0, 15.0},
                               {MotionKind::kHandheld, SceneKind::kUrban, 1.0, 1.5},
                               {MotionKind::kQuadruped, SceneKind::kCampus, 0.8, 1.2}};
    for (const auto& c : cases) {
        Trajectory traj(c.motion, StartKind::kDynamic, 9, 400.0);
        double lo = 1e9;
        double hi = 0.0;
        for (double t = 0.0; t <= 400.0; t += 0.05) {
            lo = std::min(lo, traj.speed(t));
            hi = std::max(hi, traj.speed(t));
        }
        EXPECT_GE(lo, c.lo_mps) << to_string(c.motion);
        EXPECT_LE(hi, c.hi_mps) << to_string(c.motion);
        EXPECT_GT(hi - lo, 0.1 * (c.hi_mps - c.lo_mps)) << to_string(c.motion);  // it varies
        // The full simulator's 3D speed (with slopes, bobbing and vibration) stays close.
        SimSpec spec = quiet(c.motion, c.scene, StartKind::kDynamic, 20.0);
        auto sim = Simulator::create(spec);
        ASSERT_TRUE(sim.ok());
        for (double t = 0.0; t <= 20.0; t += 0.1) {
            const double v = (*sim)->trajectory().kinematics(t).v_world_mps.norm();
            EXPECT_GE(v, 0.9 * c.lo_mps) << to_string(c.motion) << " t=" << t;
            EXPECT_LE(v, 1.1 * c.hi_mps) << to_string(c.motion) << " t=" << t;
        }
    }
}

TEST(SimMotion, NoMotionFallsFasterThanGravity) {
    // Vibration, bobbing and trot stay physical: the world-vertical acceleration never reaches
    // -g (the accelerometer's specific force keeps pointing up), and stays of order 0.5 g.
    for (const MotionKind m :
         {MotionKind::kVehicle, MotionKind::kHandheld, MotionKind::kQuadruped}) {
        SimSpec spec = quiet(m, SceneKind::kCampus, StartKind::kDynamic, 20.0);
        auto sim = Simulator::create(spec);
        ASSERT_TRUE(sim.ok());
        double lowest = 1e9;
        for (double t = 0.0; t <= 20.0; t += 0.0025) {
            lowest = std::min(lowest, (*sim)->trajectory().kinematics(t).a_world_mps2.z());
        }
        EXPECT_GT(lowest, -0.9 * spec.gravity_mps2) << to_string(m);
        EXPECT_LT(lowest, -0.5) << to_string(m);  // and they do shake
    }
}

TEST(SimMotion, PathIsContinuousAcrossTurns) {
    auto path = PlanarPath::create({{0.0, 0.0}, {100.0, 0.0}, {100.0, 80.0}, {30.0, 60.0}}, true,
                                   10.0, 1000.0);
    ASSERT_TRUE(path.ok()) << path.error();
    double prev_h = path->heading(0.0);
    Eigen::Vector2d prev = path->position(0.0);
    const double ds = 0.01;
    for (double s = ds; s < 1000.0; s += ds) {
        const Eigen::Vector2d p = path->position(s);
        const double h = path->heading(s);
        // Unit speed along s, heading changes smoothly (max curvature of a 10 m/rad turn: 0.19).
        ASSERT_NEAR((p - prev).norm(), ds, 1e-7) << "s=" << s;
        ASSERT_LT(std::abs(h - prev_h), 0.19 * ds + 1e-9) << "s=" << s;
        prev = p;
        prev_h = h;
    }
    // A turn that does not fit between its corners is refused with a message.
    auto bad = PlanarPath::create({{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}}, true, 45.0, 100.0);
    EXPECT_FALSE(bad.ok());
}

}  // namespace
}  // namespace plumb::sim
