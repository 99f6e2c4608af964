// sensor_msgs/Imu orientation into core::ImuSample for the AHRS: taken only when the message
// says it is provided (orientation_covariance[0] != -1) and the quaternion is a finite unit
// one; otherwise the sample carries none and the AHRS runs its complementary filter.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "plumb/io/decode.hpp"
#include "plumb/io/diagnostics.hpp"
#include "plumb/io/encode.hpp"

namespace plumb::io {
namespace {

ImuMsg message(const Eigen::Quaterniond& q, double cov0) {
    ImuMsg msg;
    msg.header.stamp_ns = 1700000000123456789LL;
    msg.orientation = q;
    msg.orientation_covariance.fill(0.0);
    msg.orientation_covariance[0] = cov0;
    msg.angular_velocity_radps = {0.01, -0.02, 0.03};
    msg.linear_acceleration_mps2 = {0.1, 0.2, 9.8};
    return msg;
}

core::ImuSample decode(const ImuMsg& msg) {
    core::ImuSample out;
    Diagnostics diag;
    EXPECT_TRUE(decode_imu(msg, "/imu", &out, &diag));
    EXPECT_EQ(diag.messages().size(), 0U);
    return out;
}

const Eigen::Quaterniond kTilted(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));

TEST(ImuOrientation, ProvidedUnitQuaternionIsTaken) {
    // Covariance unknown (all zero, REP 145) or given: both mean "provided".
    for (const double cov0 : {0.0, 1e-4}) {
        const core::ImuSample s = decode(message(kTilted, cov0));
        EXPECT_TRUE(s.has_orientation);
        EXPECT_LT((s.q_world_imu.coeffs() - kTilted.coeffs()).norm(), 1e-15);
    }
    // A float32 driver's rounding is within tolerance and is normalised away.
    Eigen::Quaterniond rounded = kTilted;
    rounded.coeffs() *= 1.0 + 2e-7;
    const core::ImuSample s = decode(message(rounded, 0.0));
    EXPECT_TRUE(s.has_orientation);
    EXPECT_NEAR(s.q_world_imu.norm(), 1.0, 1e-15);
}

TEST(ImuOrientation, NotProvidedOrNotAUnitQuaternionIsNone) {
    EXPECT_FALSE(decode(message(kTilted, -1.0)).has_orientation);
    // Drivers without an estimate often send a zero quaternion.
    EXPECT_FALSE(decode(message(Eigen::Quaterniond(0, 0, 0, 0), 0.0)).has_orientation);
    Eigen::Quaterniond scaled = kTilted;
    scaled.coeffs() *= 1.01;
    EXPECT_FALSE(decode(message(scaled, 0.0)).has_orientation);
    Eigen::Quaterniond nan = kTilted;
    nan.x() = std::numeric_limits<double>::quiet_NaN();
    const core::ImuSample s = decode(message(nan, 0.0));
    EXPECT_FALSE(s.has_orientation);
    EXPECT_TRUE(s.q_world_imu.coeffs().allFinite());  // never a NaN into the core
    // The gyro and acc of such a sample are still used.
    EXPECT_EQ(s.acc_mps2, Eigen::Vector3d(0.1, 0.2, 9.8));
}

TEST(ImuOrientation, OurOwnEncoderWritesNoneAndDecodesToNone) {
    core::ImuSample in;
    in.stamp_s = 12.5;
    in.acc_mps2 = {0.0, 0.0, 9.8};
    const ImuMsg msg = encode_imu(in, Header{});
    EXPECT_FALSE(decode(msg).has_orientation);
}

}  // namespace
}  // namespace plumb::io
