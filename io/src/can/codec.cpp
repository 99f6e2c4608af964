// CAN frame codec: byte-level reads and writes, the IMU frame decoder and the heartbeat frame.
// Pure functions over CanFrame; the socket layer (socket.cpp) only moves frames.
#include <cmath>
#include <limits>
#include <string>

#include "plumb/io/can_codec.hpp"
#include "plumb/io/can_config_check.hpp"

namespace plumb::io {
namespace {

// Full range of a field of `bytes` bytes.
std::int64_t field_min(int bytes, bool is_signed) {
    return is_signed ? -(std::int64_t{1} << (8 * bytes - 1)) : 0;
}
std::int64_t field_max(int bytes, bool is_signed) {
    return is_signed ? (std::int64_t{1} << (8 * bytes - 1)) - 1
                     : (std::int64_t{1} << (8 * bytes)) - 1;
}

// The raw value whose decoding is nearest to `physical`, saturated to the field.
std::int64_t to_raw(double physical, double scale, double offset, int bytes, bool is_signed) {
    const double raw = std::round((physical - offset) / scale);
    const auto lo = static_cast<double>(field_min(bytes, is_signed));
    const auto hi = static_cast<double>(field_max(bytes, is_signed));
    if (!(raw >= lo)) return field_min(bytes, is_signed);  // also NaN
    if (raw > hi) return field_max(bytes, is_signed);
    return static_cast<std::int64_t>(raw);
}

std::uint8_t counter_mask(int bits) { return static_cast<std::uint8_t>((1U << bits) - 1U); }

void seal(CanChecksum kind, int checksum_byte, CanFrame* f) {
    if (kind == CanChecksum::kNone) return;
    f->data[checksum_byte] = can_checksum(kind, f->data.data(), f->len, checksum_byte);
}

}  // namespace

bool parse_can_checksum(std::string_view name, CanChecksum* out) {
    if (name == "none") {
        *out = CanChecksum::kNone;
    } else if (name == "xor") {
        *out = CanChecksum::kXor;
    } else if (name == "sum") {
        *out = CanChecksum::kSum;
    } else {
        return false;
    }
    return true;
}

std::uint8_t can_checksum(CanChecksum kind, const std::uint8_t* data, int len, int skip) {
    unsigned acc = 0;
    for (int i = 0; i < len; ++i) {
        if (i == skip) continue;
        acc = kind == CanChecksum::kXor ? acc ^ data[i] : acc + data[i];
    }
    return kind == CanChecksum::kNone ? 0 : static_cast<std::uint8_t>(acc & 0xFFU);
}

std::int64_t can_read_int(const std::uint8_t* data, int bytes, bool is_signed, bool big_endian) {
    std::uint64_t u = 0;
    for (int i = 0; i < bytes; ++i) {
        const std::uint8_t b = big_endian ? data[i] : data[bytes - 1 - i];
        u = (u << 8) | b;
    }
    if (is_signed && bytes < 8 && (u >> (8 * bytes - 1)) != 0) {
        u |= ~std::uint64_t{0} << (8 * bytes);  // sign-extend
    }
    return static_cast<std::int64_t>(u);
}

void can_write_int(std::int64_t value, std::uint8_t* data, int bytes, bool big_endian) {
    auto u = static_cast<std::uint64_t>(value);
    for (int i = 0; i < bytes; ++i) {
        const auto b = static_cast<std::uint8_t>(u & 0xFFU);
        data[big_endian ? bytes - 1 - i : i] = b;
        u >>= 8;
    }
}

std::string_view to_string(CanReject reason) {
    switch (reason) {
        case CanReject::kWrongDlc:
            return "wrong_dlc";
        case CanReject::kUnknownId:
            return "unknown_id";
        case CanReject::kCounterJump:
            return "counter_jump";
        case CanReject::kChecksumMismatch:
            return "checksum_mismatch";
        case CanReject::kPairMismatch:
            return "pair_mismatch";
    }
    return "unknown";
}

std::uint64_t CanRejectCounts::total() const {
    std::uint64_t sum = 0;
    for (const std::uint64_t c : count) sum += c;
    return sum;
}

Expected<ImuFrameMap> make_imu_frame_map(const CanConfig& config) {
    if (const CanConfigIssue issue = can_config_issue(config); !issue.ok()) {
        return Error{issue.key + ": " + issue.message};
    }
    const CanImuMapConfig& c = config.imu_map;
    ImuFrameMap m;
    m.combined = c.mode == "combined";
    m.extended = c.extended_ids;
    m.fd = c.fd;
    m.accel_id = static_cast<std::uint32_t>(c.accel_id);
    m.gyro_id = m.combined ? m.accel_id : static_cast<std::uint32_t>(c.gyro_id);
    m.dlc = c.dlc;
    m.value_bytes = c.value_bytes;
    m.is_signed = c.is_signed;
    m.big_endian = c.big_endian;
    for (int i = 0; i < 3; ++i) {
        m.accel_bytes[i] = static_cast<int>(c.accel_bytes[i]);
        m.gyro_bytes[i] = static_cast<int>(c.gyro_bytes[i]);
    }
    m.accel_scale = c.accel_scale_mps2;
    m.accel_offset = c.accel_offset_mps2;
    m.gyro_scale = c.gyro_scale_radps;
    m.gyro_offset = c.gyro_offset_radps;
    m.counter_byte = c.counter_byte;
    m.counter_bits = c.counter_bits;
    parse_can_checksum(c.checksum, &m.checksum);
    m.checksum_byte = c.checksum_byte;
    m.max_pair_dt_ns = static_cast<std::int64_t>(std::llround(c.max_pair_dt_s * 1e9));
    return m;
}

ImuFrameDecoder::Result ImuFrameDecoder::reject(CanReject r, CanReject* reason) {
    ++rejects_[r];
    if (reason != nullptr) *reason = r;
    return Result::kRejected;
}

bool ImuFrameDecoder::counter_ok(Counter* c, std::uint8_t value) {
    const std::uint8_t mask = counter_mask(map_.counter_bits);
    const std::uint8_t v = value & mask;
    const bool ok = !c->seen || v == static_cast<std::uint8_t>((c->last + 1U) & mask);
    // Resynchronise either way, so one lost frame costs one rejection, not all that follow.
    c->seen = true;
    c->last = v;
    return ok;
}

Eigen::Vector3d ImuFrameDecoder::read_vec(const CanFrame& f, const std::array<int, 3>& bytes,
                                          const Eigen::Vector3d& scale,
                                          const Eigen::Vector3d& offset) const {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
        const std::int64_t raw = can_read_int(f.data.data() + bytes[i], map_.value_bytes,
                                              map_.is_signed, map_.big_endian);
        v[i] = static_cast<double>(raw) * scale[i] + offset[i];
    }
    return v;
}

ImuFrameDecoder::Result ImuFrameDecoder::push(const CanFrame& frame, core::ImuSample* out,
                                              CanReject* reason) {
    const bool is_accel = frame.id == map_.accel_id;
    const bool is_gyro = !map_.combined && frame.id == map_.gyro_id;
    if (frame.extended != map_.extended || (!is_accel && !is_gyro)) {
        return reject(CanReject::kUnknownId, reason);
    }
    if (frame.len != map_.dlc) return reject(CanReject::kWrongDlc, reason);
    if (map_.checksum != CanChecksum::kNone &&
        frame.data[map_.checksum_byte] !=
            can_checksum(map_.checksum, frame.data.data(), frame.len, map_.checksum_byte)) {
        return reject(CanReject::kChecksumMismatch, reason);
    }
    if (map_.counter_byte >= 0 &&
        !counter_ok(is_accel ? &accel_counter_ : &gyro_counter_, frame.data[map_.counter_byte])) {
        return reject(CanReject::kCounterJump, reason);
    }

    if (map_.combined) {
        out->stamp_s = static_cast<double>(frame.stamp_ns) * 1e-9;
        out->acc_mps2 = read_vec(frame, map_.accel_bytes, map_.accel_scale, map_.accel_offset);
        out->gyr_radps = read_vec(frame, map_.gyro_bytes, map_.gyro_scale, map_.gyro_offset);
        ++samples_;
        return Result::kSample;
    }

    Pending& mine = is_accel ? accel_ : gyro_;
    Pending& other = is_accel ? gyro_ : accel_;
    // A frame of the same kind still waiting never found its partner.
    if (mine.valid) ++rejects_[CanReject::kPairMismatch];
    mine.valid = true;
    mine.stamp_ns = frame.stamp_ns;
    mine.value = is_accel ? read_vec(frame, map_.accel_bytes, map_.accel_scale, map_.accel_offset)
                          : read_vec(frame, map_.gyro_bytes, map_.gyro_scale, map_.gyro_offset);
    if (!other.valid) return Result::kPending;
    const std::int64_t dt_ns = mine.stamp_ns - other.stamp_ns;
    if (dt_ns > map_.max_pair_dt_ns || dt_ns < -map_.max_pair_dt_ns) {
        // The older frame cannot pair with anything newer than this one: drop it, keep this.
        ++rejects_[CanReject::kPairMismatch];
        other.valid = false;
        return Result::kPending;
    }
    // Midpoint in integer ns first: a double of epoch seconds cannot hold ns.
    const std::int64_t mid_ns = other.stamp_ns + (mine.stamp_ns - other.stamp_ns) / 2;
    out->stamp_s = static_cast<double>(mid_ns) * 1e-9;
    out->acc_mps2 = accel_.value;
    out->gyr_radps = gyro_.value;
    accel_.valid = false;
    gyro_.valid = false;
    ++samples_;
    return Result::kSample;
}

void ImuFrameDecoder::reset() {
    accel_ = Pending{};
    gyro_ = Pending{};
    accel_counter_ = Counter{};
    gyro_counter_ = Counter{};
}

int encode_imu_frames(const ImuFrameMap& map, const core::ImuSample& sample, std::uint8_t counter,
                      CanFrame* accel_frame, CanFrame* gyro_frame) {
    const auto fill = [&](CanFrame* f, std::uint32_t id) {
        *f = CanFrame{};
        f->id = id;
        f->extended = map.extended;
        f->fd = map.fd;
        f->len = static_cast<std::uint8_t>(map.dlc);
        if (map.counter_byte >= 0) {
            f->data[map.counter_byte] = counter & counter_mask(map.counter_bits);
        }
    };
    const auto put = [&](CanFrame* f, const std::array<int, 3>& bytes, const Eigen::Vector3d& v,
                         const Eigen::Vector3d& scale, const Eigen::Vector3d& offset) {
        for (int i = 0; i < 3; ++i) {
            can_write_int(to_raw(v[i], scale[i], offset[i], map.value_bytes, map.is_signed),
                          f->data.data() + bytes[i], map.value_bytes, map.big_endian);
        }
    };
    fill(accel_frame, map.accel_id);
    put(accel_frame, map.accel_bytes, sample.acc_mps2, map.accel_scale, map.accel_offset);
    if (map.combined) {
        put(accel_frame, map.gyro_bytes, sample.gyr_radps, map.gyro_scale, map.gyro_offset);
        seal(map.checksum, map.checksum_byte, accel_frame);
        return 1;
    }
    seal(map.checksum, map.checksum_byte, accel_frame);
    fill(gyro_frame, map.gyro_id);
    put(gyro_frame, map.gyro_bytes, sample.gyr_radps, map.gyro_scale, map.gyro_offset);
    seal(map.checksum, map.checksum_byte, gyro_frame);
    return 2;
}

std::uint16_t heartbeat_gap_ms(double correction_gap_s) {
    if (!std::isfinite(correction_gap_s)) return kHeartbeatSaturated;
    const double ms = std::round(correction_gap_s * 1e3);
    if (ms <= 0.0) return 0;
    if (ms >= kHeartbeatSaturated) return kHeartbeatSaturated;
    return static_cast<std::uint16_t>(ms);
}

std::uint16_t heartbeat_resets(std::uint64_t resets) {
    return resets >= kHeartbeatSaturated ? kHeartbeatSaturated : static_cast<std::uint16_t>(resets);
}

Expected<HeartbeatMap> make_heartbeat_map(const CanConfig& config) {
    if (const CanConfigIssue issue = can_config_issue(config); !issue.ok()) {
        return Error{issue.key + ": " + issue.message};
    }
    HeartbeatMap m;
    m.id = static_cast<std::uint32_t>(config.heartbeat.id);
    m.extended = config.heartbeat.extended_id;
    parse_can_checksum(config.heartbeat.checksum, &m.checksum);
    return m;
}

CanFrame encode_heartbeat(const HeartbeatMap& map, const Heartbeat& hb) {
    CanFrame f;
    f.id = map.id;
    f.extended = map.extended;
    f.len = kHeartbeatBytes;
    f.data[0] = static_cast<std::uint8_t>(hb.level);
    f.data[1] = hb.layout;
    can_write_int(hb.gap_ms, &f.data[2], 2, false);
    can_write_int(hb.resets, &f.data[4], 2, false);
    f.data[6] = hb.counter;
    f.data[7] = can_checksum(map.checksum, f.data.data(), 7, -1);
    return f;
}

bool decode_heartbeat(const HeartbeatMap& map, const CanFrame& frame, Heartbeat* out,
                      CanReject* reason) {
    const auto fail = [&](CanReject r) {
        if (reason != nullptr) *reason = r;
        return false;
    };
    if (frame.id != map.id || frame.extended != map.extended) return fail(CanReject::kUnknownId);
    if (frame.len != kHeartbeatBytes) return fail(CanReject::kWrongDlc);
    if (frame.data[7] != can_checksum(map.checksum, frame.data.data(), 7, -1)) {
        return fail(CanReject::kChecksumMismatch);
    }
    out->level = static_cast<HeartbeatLevel>(frame.data[0]);
    out->layout = frame.data[1];
    out->gap_ms = static_cast<std::uint16_t>(can_read_int(&frame.data[2], 2, false, false));
    out->resets = static_cast<std::uint16_t>(can_read_int(&frame.data[4], 2, false, false));
    out->counter = frame.data[6];
    return true;
}

}  // namespace plumb::io
