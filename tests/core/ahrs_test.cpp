// The AHRS behind the direction factor: tilt error bounds on synthetic static and rotating
// motion, the correction gain's time constant, the acc gate refusing high dynamics, the message
// orientation path and the source names.
#include "plumb/core/ahrs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/synthetic_rig.hpp"
#include "plumb/core/so3.hpp"

namespace plumb::core {
namespace {

constexpr double kG = 9.809;
constexpr double kRateHz = 200.0;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

Eigen::Vector3d down_of(const Eigen::Matrix3d& R_world_imu) {
    return R_world_imu.transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
}

// An IMU on a body with attitude R(t) and world acceleration acc_world(t), sampled at 200 Hz
// with white noise and a constant gyro bias.
struct Motion {
    std::function<Eigen::Matrix3d(double)> rotation;
    std::function<Eigen::Vector3d(double)> acc_world;
    Eigen::Vector3d bias_gyr{0.004, -0.003, 0.002};
    double gyr_sigma = 0.002;
    double acc_sigma = 0.02;
    std::mt19937 rng{11};
    std::normal_distribution<double> n{0.0, 1.0};

    ImuSample sample(double t) {
        constexpr double h = 1e-4;
        ImuSample s;
        s.stamp_s = t;
        s.gyr_radps = so3_log(rotation(t - h).transpose() * rotation(t + h)) / (2.0 * h) + bias_gyr;
        s.acc_mps2 = rotation(t).transpose() * (acc_world(t) + Eigen::Vector3d(0.0, 0.0, kG));
        for (int i = 0; i < 3; ++i) {
            s.gyr_radps(i) += gyr_sigma * n(rng);
            s.acc_mps2(i) += acc_sigma * n(rng);
        }
        return s;
    }
};

// Runs `motion` for duration_s from an AHRS started at down direction `d0`; returns the worst
// tilt error after `settle_s` and (via `at_s`, `err_at_deg`) the error at one time.
struct Tracking {
    double worst_deg = 0.0;
    double final_deg = 0.0;
    double err_at_deg = 0.0;
    std::uint64_t gated = 0;
    std::uint64_t corrections = 0;
};

Tracking track(Motion* motion, const AhrsConfig& config, const Eigen::Vector3d& d0,
               double duration_s, double settle_s = 0.0, double at_s = -1.0) {
    Ahrs ahrs(config, AhrsSource::kComplementary, kG);
    ImuSample first = motion->sample(0.0);
    ahrs.reset(-kG * d0, motion->bias_gyr, first);
    Tracking out;
    const int n = static_cast<int>(duration_s * kRateHz);
    for (int i = 1; i <= n; ++i) {
        const double t = i / kRateHz;
        ahrs.update(motion->sample(t));
        const double err = angle_deg(ahrs.down_imu(), down_of(motion->rotation(t)));
        if (t >= settle_s) out.worst_deg = std::max(out.worst_deg, err);
        if (at_s > 0.0 && std::abs(t - at_s) < 0.5 / kRateHz) out.err_at_deg = err;
        out.final_deg = err;
    }
    out.gated = ahrs.gated();
    out.corrections = ahrs.corrections();
    return out;
}

// The same motion tracked again under another config, its noise drawn afresh from seed 11.
Tracking track_again(const Motion& m, const AhrsConfig& config, const Eigen::Vector3d& d0,
                     double duration_s) {
    Motion again = m;
    again.rng.seed(11);
    return track(&again, config, d0, duration_s);
}

const Eigen::Matrix3d kTilt = so3_exp(Eigen::Vector3d(10.0, -5.0, 30.0) * M_PI / 180.0);

TEST(Ahrs, StaticTiltConvergesWithTheGainsTimeConstant) {
    Motion m;
    m.rotation = [](double) { return kTilt; };
    m.acc_world = [](double) { return Eigen::Vector3d::Zero(); };
    AhrsConfig c;
    c.gain_per_s = 0.1;  // 10 s time constant
    // Start 3 deg off the truth.
    const Eigen::Vector3d d_true = down_of(kTilt);
    const Eigen::Vector3d d0 = so3_exp(s2_basis(d_true).col(0) * (3.0 * M_PI / 180.0)) * d_true;
    const Tracking t = track(&m, c, d0, 60.0, 40.0, 10.0);
    std::printf("static: error at 10 s %.3f deg (3 e^-1 = %.3f), worst after 40 s %.4f deg\n",
                t.err_at_deg, 3.0 * std::exp(-1.0), t.worst_deg);
    EXPECT_NEAR(t.err_at_deg, 3.0 * std::exp(-1.0), 0.1);
    EXPECT_LT(t.worst_deg, 0.1);
    EXPECT_EQ(t.gated, 0U);
    EXPECT_EQ(t.corrections, 12000U);
}

TEST(Ahrs, RotatingMotionStaysWithinABoundAndGyroIntegrationAloneIsClose) {
    Motion m;
    // Roll, pitch and yaw oscillating together, up to 20 deg and 1.3 rad/s.
    m.rotation = [](double t) {
        return so3_exp(Eigen::Vector3d(0.35 * std::sin(1.3 * t), 0.25 * std::sin(0.9 * t + 1.0),
                                       1.0 * std::sin(0.4 * t)));
    };
    m.acc_world = [](double) { return Eigen::Vector3d::Zero(); };
    AhrsConfig c;
    const Eigen::Vector3d d0 = down_of(m.rotation(0.0));
    const Tracking t = track(&m, c, d0, 60.0);
    AhrsConfig gyro_only = c;
    gyro_only.gain_per_s = 0.0;
    const Tracking g = track_again(m, gyro_only, d0, 60.0);
    std::printf("rotating: worst tilt error %.4f deg (gyro only %.4f deg)\n", t.worst_deg,
                g.worst_deg);
    EXPECT_LT(t.worst_deg, 0.2);
    EXPECT_LT(g.worst_deg, 0.5);
    EXPECT_EQ(g.corrections, 12000U);  // corrections of zero gain still count: the gate passed
}

TEST(Ahrs, GateRejectsHighDynamicsThatWouldPullTheTilt) {
    Motion m;
    m.rotation = [](double) { return kTilt; };
    // 3 m/s^2 forward for 10 s: | |a| - |g| | = 0.45 m/s^2, the apparent vertical 17 deg off.
    m.acc_world = [](double) { return Eigen::Vector3d(3.0, 0.0, 0.0); };
    AhrsConfig c;
    c.gain_per_s = 0.1;
    c.acc_gate_mps2 = 0.3;
    const Eigen::Vector3d d0 = down_of(kTilt);
    const Tracking gated = track(&m, c, d0, 10.0);
    AhrsConfig open = c;
    open.acc_gate_mps2 = 100.0;
    const Tracking pulled = track_again(m, open, d0, 10.0);
    std::printf("3 m/s^2 for 10 s: gated error %.4f deg (%lu gated), ungated %.3f deg\n",
                gated.final_deg, static_cast<unsigned long>(gated.gated), pulled.final_deg);
    EXPECT_EQ(gated.gated, 2000U);
    EXPECT_EQ(gated.corrections, 0U);
    EXPECT_LT(gated.final_deg, 0.1);
    // Ungated it follows the apparent vertical: 17 deg (1 - e^-1) after one time constant.
    const double apparent = std::atan2(3.0, kG) * 180.0 / M_PI;
    EXPECT_NEAR(pulled.final_deg, apparent * (1.0 - std::exp(-1.0)), 1.0);
}

TEST(Ahrs, SyntheticRigTrajectoryTiltErrorBound) {
    // The closed-loop rig of the estimator tests: horizontal accelerations up to 0.44 m/s^2
    // change |a| by far less than the gate, so the apparent vertical (up to 2.6 deg off) leaks
    // in with the 10 s time constant. That is the limit of a same-IMU direction, not a bug.
    testing::SyntheticRig rig(42);
    Ahrs ahrs(AhrsConfig{}, AhrsSource::kAuto, testing::SyntheticRig::kGravity);
    Eigen::Vector3d mean_acc = Eigen::Vector3d::Zero();
    Eigen::Vector3d mean_gyr = Eigen::Vector3d::Zero();
    for (int i = 0; i < 200; ++i) {
        const ImuSample s = rig.imu(i / kRateHz);
        mean_acc += s.acc_mps2 / 200.0;
        mean_gyr += s.gyr_radps / 200.0;
    }
    ahrs.reset(mean_acc, mean_gyr, rig.imu(199 / kRateHz));
    double worst = 0.0;
    for (int i = 200; i < 30 * 200; ++i) {
        const double t = i / kRateHz;
        ahrs.update(rig.imu(t));
        worst = std::max(worst, angle_deg(ahrs.down_imu(), down_of(rig.rotation(t))));
    }
    std::printf("synthetic rig: worst tilt error %.3f deg\n", worst);
    EXPECT_TRUE(ahrs.valid());
    EXPECT_LT(worst, 2.0);
    EXPECT_GT(ahrs.corrections(), 5000U);
}

TEST(Ahrs, MessageOrientationIsUsedWhenValidAndTheSourceAllowsIt) {
    const Eigen::Quaterniond q(kTilt);
    ImuSample s;
    s.stamp_s = 1.0;
    s.acc_mps2 = Eigen::Vector3d(0.0, 0.0, kG);  // says level: the message must win
    s.has_orientation = true;
    s.q_world_imu = q;
    ImuSample s2 = s;
    s2.stamp_s = 1.005;
    for (const AhrsSource source : {AhrsSource::kAuto, AhrsSource::kMessage}) {
        Ahrs ahrs(AhrsConfig{}, source, kG);
        ahrs.reset(Eigen::Vector3d(0.0, 0.0, kG), Eigen::Vector3d::Zero(), s);
        ASSERT_TRUE(ahrs.valid());
        EXPECT_LT((ahrs.down_imu() - down_of(kTilt)).norm(), 1e-12);
        ahrs.update(s2);
        EXPECT_LT((ahrs.down_imu() - down_of(kTilt)).norm(), 1e-12);
        EXPECT_EQ(ahrs.message_samples(), 2U);
    }
    // The complementary source ignores it and starts from the window's mean acc.
    Ahrs comp(AhrsConfig{}, AhrsSource::kComplementary, kG);
    comp.reset(Eigen::Vector3d(0.0, 0.0, kG), Eigen::Vector3d::Zero(), s);
    comp.update(s2);
    EXPECT_LT((comp.down_imu() - Eigen::Vector3d(0.0, 0.0, -1.0)).norm(), 1e-12);
    EXPECT_EQ(comp.message_samples(), 0U);
    // Message only, and a sample without orientation: no direction until the next one.
    Ahrs msg(AhrsConfig{}, AhrsSource::kMessage, kG);
    msg.reset(Eigen::Vector3d(0.0, 0.0, kG), Eigen::Vector3d::Zero(), s);
    ImuSample plain = s2;
    plain.has_orientation = false;
    msg.update(plain);
    EXPECT_FALSE(msg.valid());
    ImuSample again = s;
    again.stamp_s = 1.01;
    msg.update(again);
    EXPECT_TRUE(msg.valid());
    // Auto falls back to the complementary filter without a break.
    Ahrs fallback(AhrsConfig{}, AhrsSource::kAuto, kG);
    fallback.reset(Eigen::Vector3d(0.0, 0.0, kG), Eigen::Vector3d::Zero(), s);
    fallback.update(plain);
    EXPECT_TRUE(fallback.valid());
    EXPECT_LT(angle_deg(fallback.down_imu(), down_of(kTilt)), 0.01);
}

TEST(Ahrs, ExtrapolatesWithTheLastRateAndIgnoresStaleSamples) {
    Ahrs ahrs(AhrsConfig{}, AhrsSource::kComplementary, kG);
    ImuSample s;
    s.stamp_s = 5.0;
    s.gyr_radps = Eigen::Vector3d(0.2, 0.0, 0.0);
    s.acc_mps2 = Eigen::Vector3d(0.0, 0.0, kG);
    ahrs.reset(s.acc_mps2, Eigen::Vector3d(0.1, 0.0, 0.0), s);
    // 0.1 rad/s about x after the bias for 0.5 s: d = Exp(-0.05 x) (0, 0, -1).
    const Eigen::Vector3d expect =
        so3_exp(Eigen::Vector3d(-0.05, 0.0, 0.0)) * Eigen::Vector3d(0, 0, -1);
    EXPECT_LT((ahrs.down_at(5.5) - expect).norm(), 1e-12);
    EXPECT_EQ(ahrs.down_at(4.0), ahrs.down_imu());
    ImuSample stale = s;
    stale.acc_mps2 = Eigen::Vector3d(kG, 0.0, 0.0);
    ahrs.update(stale);  // same stamp: ignored
    EXPECT_EQ(ahrs.corrections(), 0U);
    EXPECT_EQ(ahrs.stamp_s(), 5.0);
    // Before reset nothing happens.
    Ahrs idle(AhrsConfig{}, AhrsSource::kAuto, kG);
    idle.update(s);
    EXPECT_FALSE(idle.valid());
}

TEST(Ahrs, SourceNames) {
    AhrsSource s = AhrsSource::kMessage;
    const std::pair<const char*, AhrsSource> names[] = {
        {"auto", AhrsSource::kAuto},
        {"message", AhrsSource::kMessage},
        {"complementary", AhrsSource::kComplementary},
    };
    for (const auto& [name, source] : names) {
        EXPECT_TRUE(parse_ahrs_source(name, &s)) << name;
        EXPECT_EQ(s, source) << name;
    }
    EXPECT_FALSE(parse_ahrs_source("madgwick", &s));
    EXPECT_EQ(s, AhrsSource::kComplementary);
}

}  // namespace
}  // namespace plumb::core
