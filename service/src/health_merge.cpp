#include "plumb/service/health_merge.hpp"

#include <cstdio>

namespace plumb::service {

PublishedHealth merge_health(const OutputRecord& r, const CountersSnapshot& c) noexcept {
    PublishedHealth h;
    h.level = r.health.level;
    h.bits = r.health.bits;
    h.correction_gap_s = r.correction_gap_s;
    h.imu_rejected = c.imu_rejected + c.input_imu_rejected;
    h.scans_rejected = c.scan_queue_rejected + c.input_scans_rejected;
    if (c.imu_ring_full > 0) h.bits |= kHealthImuLost;
    if (c.drops() > c.imu_ring_full) h.bits |= kHealthInputDropped;
    if (c.peers_refused > 0) h.bits |= kHealthPeerRefused;
    if (c.imu_ring_full > 0) {
        h.level = core::HealthLevel::kError;
        h.cause = HealthCause::kImuLost;
    } else if (r.health.level != core::HealthLevel::kOk) {
        h.cause = HealthCause::kMonitor;
    } else if (c.drops() > 0) {
        h.level = core::HealthLevel::kWarn;
        h.cause = HealthCause::kDropped;
    }
    return h;
}

HeartbeatStatus heartbeat_status(const OutputRecord& r, const CountersSnapshot& c) noexcept {
    HeartbeatStatus s;
    s.level = merge_health(r, c).level;
    s.layout = static_cast<int>(r.health.layout);
    s.correction_gap_s = r.health.current_gap_s;
    s.resets = r.health.resets;
    return s;
}

std::string health_message(const PublishedHealth& h, const OutputRecord& r,
                           const CountersSnapshot& c) {
    char b[128];
    if (r.heartbeat && h.level != core::HealthLevel::kOk && h.cause != HealthCause::kImuLost) {
        std::snprintf(b, sizeof(b), "no correction for %.2f s: no scan result (sensor silent?)",
                      r.correction_gap_s);
        return b;
    }
    switch (h.cause) {
        case HealthCause::kImuLost:
            return std::to_string(c.imu_ring_full) + " IMU samples refused (ring full)";
        case HealthCause::kMonitor:
            std::snprintf(b, sizeof(b), "health %s, bits 0x%x", core::to_string(r.health.level),
                          r.health.bits);
            return b;
        case HealthCause::kDropped:
            return std::to_string(c.drops()) + " inputs or results dropped";
        case HealthCause::kOk:
            break;
    }
    return "ok";
}

}  // namespace plumb::service
