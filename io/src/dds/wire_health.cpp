// plumb's own Health message (io/idl/plumb_msgs.idl) on the wire.
#include <string>

#include "wire.hpp"

namespace plumb::io::dds_detail {

Status Wire<HealthSample>::to_wire(const HealthSample& m, Type* w, Scratch* /*s*/) {
    const Status h = header_to_wire(m.stamp_ns, m.frame_id, &w->header);
    if (!h) return h;
    if (!stamp_to_wire(m.last_switch_stamp_ns, &w->last_switch_stamp)) {
        return Error{"last switch " + stamp_error(m.last_switch_stamp_ns)};
    }
    w->level = static_cast<std::uint8_t>(m.level);
    w->status_bits = m.status_bits;
    w->message = wire_str(m.message);
    w->layout = wire_str(m.layout);
    w->dim = m.dim;
    vec_to_wire(m.gravity_mps2, &w->gravity_mps2);
    w->gravity_norm_mps2 = m.gravity_norm_mps2;
    vec_to_wire(m.bias_acc_mps2, &w->bias_acc_mps2);
    vec_to_wire(m.bias_gyr_radps, &w->bias_gyr_radps);
    vec_to_wire(m.velocity_mps, &w->velocity_mps);
    w->correction_gap_s = m.correction_gap_s;
    w->correction_gap_longest_s = m.correction_gap_longest_s;
    w->effective_points = m.effective_points;
    w->corrections = m.corrections;
    w->rejections = m.rejections;
    w->resets = m.resets;
    w->last_reset_reason = wire_str(m.last_reset_reason);
    w->switches = m.switches;
    w->layout_before = wire_str(m.layout_before);
    w->layout_after = wire_str(m.layout_after);
    w->imu_received = m.imu_received;
    w->scans_received = m.scans_received;
    w->imu_dropped = m.imu_dropped;
    w->scans_dropped = m.scans_dropped;
    w->imu_rejected = m.imu_rejected;
    w->scans_rejected = m.scans_rejected;
    w->points_nonfinite = m.points_nonfinite;
    w->heartbeat = m.heartbeat;
    w->core_ms_last = m.core_ms_last;
    w->core_ms_p50 = m.core_ms_p50;
    w->core_ms_p99 = m.core_ms_p99;
    w->latency_ms_last = m.latency_ms_last;
    w->latency_ms_p50 = m.latency_ms_p50;
    w->latency_ms_p99 = m.latency_ms_p99;
    w->scan_rate_hz = m.scan_rate_hz;
    return Ok{};
}

bool Wire<HealthSample>::from_wire(const Type& w, const DdsReaderLimits& /*limits*/,
                                   HealthSample* out, Rejection* r) {
    if (w.level > static_cast<std::uint8_t>(HealthLevel::kError)) {
        r->reason = "health_bad_level";
        r->detail = "level " + std::to_string(w.level) + " is not 0 (OK), 1 (WARN), 2 (ERROR)";
        return false;
    }
    out->stamp_ns = stamp_from_wire(w.header.stamp);
    out->frame_id.assign(c_str(w.header.frame_id));
    out->level = static_cast<HealthLevel>(w.level);
    out->status_bits = w.status_bits;
    out->message.assign(c_str(w.message));
    out->layout.assign(c_str(w.layout));
    out->dim = w.dim;
    out->gravity_mps2 = vec_from_wire(w.gravity_mps2);
    out->gravity_norm_mps2 = w.gravity_norm_mps2;
    out->bias_acc_mps2 = vec_from_wire(w.bias_acc_mps2);
    out->bias_gyr_radps = vec_from_wire(w.bias_gyr_radps);
    out->velocity_mps = vec_from_wire(w.velocity_mps);
    out->correction_gap_s = w.correction_gap_s;
    out->correction_gap_longest_s = w.correction_gap_longest_s;
    out->effective_points = w.effective_points;
    out->corrections = w.corrections;
    out->rejections = w.rejections;
    out->resets = w.resets;
    out->last_reset_reason.assign(c_str(w.last_reset_reason));
    out->switches = w.switches;
    out->last_switch_stamp_ns = stamp_from_wire(w.last_switch_stamp);
    out->layout_before.assign(c_str(w.layout_before));
    out->layout_after.assign(c_str(w.layout_after));
    out->imu_received = w.imu_received;
    out->scans_received = w.scans_received;
    out->imu_dropped = w.imu_dropped;
    out->scans_dropped = w.scans_dropped;
    out->imu_rejected = w.imu_rejected;
    out->scans_rejected = w.scans_rejected;
    out->points_nonfinite = w.points_nonfinite;
    out->heartbeat = w.heartbeat;
    out->core_ms_last = w.core_ms_last;
    out->core_ms_p50 = w.core_ms_p50;
    out->core_ms_p99 = w.core_ms_p99;
    out->latency_ms_last = w.latency_ms_last;
    out->latency_ms_p50 = w.latency_ms_p50;
    out->latency_ms_p99 = w.latency_ms_p99;
    out->scan_rate_hz = w.scan_rate_hz;
    return true;
}

}  // namespace plumb::io::dds_detail
