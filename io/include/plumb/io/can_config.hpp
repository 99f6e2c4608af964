// Configuration of the SocketCAN input and heartbeat (DESIGN.md §4): interface, IMU frame map,
// heartbeat frame. Loaded from the config's `can` section; the structural rules are
// can_config_issue() in can_config_check.hpp.
#pragma once

#include <Eigen/Core>
#include <string>

namespace plumb::io {

// Where the IMU's accelerometer and gyro values sit in its CAN frames, and how to read them.
// A value is `value_bytes` bytes at its byte offset, read as an integer (signedness and byte
// order below), then physical = raw * scale + offset per axis.
struct CanImuMapConfig {
    std::string mode = "split";  // split: accel and gyro in two frames; combined: one frame
    bool extended_ids = false;   // 29-bit identifiers instead of 11-bit
    bool fd = false;             // CAN FD frames (up to 64 data bytes) instead of classic (8)
    int accel_id = 0x100;        // id of the accelerometer frame (the only frame when combined)
    int gyro_id = 0x101;         // id of the gyro frame (split only)
    int dlc = 8;                 // data bytes each IMU frame must carry; others are rejected
    int value_bytes = 2;         // 1, 2 or 4 bytes per axis value
    bool is_signed = true;       // two's complement values
    bool big_endian = false;     // Motorola byte order instead of Intel
    // Byte offsets of x, y, z; whole numbers (a sequence of numbers in YAML).
    Eigen::Vector3d accel_bytes{0, 2, 4};
    Eigen::Vector3d gyro_bytes{0, 2, 4};
    Eigen::Vector3d accel_scale_mps2{1e-3, 1e-3, 1e-3};  // m/s^2 per LSB, non-zero (sign flips)
    Eigen::Vector3d accel_offset_mps2{0, 0, 0};          // m/s^2 added after scaling
    Eigen::Vector3d gyro_scale_radps{1e-4, 1e-4, 1e-4};  // rad/s per LSB, non-zero
    Eigen::Vector3d gyro_offset_radps{0, 0, 0};          // rad/s added after scaling
    int counter_byte = -1;          // byte of a rolling counter in every IMU frame, -1 for none
    int counter_bits = 8;           // the counter is the low bits of that byte and wraps at 2^bits
    std::string checksum = "none";  // none | xor | sum (see can_codec.hpp), over the other bytes
    int checksum_byte = 7;          // byte holding the checksum when there is one
    // Split mode: an accel and a gyro frame farther apart than this are not one sample.
    double max_pair_dt_s = 0.002;
};

// The frame plumb sends to tell a vehicle supervisor it is alive and how it is doing.
struct CanHeartbeatConfig {
    bool enabled = false;
    int id = 0x180;                // heartbeat frame id
    bool extended_id = false;      // 29-bit identifier
    double rate_hz = 10.0;         // frames per second
    std::string checksum = "xor";  // none | xor | sum in byte 7
};

struct CanConfig {
    bool enabled = false;            // read the IMU from CAN (and send the heartbeat) at all
    std::string interface = "can0";  // SocketCAN interface name
    CanImuMapConfig imu_map;
    CanHeartbeatConfig heartbeat;
};

}  // namespace plumb::io
