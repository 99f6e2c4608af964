// The body-frame down direction from the IMU alone (DESIGN.md §2, gravity-direction factor):
// either the attitude the IMU message reported, or a built-in complementary filter that
// integrates the bias-corrected gyro and pulls the tilt toward the accelerometer direction while
// the specific force is close to |g|. Two degrees of freedom only (no yaw), fixed-size
// arithmetic, no allocation; the estimator steps it once per IMU sample it consumes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string_view>

#include "plumb/core/config.hpp"
#include "plumb/core/types.hpp"

namespace plumb::core {

enum class AhrsSource : std::uint8_t {
    kAuto = 0,       // the message's orientation when valid, otherwise the complementary filter
    kMessage,        // only the message's orientation (no direction while a message has none)
    kComplementary,  // only the complementary filter, even when messages carry an orientation
};

// Parses estimator.ahrs.source ("auto" | "message" | "complementary"); false when unknown.
bool parse_ahrs_source(std::string_view name, AhrsSource* out) noexcept;

class Ahrs {
  public:
    Ahrs() = default;
    Ahrs(const AhrsConfig& config, AhrsSource source, double gravity_mps2) noexcept
        : source_(source),
          gain_per_s_(config.gain_per_s),
          acc_gate_mps2_(config.acc_gate_mps2),
          gravity_mps2_(gravity_mps2) {}

    // Starts from the static window: down = -mean_acc / |mean_acc|, gyro bias b_g0 (kept for the
    // whole run: the AHRS does not take the filter's estimate, so the factor stays a measurement
    // independent of the state it corrects). `last` is the newest sample of the window; its
    // orientation is taken when the source allows.
    void reset(const Eigen::Vector3d& mean_acc_mps2, const Eigen::Vector3d& bias_gyr_radps,
               const ImuSample& last) noexcept;

    // One sample, acc in m/s^2 (after the estimator's unit scaling), stamps increasing. Samples
    // before reset() or not after the previous one are ignored.
    void update(const ImuSample& s) noexcept;

    // A down direction is available (reset done, and for kMessage the last sample had one).
    bool valid() const noexcept { return initialized_ && valid_; }
    // Unit down direction in the IMU frame at stamp_s().
    const Eigen::Vector3d& down_imu() const noexcept { return down_imu_; }
    // Down direction at `stamp_s`, extrapolated from stamp_s() with the last bias-corrected gyro
    // (no acc correction); stamps at or before stamp_s() return down_imu().
    Eigen::Vector3d down_at(double stamp_s) const noexcept;
    double stamp_s() const noexcept { return stamp_s_; }
    AhrsSource source() const noexcept { return source_; }

    // Counters: samples whose orientation was taken, tilt corrections applied, samples the acc
    // gate refused (| |a| - |g| | above the gate).
    std::uint64_t message_samples() const noexcept { return message_samples_; }
    std::uint64_t corrections() const noexcept { return corrections_; }
    std::uint64_t gated() const noexcept { return gated_; }

  private:
    bool take_message(const ImuSample& s) noexcept;

    AhrsSource source_ = AhrsSource::kAuto;
    double gain_per_s_ = 0.1;
    double acc_gate_mps2_ = 0.3;
    double gravity_mps2_ = 9.809;

    bool initialized_ = false;
    bool valid_ = false;
    double stamp_s_ = 0.0;
    Eigen::Vector3d down_imu_ = Eigen::Vector3d(0.0, 0.0, -1.0);
    Eigen::Vector3d bias_gyr_radps_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d last_gyr_radps_ = Eigen::Vector3d::Zero();   // raw, for the midpoint
    Eigen::Vector3d last_rate_radps_ = Eigen::Vector3d::Zero();  // bias-corrected, extrapolation
    std::uint64_t message_samples_ = 0;
    std::uint64_t corrections_ = 0;
    std::uint64_t gated_ = 0;
};

}  // namespace plumb::core
