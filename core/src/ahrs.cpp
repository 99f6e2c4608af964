#include "plumb/core/ahrs.hpp"

#include <algorithm>
#include <cmath>

#include "plumb/core/so3.hpp"

namespace plumb::core {

bool parse_ahrs_source(std::string_view name, AhrsSource* out) noexcept {
    if (name == "auto") {
        *out = AhrsSource::kAuto;
    } else if (name == "message") {
        *out = AhrsSource::kMessage;
    } else if (name == "complementary") {
        *out = AhrsSource::kComplementary;
    } else {
        return false;
    }
    return true;
}

bool Ahrs::take_message(const ImuSample& s) noexcept {
    if (source_ == AhrsSource::kComplementary || !s.has_orientation) return false;
    // R_world_imu^T times the world down axis of the sensor's z-up frame.
    down_imu_ = (s.q_world_imu.conjugate() * Eigen::Vector3d(0.0, 0.0, -1.0)).normalized();
    ++message_samples_;
    return true;
}

void Ahrs::reset(const Eigen::Vector3d& mean_acc_mps2, const Eigen::Vector3d& bias_gyr_radps,
                 const ImuSample& last) noexcept {
    initialized_ = true;
    stamp_s_ = last.stamp_s;
    bias_gyr_radps_ = bias_gyr_radps;
    last_gyr_radps_ = last.gyr_radps;
    last_rate_radps_ = last.gyr_radps - bias_gyr_radps;
    const double n = mean_acc_mps2.norm();
    // The specific force at rest points up: down is its opposite (the direction of g0).
    down_imu_ = n > 0.0 ? Eigen::Vector3d(-mean_acc_mps2 / n) : Eigen::Vector3d(0.0, 0.0, -1.0);
    valid_ = source_ != AhrsSource::kMessage;
    if (take_message(last)) valid_ = true;
}

void Ahrs::update(const ImuSample& s) noexcept {
    if (!initialized_) return;
    const double dt = s.stamp_s - stamp_s_;
    if (!(dt > 0.0)) return;
    // Propagation as the filter does it (midpoint of two samples): d_imu = R^T e_down evolves
    // as d' = Exp(-w dt) d for R' = R Exp(w dt).
    const Eigen::Vector3d rate = 0.5 * (last_gyr_radps_ + s.gyr_radps) - bias_gyr_radps_;
    down_imu_ = (so3_exp(-rate * dt) * down_imu_).normalized();
    stamp_s_ = s.stamp_s;
    last_gyr_radps_ = s.gyr_radps;
    last_rate_radps_ = s.gyr_radps - bias_gyr_radps_;
    if (take_message(s)) {
        valid_ = true;
        return;
    }
    if (source_ == AhrsSource::kMessage) {
        valid_ = false;
        return;
    }
    valid_ = true;
    const double acc_norm = s.acc_mps2.norm();
    if (!(std::abs(acc_norm - gravity_mps2_) <= acc_gate_mps2_) || !(acc_norm > 0.0)) {
        ++gated_;
        return;
    }
    // Rotate d toward the measured down direction m = -a/|a| by a fraction of the angle
    // between them (a first-order complementary filter on S2).
    const Eigen::Vector3d m = -s.acc_mps2 / acc_norm;
    const Eigen::Vector3d c = down_imu_.cross(m);
    const double sin_angle = c.norm();
    if (sin_angle < 1e-15) return;
    const double angle = std::atan2(sin_angle, down_imu_.dot(m));
    const double k = std::min(1.0, gain_per_s_ * dt);
    down_imu_ = (so3_exp(c * (k * angle / sin_angle)) * down_imu_).normalized();
    ++corrections_;
}

Eigen::Vector3d Ahrs::down_at(double stamp_s) const noexcept {
    const double dt = stamp_s - stamp_s_;
    if (!(dt > 0.0)) return down_imu_;
    return (so3_exp(-last_rate_radps_ * dt) * down_imu_).normalized();
}

}  // namespace plumb::core
