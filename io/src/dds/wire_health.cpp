// plumb's own Health message (io/idl/plumb_msgs.idl) on the wire.
#include <string>

#include "wire.hpp"

namespace plumb::io::dds_detail {

namespace {

// The Health fields that are plain numbers of one name in the IDL struct and in HealthSample,
// copied alike both ways: one list, so a field added to the IDL is added once.
template <class Src, class Dst>
void copy_numbers(const Src& s, Dst* d) {
    d->status_bits = s.status_bits;
    d->dim = s.dim;
    d->gravity_norm_mps2 = s.gravity_norm_mps2;
    d->correction_gap_s = s.correction_gap_s;
    d->correction_gap_longest_s = s.correction_gap_longest_s;
    d->effective_points = s.effective_points;
    d->corrections = s.corrections;
    d->rejections = s.rejections;
    d->resets = s.resets;
    d->switches = s.switches;
    d->imu_received = s.imu_received;
    d->scans_received = s.scans_received;
    d->imu_dropped = s.imu_dropped;
    d->scans_dropped = s.scans_dropped;
    d->imu_rejected = s.imu_rejected;
    d->scans_rejected = s.scans_rejected;
    d->points_nonfinite = s.points_nonfinite;
    d->heartbeat = s.heartbeat;
    d->core_ms_last = s.core_ms_last;
    d->core_ms_p50 = s.core_ms_p50;
    d->core_ms_p99 = s.core_ms_p99;
    d->latency_ms_last = s.latency_ms_last;
    d->latency_ms_p50 = s.latency_ms_p50;
    d->latency_ms_p99 = s.latency_ms_p99;
    d->scan_rate_hz = s.scan_rate_hz;
    d->dds_peers_refused = s.dds_peers_refused;
}

}  // namespace

Status Wire<HealthSample>::to_wire(const HealthSample& m, Type* w, Scratch* /*s*/) {
    const Status h = header_to_wire(m.stamp_ns, m.frame_id, &w->header);
    if (!h) return h;
    if (!stamp_to_wire(m.last_switch_stamp_ns, &w->last_switch_stamp)) {
        return Error{"last switch " + stamp_error(m.last_switch_stamp_ns)};
    }
    w->level = static_cast<std::uint8_t>(m.level);
    copy_numbers(m, w);
    w->message = wire_str(m.message);
    w->layout = wire_str(m.layout);
    vec_to_wire(m.gravity_mps2, &w->gravity_mps2);
    vec_to_wire(m.bias_acc_mps2, &w->bias_acc_mps2);
    vec_to_wire(m.bias_gyr_radps, &w->bias_gyr_radps);
    vec_to_wire(m.velocity_mps, &w->velocity_mps);
    w->last_reset_reason = wire_str(m.last_reset_reason);
    w->layout_before = wire_str(m.layout_before);
    w->layout_after = wire_str(m.layout_after);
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
    copy_numbers(w, out);
    out->message.assign(c_str(w.message));
    out->layout.assign(c_str(w.layout));
    out->gravity_mps2 = vec_from_wire(w.gravity_mps2);
    out->bias_acc_mps2 = vec_from_wire(w.bias_acc_mps2);
    out->bias_gyr_radps = vec_from_wire(w.bias_gyr_radps);
    out->velocity_mps = vec_from_wire(w.velocity_mps);
    out->last_reset_reason.assign(c_str(w.last_reset_reason));
    out->last_switch_stamp_ns = stamp_from_wire(w.last_switch_stamp);
    out->layout_before.assign(c_str(w.layout_before));
    out->layout_after.assign(c_str(w.layout_after));
    return true;
}

}  // namespace plumb::io::dds_detail
