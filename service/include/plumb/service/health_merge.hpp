// Health as the daemon publishes it: the core monitor's status (correction gap, switch,
// divergence and resets) merged with what the pipeline counted on the way (IMU lost to a full
// ring, scans or results dropped, bad input rejected by the readers). One pure function, so
// Health over DDS and the CAN heartbeat report the same level and bits for the same record.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/core/health.hpp"
#include "plumb/service/pipeline.hpp"
#include "plumb/service/records.hpp"

namespace plumb::service {

// Bits the pipeline adds above the core's (core/health.hpp uses bits 0-7 and 8 + reason).
enum PipelineHealthBits : std::uint32_t {
    kHealthImuLost = 1U << 28,       // ERROR: IMU samples refused by a full ring (input lost)
    kHealthInputDropped = 1U << 29,  // WARN: scans dropped whole (ring full, late, oversized)
                                     // or results the publisher never saw
    kHealthPeerRefused = 1U << 27,   // DDS Security refused a remote participant (someone
                                     // knocked); informational: the level is unchanged, the
                                     // count is Health.dds_peers_refused, the log names it
};

// What decided the published level, for the one-line message.
enum class HealthCause : std::uint8_t { kOk, kImuLost, kMonitor, kDropped };

struct PublishedHealth {
    core::HealthLevel level = core::HealthLevel::kOk;
    std::uint32_t bits = 0;  // the core's bits | PipelineHealthBits
    HealthCause cause = HealthCause::kOk;
    double correction_gap_s = 0.0;
    // Bad input samples so far, all inputs (decoders, ordering checks, wire, CAN frames) plus
    // the estimator's own refusals.
    std::uint64_t imu_rejected = 0;
    std::uint64_t scans_rejected = 0;
};

// ERROR when IMU was lost (the estimator's input is then incomplete), otherwise the monitor's
// level, raised to WARN when scans or results were dropped.
PublishedHealth merge_health(const OutputRecord& record, const CountersSnapshot& counters) noexcept;

// What the CAN heartbeat frame carries, from the same merge.
struct HeartbeatStatus {
    core::HealthLevel level = core::HealthLevel::kOk;
    int layout = 0;  // core::LayoutId
    double correction_gap_s = 0.0;
    std::uint64_t resets = 0;
};
HeartbeatStatus heartbeat_status(const OutputRecord& record,
                                 const CountersSnapshot& counters) noexcept;

// The worst current condition in one line (Health.message).
std::string health_message(const PublishedHealth& health, const OutputRecord& record,
                           const CountersSnapshot& counters);

}  // namespace plumb::service
