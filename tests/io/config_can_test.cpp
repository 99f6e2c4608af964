// The config's `can` section: every key reaches CanConfig, dump/parse round-trips, and each
// structural rule is an error naming the key and the line to fix.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/can_config_check.hpp"
#include "plumb/io/config.hpp"
#include "support/io_config_errors.hpp"

namespace plumb::io {
namespace {

const test::ConfigErrorCheck expect_error("can.yaml");

TEST(ConfigCan, DefaultsAreValid) {
    const CanConfig c;
    EXPECT_TRUE(can_config_issue(c).ok()) << can_config_issue(c).message;
    const auto parsed = parse_config("", "can.yaml");
    ASSERT_TRUE(parsed.ok());
    EXPECT_FALSE(parsed->can.enabled);
    EXPECT_EQ(parsed->can.interface, "can0");
}

TEST(ConfigCan, EveryKeyReachesTheStructAndRoundTrips) {
    const std::string yaml =
        "can:\n"
        "  enabled: true\n"
        "  interface: vcan0\n"
        "  imu_map:\n"
        "    mode: combined\n"
        "    extended_ids: true\n"
        "    fd: true\n"
        "    accel_id: 419368500\n"
        "    gyro_id: 7\n"
        "    dlc: 16\n"
        "    value_bytes: 2\n"
        "    signed: false\n"
        "    big_endian: true\n"
        "    accel_bytes: [0, 2, 4]\n"
        "    gyro_bytes: [6, 8, 10]\n"
        "    accel_scale: [0.002, -0.002, 0.002]\n"
        "    accel_offset: [-65.5, 65.5, -65.5]\n"
        "    gyro_scale: [0.0005, 0.0005, 0.0005]\n"
        "    gyro_offset: [-16, -16, -16]\n"
        "    counter_byte: 12\n"
        "    counter_bits: 4\n"
        "    checksum: sum\n"
        "    checksum_byte: 15\n"
        "    max_pair_dt: 0.001\n"
        "  heartbeat:\n"
        "    enabled: true\n"
        "    id: 1000\n"
        "    extended_id: true\n"
        "    rate: 20\n"
        "    checksum: none\n";
    const auto parsed = parse_config(yaml, "can.yaml");
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    const CanConfig& c = parsed->can;
    EXPECT_TRUE(c.enabled);
    EXPECT_EQ(c.interface, "vcan0");
    EXPECT_EQ(c.imu_map.mode, "combined");
    EXPECT_TRUE(c.imu_map.extended_ids);
    EXPECT_TRUE(c.imu_map.fd);
    EXPECT_EQ(c.imu_map.accel_id, 419368500);
    EXPECT_EQ(c.imu_map.gyro_id, 7);
    EXPECT_EQ(c.imu_map.dlc, 16);
    EXPECT_FALSE(c.imu_map.is_signed);
    EXPECT_TRUE(c.imu_map.big_endian);
    EXPECT_EQ(c.imu_map.gyro_bytes, Eigen::Vector3d(6, 8, 10));
    EXPECT_EQ(c.imu_map.accel_scale_mps2, Eigen::Vector3d(0.002, -0.002, 0.002));
    EXPECT_EQ(c.imu_map.accel_offset_mps2, Eigen::Vector3d(-65.5, 65.5, -65.5));
    EXPECT_EQ(c.imu_map.gyro_scale_radps, Eigen::Vector3d(0.0005, 0.0005, 0.0005));
    EXPECT_EQ(c.imu_map.gyro_offset_radps, Eigen::Vector3d(-16, -16, -16));
    EXPECT_EQ(c.imu_map.counter_byte, 12);
    EXPECT_EQ(c.imu_map.counter_bits, 4);
    EXPECT_EQ(c.imu_map.checksum, "sum");
    EXPECT_EQ(c.imu_map.checksum_byte, 15);
    EXPECT_DOUBLE_EQ(c.imu_map.max_pair_dt_s, 0.001);
    EXPECT_TRUE(c.heartbeat.enabled);
    EXPECT_EQ(c.heartbeat.id, 1000);
    EXPECT_TRUE(c.heartbeat.extended_id);
    EXPECT_DOUBLE_EQ(c.heartbeat.rate_hz, 20.0);
    EXPECT_EQ(c.heartbeat.checksum, "none");

    const std::string dumped = dump_config(*parsed);
    const auto again = parse_config(dumped, "dumped.yaml");
    ASSERT_TRUE(again.ok()) << again.error() << "\n" << dumped;
    EXPECT_EQ(dump_config(*again), dumped);
    EXPECT_EQ(again->can.imu_map.accel_offset_mps2, c.imu_map.accel_offset_mps2);
    EXPECT_EQ(again->can.heartbeat.id, 1000);
}

TEST(ConfigCan, RowErrorsNameKeyAndLine) {
    expect_error("can:\n  imu_map:\n    mode: triple\n", "can.imu_map.mode", 3,
                 "one of split,combined");
    expect_error("can:\n  imu_map:\n    checksum: crc8\n", "can.imu_map.checksum", 3,
                 "one of none,xor,sum");
    expect_error("can:\n  imu_map:\n    accel_id: 536870912\n", "can.imu_map.accel_id", 3,
                 "[0, 5.36871e+08]");
    expect_error("can:\n  imu_map:\n    value_bytes: 8\n", "can.imu_map.value_bytes", 3, "[1, 4]");
    expect_error("can:\n  heartbeat:\n    rate: 0\n", "can.heartbeat.rate", 3, "(0, 1000]");
    expect_error("can:\n  imu_mapp:\n    dlc: 8\n", "can.imu_mapp", 2, "imu_map, heartbeat");
}

TEST(ConfigCan, StructuralRulesNameKeyAndLine) {
    // 11-bit id limit with standard ids.
    expect_error("can:\n  imu_map:\n    accel_id: 2048\n", "can.imu_map.accel_id", 3,
                 "standard (11-bit) id in [0, 2047] (0x7FF), got 2048");
    // ... lifted with extended ids.
    EXPECT_TRUE(parse_config("can:\n  imu_map:\n    extended_ids: true\n    accel_id: 2048\n"
                             "  heartbeat:\n    extended_id: true\n",
                             "can.yaml")
                    .ok());
    expect_error("can:\n  imu_map:\n    gyro_id: 256\n", "can.imu_map.gyro_id", 3,
                 "distinct accel and gyro ids");
    expect_error("can:\n  imu_map:\n    value_bytes: 3\n", "can.imu_map.value_bytes", 3,
                 "expected 1, 2 or 4, got 3");
    expect_error("can:\n  imu_map:\n    dlc: 12\n", "can.imu_map.dlc", 3,
                 "1..8 data bytes for classic CAN");
    expect_error("can:\n  imu_map:\n    fd: true\n    dlc: 13\n", "can.imu_map.dlc", 4,
                 "CAN FD length");
    expect_error("can:\n  imu_map:\n    accel_bytes: [0, 2, 7]\n", "can.imu_map.accel_bytes", 3,
                 "byte 7..8 lies outside the 8-byte frame");
    expect_error("can:\n  imu_map:\n    accel_bytes: [0, 1.5, 4]\n", "can.imu_map.accel_bytes", 3,
                 "whole byte offsets");
    expect_error("can:\n  imu_map:\n    accel_bytes: [0, 1, 4]\n", "can.imu_map.accel_bytes", 3,
                 "byte 1 is already used by can.imu_map.accel_bytes");
    // The field at fault kept its default: the line that moved the other field is blamed.
    expect_error("can:\n  imu_map:\n    counter_byte: 2\n", "can.imu_map.counter_byte", 3,
                 "can.imu_map.accel_bytes: byte 2 is already used by can.imu_map.counter_byte");
    expect_error("can:\n  imu_map:\n    checksum: xor\n    checksum_byte: 0\n",
                 "can.imu_map.checksum_byte", 4, "already used by can.imu_map.checksum_byte");
    expect_error("can:\n  imu_map:\n    counter_byte: 6\n    checksum: xor\n    checksum_byte: 6\n",
                 "can.imu_map.checksum_byte", 5, "already used by can.imu_map.counter_byte");
    // Combined: the gyro values share the accel frame.
    expect_error("can:\n  imu_map:\n    mode: combined\n", "can.imu_map.mode", 3,
                 "can.imu_map.gyro_bytes: byte 0 is already used by can.imu_map.accel_bytes");
    // Nothing written: no line to blame, the key at fault is named.
    CanConfig defaults;
    defaults.imu_map.mode = "combined";
    EXPECT_EQ(can_config_issue(defaults).key, "can.imu_map.gyro_bytes");
    expect_error("can:\n  imu_map:\n    accel_scale: [0.001, 0, 0.001]\n",
                 "can.imu_map.accel_scale", 3, "non-zero scale");
    expect_error("can:\n  heartbeat:\n    enabled: true\n    id: 257\n", "can.heartbeat.id", 4,
                 "collides with an IMU frame id");
    expect_error("can:\n  interface: a_very_long_interface\n", "can.interface", 2,
                 "1 to 15 characters");
}

// A rule broken by a changed dependency, the blamed key at its default: the line of the change.
TEST(ConfigCan, DefaultKeyBrokenByAnotherBlamesTheChangedLine) {
    expect_error("can:\n  imu_map:\n    dlc: 4\n", "can.imu_map.dlc", 3,
                 "can.imu_map.accel_bytes: byte 4..5 lies outside the 4-byte frame");
}

}  // namespace
}  // namespace plumb::io
