// The CAN IMU frame map a fuzz input describes in its first 24 bytes, shared by the CAN target
// and the corpus generator: every mode, id width, FD, value width, signedness, byte order,
// counter and checksum choice can_codec accepts is reachable.
#pragma once

#include <cstdint>

#include "fuzz_bytes.hpp"
#include "plumb/io/can_codec.hpp"
#include "plumb/io/can_config.hpp"

namespace plumb::fuzz {

struct CanMapBytes {
    std::uint8_t flags = 0;  // 1 combined, 2 extended, 4 fd, 8 unsigned, 16 big endian,
                             // 32 xor, 64 sum, 128 counter
    std::uint8_t value_bytes = 2;
    std::uint8_t dlc = 8;
    std::uint8_t accel_bytes[3] = {0, 2, 4};
    std::uint8_t gyro_bytes[3] = {0, 2, 4};
    std::uint8_t counter_byte = 6;
    std::uint8_t counter_bits = 4;
    std::uint8_t checksum_byte = 7;
    std::uint32_t accel_id = 0x100;
    std::uint32_t gyro_id = 0x101;
    std::uint8_t heartbeat_flags = 0;  // 1 extended, 2 xor, 4 sum
    std::uint8_t pad = 0;

    void write(ByteWriter* w) const {
        w->put(flags).put(value_bytes).put(dlc);
        for (std::uint8_t b : accel_bytes) w->put(b);
        for (std::uint8_t b : gyro_bytes) w->put(b);
        w->put(counter_byte).put(counter_bits).put(checksum_byte).put(accel_id).put(gyro_id);
        w->put(heartbeat_flags).put(pad);
    }
    static CanMapBytes read(ByteReader* r) {
        CanMapBytes m;
        m.flags = r->u8();
        m.value_bytes = r->u8();
        m.dlc = r->u8();
        for (std::uint8_t& b : m.accel_bytes) b = r->u8();
        for (std::uint8_t& b : m.gyro_bytes) b = r->u8();
        m.counter_byte = r->u8();
        m.counter_bits = r->u8();
        m.checksum_byte = r->u8();
        m.accel_id = r->u32();
        m.gyro_id = r->u32();
        m.heartbeat_flags = r->u8();
        m.pad = r->u8();
        return m;
    }
    io::CanConfig config() const {
        io::CanConfig c;
        c.enabled = true;
        io::CanImuMapConfig& m = c.imu_map;
        m.mode = (flags & 1U) != 0 ? "combined" : "split";
        m.extended_ids = (flags & 2U) != 0;
        m.fd = (flags & 4U) != 0;
        m.is_signed = (flags & 8U) == 0;
        m.big_endian = (flags & 16U) != 0;
        m.checksum = (flags & 32U) != 0 ? "xor" : (flags & 64U) != 0 ? "sum" : "none";
        m.counter_byte = (flags & 128U) != 0 ? counter_byte : -1;
        m.counter_bits = counter_bits;
        m.checksum_byte = checksum_byte;
        m.value_bytes = value_bytes;
        m.dlc = dlc;
        m.accel_id = static_cast<int>(accel_id & 0x1FFFFFFFU);
        m.gyro_id = static_cast<int>(gyro_id & 0x1FFFFFFFU);
        for (int i = 0; i < 3; ++i) {
            m.accel_bytes(i) = accel_bytes[i];
            m.gyro_bytes(i) = gyro_bytes[i];
        }
        c.heartbeat.enabled = true;
        c.heartbeat.extended_id = (heartbeat_flags & 1U) != 0;
        c.heartbeat.checksum = (heartbeat_flags & 2U) != 0   ? "xor"
                               : (heartbeat_flags & 4U) != 0 ? "sum"
                                                             : "none";
        return c;
    }
};

// One received frame as the input encodes it: flags (1 extended, 2 fd), id, length, the data
// bytes, then the reception time step in microseconds.
inline void write_frame(ByteWriter* w, const io::CanFrame& f, std::uint16_t dt_us) {
    w->put(static_cast<std::uint8_t>((f.extended ? 1U : 0U) | (f.fd ? 2U : 0U)));
    w->put(f.id).put(f.len);
    for (int i = 0; i < f.len; ++i) w->put(f.data[static_cast<std::size_t>(i)]);
    w->put(dt_us);
}

}  // namespace plumb::fuzz
