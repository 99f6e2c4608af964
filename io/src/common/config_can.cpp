// Rows and cross checks of the config's `can` section (the struct is CanConfig in
// plumb/io/can_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp; the structural rules that tie CAN keys together are can_config_issue()
// (plumb/io/can_config_check.hpp), shared with the codec.
#include "config_schema.hpp"
#include "plumb/io/can_config_check.hpp"

namespace plumb::io::config_detail {

void append_can_rows(std::vector<KeySpec>* rows) {
    // Ids are decimal (the loader reads base-10 integers); the 11-bit limit of standard ids is a
    // cross check because it depends on extended_ids.
    constexpr double kIdMax = can_detail::kExtendedIdMax;
    const std::vector<KeySpec> can = {
        {"can.enabled", Kind::kBool, kAnyValue, PLUMB_FIELD(can.enabled), Role::kCanonical,
         "read the IMU from SocketCAN (and send the heartbeat when enabled)"},
        {"can.interface", Kind::kString, kAnyValue, PLUMB_FIELD(can.interface), Role::kCanonical,
         "SocketCAN interface, e.g. can0 or vcan0"},
        {"can.imu_map.mode", Kind::kChoice, kAnyValue, PLUMB_FIELD(can.imu_map.mode),
         Role::kCanonical, "split: accel and gyro frames paired by time; combined: one frame",
         "split|combined"},
        {"can.imu_map.extended_ids", Kind::kBool, kAnyValue, PLUMB_FIELD(can.imu_map.extended_ids),
         Role::kCanonical, "29-bit ids instead of 11-bit"},
        {"can.imu_map.fd", Kind::kBool, kAnyValue, PLUMB_FIELD(can.imu_map.fd), Role::kCanonical,
         "CAN FD frames (up to 64 data bytes)"},
        {"can.imu_map.accel_id", Kind::kInt, closed(0, kIdMax), PLUMB_FIELD(can.imu_map.accel_id),
         Role::kCanonical, "decimal id of the accelerometer frame (the only one when combined)"},
        {"can.imu_map.gyro_id", Kind::kInt, closed(0, kIdMax), PLUMB_FIELD(can.imu_map.gyro_id),
         Role::kCanonical, "decimal id of the gyro frame (split mode)"},
        {"can.imu_map.dlc", Kind::kInt, closed(1, 64), PLUMB_FIELD(can.imu_map.dlc),
         Role::kCanonical, "bytes, data length every IMU frame must have"},
        {"can.imu_map.value_bytes", Kind::kInt, closed(1, 4), PLUMB_FIELD(can.imu_map.value_bytes),
         Role::kCanonical, "bytes per axis value: 1, 2 or 4"},
        {"can.imu_map.signed", Kind::kBool, kAnyValue, PLUMB_FIELD(can.imu_map.is_signed),
         Role::kCanonical, "two's complement values"},
        {"can.imu_map.big_endian", Kind::kBool, kAnyValue, PLUMB_FIELD(can.imu_map.big_endian),
         Role::kCanonical, "Motorola byte order (false: Intel, little-endian)"},
        {"can.imu_map.accel_bytes", Kind::kVec3, kAnyValue, PLUMB_FIELD(can.imu_map.accel_bytes),
         Role::kCanonical, "byte offsets of accel x, y, z in their frame"},
        {"can.imu_map.gyro_bytes", Kind::kVec3, kAnyValue, PLUMB_FIELD(can.imu_map.gyro_bytes),
         Role::kCanonical, "byte offsets of gyro x, y, z in their frame"},
        {"can.imu_map.accel_scale", Kind::kVec3, kAnyValue,
         PLUMB_FIELD(can.imu_map.accel_scale_mps2), Role::kCanonical,
         "m/s^2 per LSB per axis, non-zero (a negative scale flips an axis)"},
        {"can.imu_map.accel_offset", Kind::kVec3, kAnyValue,
         PLUMB_FIELD(can.imu_map.accel_offset_mps2), Role::kCanonical, "m/s^2 added after scaling"},
        {"can.imu_map.gyro_scale", Kind::kVec3, kAnyValue,
         PLUMB_FIELD(can.imu_map.gyro_scale_radps), Role::kCanonical,
         "rad/s per LSB per axis, non-zero"},
        {"can.imu_map.gyro_offset", Kind::kVec3, kAnyValue,
         PLUMB_FIELD(can.imu_map.gyro_offset_radps), Role::kCanonical, "rad/s added after scaling"},
        {"can.imu_map.counter_byte", Kind::kInt, closed(-1, 63),
         PLUMB_FIELD(can.imu_map.counter_byte), Role::kCanonical,
         "byte of a rolling counter in every IMU frame, -1 for none"},
        {"can.imu_map.counter_bits", Kind::kInt, closed(1, 8),
         PLUMB_FIELD(can.imu_map.counter_bits), Role::kCanonical,
         "counter width: low bits of counter_byte, wraps at 2^bits"},
        {"can.imu_map.checksum", Kind::kChoice, kAnyValue, PLUMB_FIELD(can.imu_map.checksum),
         Role::kCanonical, "checksum over the frame's other bytes: xor, or sum mod 256",
         "none|xor|sum"},
        {"can.imu_map.checksum_byte", Kind::kInt, closed(0, 63),
         PLUMB_FIELD(can.imu_map.checksum_byte), Role::kCanonical, "byte holding the checksum"},
        {"can.imu_map.max_pair_dt", Kind::kDouble, left_open(0, 1),
         PLUMB_FIELD(can.imu_map.max_pair_dt_s), Role::kCanonical,
         "s, split mode: accel and gyro frames farther apart are not one sample"},
        {"can.heartbeat.enabled", Kind::kBool, kAnyValue, PLUMB_FIELD(can.heartbeat.enabled),
         Role::kCanonical, "send the health heartbeat frame"},
        {"can.heartbeat.id", Kind::kInt, closed(0, kIdMax), PLUMB_FIELD(can.heartbeat.id),
         Role::kCanonical, "decimal id of the heartbeat frame"},
        {"can.heartbeat.extended_id", Kind::kBool, kAnyValue,
         PLUMB_FIELD(can.heartbeat.extended_id), Role::kCanonical, "29-bit heartbeat id"},
        {"can.heartbeat.rate", Kind::kDouble, left_open(0, 1000),
         PLUMB_FIELD(can.heartbeat.rate_hz), Role::kCanonical, "Hz, heartbeat frames per second"},
        {"can.heartbeat.checksum", Kind::kChoice, kAnyValue, PLUMB_FIELD(can.heartbeat.checksum),
         Role::kCanonical, "checksum in byte 7 over bytes 0..6", "none|xor|sum"},
    };
    rows->insert(rows->end(), can.begin(), can.end());
}

bool check_can(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    const CanConfigIssue issue = can_config_issue(c.can);
    if (issue.ok()) return true;
    // Blame the key of the rule the file wrote last (the one it most likely just changed); when
    // that is not the key at fault, the message names the key at fault too.
    std::string blamed = issue.key;
    for (const char* other : issue.related) {
        if (other != nullptr && cc.line(other) > cc.line(blamed)) blamed = other;
    }
    return cc.fail({blamed.c_str()},
                   blamed == issue.key ? issue.message : issue.key + ": " + issue.message, err);
}

}  // namespace plumb::io::config_detail
