// Turns the driver's outcomes into the OutputRecords the daemon's publisher sends (Odometry,
// Health, tf): the state and the covariances are copied out of the estimator on its thread, so
// the publisher never touches the estimator.
//
// Thread contract: the driver's thread only; nothing allocates.
#pragma once

#include <cstdint>

#include "plumb/core/estimator.hpp"
#include "plumb/service/any_estimator.hpp"
#include "plumb/service/driver.hpp"
#include "plumb/service/records.hpp"

namespace plumb::service {

class RecordBuilder {
  public:
    // `gyr_cov_rad2ps2`: the gyro white-noise variance added to the twist's angular block.
    explicit RecordBuilder(double gyr_cov_rad2ps2) : gyr_cov_(gyr_cov_rad2ps2) {}

    // Keeps the newest sample the estimator took (the twist's angular rate).
    void on_imu(const core::ImuSample& imu, core::ImuStatus status) noexcept;
    // The event about to be handed in: when it was taken and when its reader received it
    // (steady clock ns), copied into the records it produces (the latency breakdown).
    void set_trigger(std::int64_t taken_ns, std::int64_t arrival_ns) noexcept {
        trigger_ns_ = taken_ns;
        trigger_arrival_ns_ = arrival_ns;
    }

    // The record of one processed scan; valid until the next call.
    const OutputRecord& result(const AnyEstimator& est, const ScanOutcome& outcome) noexcept;
    // A health-only record between scans; valid until the next call.
    const OutputRecord& heartbeat(const AnyEstimator& est, const HeartbeatOutcome& beat) noexcept;

  private:
    void fill_state(const AnyEstimator& est) noexcept;

    double gyr_cov_;
    core::ImuSample last_imu_;
    std::int64_t trigger_ns_ = 0;
    std::int64_t trigger_arrival_ns_ = 0;
    OutputRecord out_;
};

}  // namespace plumb::service
