// The structural rules of CanConfig, shared by the config loader (which blames the key's line)
// and the CAN codec (which refuses a map it cannot read safely). Header-only so the codec stays
// free of the YAML loader: the VM test links the codec statically without it.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include "plumb/io/can_config.hpp"

namespace plumb::io {

// The first structural problem of a CanConfig: `key` is the config path at fault
// ("can.imu_map.dlc"), empty when there is none; `related` the keys the rule ties it to (the
// loader blames whichever of them the file wrote last).
struct CanConfigIssue {
    std::string key;
    std::string message;
    std::array<const char*, 3> related{};
    bool ok() const { return key.empty(); }
};

namespace can_detail {

inline constexpr std::uint32_t kStandardIdMax = 0x7FF;       // 11-bit
inline constexpr std::uint32_t kExtendedIdMax = 0x1FFFFFFF;  // 29-bit
inline constexpr int kClassicMaxDlc = 8;
inline constexpr int kFdMaxDlc = 64;
inline constexpr int kMaxInterfaceName = 15;  // IFNAMSIZ - 1

// CAN FD carries 0..8, 12, 16, 20, 24, 32, 48 or 64 data bytes.
constexpr bool valid_fd_length(int n) {
    return (n >= 0 && n <= 8) || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 ||
           n == 64;
}

inline bool valid_checksum_name(const std::string& s) {
    return s == "none" || s == "xor" || s == "sum";
}

inline std::string hex(long long v) {
    static const char kDigits[] = "0123456789ABCDEF";
    std::string s;
    do {
        s.insert(s.begin(), kDigits[v & 0xF]);
        v >>= 4;
    } while (v > 0);
    return "0x" + s;
}

inline CanConfigIssue id_issue(const char* key, int id, bool extended, const char* kind_key) {
    const long long max = extended ? kExtendedIdMax : kStandardIdMax;
    if (id < 0 || id > max) {
        return {key,
                "expected an " + std::string(extended ? "extended (29-bit)" : "standard (11-bit)") +
                    " id in [0, " + std::to_string(max) + "] (" + hex(max) + "), got " +
                    std::to_string(id),
                {kind_key}};
    }
    return {};
}

}  // namespace can_detail

inline CanConfigIssue can_config_issue(const CanConfig& c) {
    using namespace can_detail;  // NOLINT(google-build-using-namespace): local to this function
    const CanImuMapConfig& m = c.imu_map;
    if (c.interface.empty() || c.interface.size() > kMaxInterfaceName) {
        return {"can.interface", "expected an interface name of 1 to " +
                                     std::to_string(kMaxInterfaceName) + " characters, got \"" +
                                     c.interface + "\""};
    }
    if (m.mode != "split" && m.mode != "combined") {
        return {"can.imu_map.mode", "expected split or combined, got \"" + m.mode + "\""};
    }
    const bool split = m.mode == "split";
    if (auto i = id_issue("can.imu_map.accel_id", m.accel_id, m.extended_ids,
                          "can.imu_map.extended_ids");
        !i.ok())
        return i;
    if (split) {
        if (auto i = id_issue("can.imu_map.gyro_id", m.gyro_id, m.extended_ids,
                              "can.imu_map.extended_ids");
            !i.ok())
            return i;
        if (m.gyro_id == m.accel_id) {
            return {"can.imu_map.gyro_id",
                    "split mode needs distinct accel and gyro ids, both are " +
                        std::to_string(m.accel_id),
                    {"can.imu_map.accel_id", "can.imu_map.mode"}};
        }
    }
    const int max_dlc = m.fd ? kFdMaxDlc : kClassicMaxDlc;
    if (m.dlc < 1 || m.dlc > max_dlc || (m.fd && !valid_fd_length(m.dlc))) {
        return {"can.imu_map.dlc",
                m.fd ? "expected a CAN FD length (1..8, 12, 16, 20, 24, 32, 48, 64), got " +
                           std::to_string(m.dlc)
                     : "expected 1..8 data bytes for classic CAN (set can.imu_map.fd for more), "
                       "got " +
                           std::to_string(m.dlc),
                {"can.imu_map.fd"}};
    }
    if (m.value_bytes != 1 && m.value_bytes != 2 && m.value_bytes != 4) {
        return {"can.imu_map.value_bytes",
                "expected 1, 2 or 4, got " + std::to_string(m.value_bytes)};
    }
    if (!valid_checksum_name(m.checksum)) {
        return {"can.imu_map.checksum", "expected none, xor or sum, got \"" + m.checksum + "\""};
    }
    if (m.counter_bits < 1 || m.counter_bits > 8) {
        return {"can.imu_map.counter_bits", "expected 1..8, got " + std::to_string(m.counter_bits)};
    }
    // Bytes used in each frame, to catch fields that overlap each other, the counter or the
    // checksum: the accel frame is index 0, the gyro frame 1 (the same frame when combined).
    std::array<std::array<const char*, kFdMaxDlc>, 2> owner{};
    const auto claim = [&](int frame, int first, int count, const char* key) -> CanConfigIssue {
        if (first < 0 || first + count > m.dlc) {
            return {key,
                    "byte " + std::to_string(first) +
                        (count > 1 ? ".." + std::to_string(first + count - 1) : "") +
                        " lies outside the " + std::to_string(m.dlc) +
                        "-byte frame (can.imu_map.dlc)",
                    {"can.imu_map.dlc", "can.imu_map.value_bytes"}};
        }
        for (int b = first; b < first + count; ++b) {
            if (owner[frame][b] != nullptr) {
                return {key,
                        "byte " + std::to_string(b) + " is already used by " + owner[frame][b],
                        {owner[frame][b], "can.imu_map.value_bytes", "can.imu_map.mode"}};
            }
            owner[frame][b] = key;
        }
        return {};
    };
    const int gyro_frame = split ? 1 : 0;
    for (int f = 0; f < (split ? 2 : 1); ++f) {
        if (m.counter_byte >= 0) {
            if (auto i = claim(f, m.counter_byte, 1, "can.imu_map.counter_byte"); !i.ok()) return i;
        } else if (m.counter_byte != -1) {
            return {"can.imu_map.counter_byte", "expected -1 (no counter) or a byte offset, got " +
                                                    std::to_string(m.counter_byte)};
        }
        if (m.checksum != "none") {
            if (auto i = claim(f, m.checksum_byte, 1, "can.imu_map.checksum_byte"); !i.ok()) {
                return i;
            }
        }
    }
    struct Triple {
        const Eigen::Vector3d* bytes;
        int frame;
        const char* key;
    };
    for (const Triple& t : {Triple{&m.accel_bytes, 0, "can.imu_map.accel_bytes"},
                            Triple{&m.gyro_bytes, gyro_frame, "can.imu_map.gyro_bytes"}}) {
        for (int axis = 0; axis < 3; ++axis) {
            const double b = (*t.bytes)[axis];
            if (!std::isfinite(b) || b != std::floor(b) || b < 0 || b > kFdMaxDlc) {
                return {t.key, "expected whole byte offsets, got " + std::to_string(b)};
            }
            if (auto i = claim(t.frame, static_cast<int>(b), m.value_bytes, t.key); !i.ok()) {
                return i;
            }
        }
    }
    struct Scale {
        const Eigen::Vector3d* v;
        const char* key;
    };
    for (const Scale& s : {Scale{&m.accel_scale_mps2, "can.imu_map.accel_scale"},
                           Scale{&m.gyro_scale_radps, "can.imu_map.gyro_scale"}}) {
        if (!s.v->allFinite() || (s.v->array() == 0.0).any()) {
            return {s.key, "every axis needs a finite, non-zero scale"};
        }
    }
    if (!m.accel_offset_mps2.allFinite() || !m.gyro_offset_radps.allFinite()) {
        return {"can.imu_map.accel_offset", "offsets must be finite"};
    }
    if (!(m.max_pair_dt_s > 0.0) || !std::isfinite(m.max_pair_dt_s)) {
        return {"can.imu_map.max_pair_dt", "expected a time > 0 s"};
    }
    const CanHeartbeatConfig& h = c.heartbeat;
    if (auto i = id_issue("can.heartbeat.id", h.id, h.extended_id, "can.heartbeat.extended_id");
        !i.ok()) {
        return i;
    }
    if (!(h.rate_hz > 0.0) || h.rate_hz > 1000.0) {
        return {"can.heartbeat.rate", "expected a rate in (0, 1000] Hz"};
    }
    if (!valid_checksum_name(h.checksum)) {
        return {"can.heartbeat.checksum", "expected none, xor or sum, got \"" + h.checksum + "\""};
    }
    // Sent on the same bus, a heartbeat with an IMU id would be read back as IMU data.
    if (h.enabled && h.extended_id == m.extended_ids &&
        (h.id == m.accel_id || (split && h.id == m.gyro_id))) {
        return {"can.heartbeat.id",
                "heartbeat id " + std::to_string(h.id) + " collides with an IMU frame id",
                {"can.heartbeat.enabled", "can.imu_map.accel_id", "can.imu_map.gyro_id"}};
    }
    return {};
}

}  // namespace plumb::io
