// The sensor-range check of one IMU sample (estimator.imu_max_gyr_radps / imu_max_acc_mps2), the
// one definition that core::Estimator::add_imu and the smoother's add_imu both call, so the two
// estimators refuse exactly the same samples (ImuStatus::kRejectedOutOfRange).
#pragma once

#include "plumb/core/config.hpp"
#include "plumb/core/types.hpp"

namespace plumb::core {

// True when no gyro axis exceeds max_gyr_radps and no accelerometer axis, times acc_scale (the
// initialiser's g-unit scale, 1 before it has detected one), exceeds max_acc_mps2. A value at
// the limit is within range. A non-finite axis compares false and passes here: callers refuse
// non-finite samples first (ImuStatus::kRejectedNonFinite).
inline bool imu_within_range(const ImuSample& sample, double acc_scale,
                             const EstimatorConfig& config) noexcept {
    return !(sample.gyr_radps.cwiseAbs().maxCoeff() > config.imu_max_gyr_radps ||
             sample.acc_mps2.cwiseAbs().maxCoeff() * acc_scale > config.imu_max_acc_mps2);
}

}  // namespace plumb::core
