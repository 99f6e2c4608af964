// CAN codec on the host: byte reads and writes, IMU frame round trips in every layout option,
// each rejection reason, split-frame pairing, and the heartbeat frame.
#include "plumb/io/can_codec.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace plumb::io {
namespace {

constexpr std::int64_t kT0Ns = 1700000000123456789;  // an epoch time in ns

CanConfig split_config() {
    CanConfig c;
    c.imu_map.mode = "split";
    c.imu_map.accel_id = 0x100;
    c.imu_map.gyro_id = 0x101;
    c.imu_map.dlc = 8;
    c.imu_map.value_bytes = 2;
    c.imu_map.accel_bytes = {0, 2, 4};
    c.imu_map.gyro_bytes = {0, 2, 4};
    c.imu_map.accel_scale_mps2 = {1e-3, 1e-3, 1e-3};
    c.imu_map.gyro_scale_radps = {1e-4, 1e-4, 1e-4};
    c.imu_map.counter_byte = 6;
    c.imu_map.counter_bits = 4;
    c.imu_map.checksum = "xor";
    c.imu_map.checksum_byte = 7;
    c.imu_map.max_pair_dt_s = 0.002;
    return c;
}

ImuFrameMap map_of(const CanConfig& c) {
    auto m = make_imu_frame_map(c);
    EXPECT_TRUE(m.ok()) << m.error();
    return m.ok() ? *m : ImuFrameMap{};
}

core::ImuSample sample(double t_s, double a0, double g0) {
    core::ImuSample s;
    s.stamp_s = t_s;
    s.acc_mps2 = {a0, -2.5 * a0 + 0.1, 9.80665};
    s.gyr_radps = {g0, 0.5 * g0 - 0.01, -0.3};
    return s;
}

TEST(CanCodec, ReadsAndWritesIntegersInBothByteOrders) {
    std::uint8_t b[4] = {0x12, 0x34, 0x56, 0x78};
    EXPECT_EQ(can_read_int(b, 2, false, false), 0x3412);
    EXPECT_EQ(can_read_int(b, 2, false, true), 0x1234);
    EXPECT_EQ(can_read_int(b, 4, false, true), 0x12345678);
    EXPECT_EQ(can_read_int(b, 4, false, false), 0x78563412);
    const std::uint8_t neg[2] = {0xFE, 0xFF};
    EXPECT_EQ(can_read_int(neg, 2, true, false), -2);
    EXPECT_EQ(can_read_int(neg, 2, false, false), 0xFFFE);
    EXPECT_EQ(can_read_int(neg, 1, true, false), -2);
    const std::uint8_t min32[4] = {0x80, 0, 0, 0};
    EXPECT_EQ(can_read_int(min32, 4, true, true), -2147483648LL);

    for (const bool be : {false, true}) {
        for (const std::int64_t v : {-32768LL, -1LL, 0LL, 1LL, 12345LL, 32767LL}) {
            std::uint8_t out[2] = {};
            can_write_int(v, out, 2, be);
            EXPECT_EQ(can_read_int(out, 2, true, be), v) << v << " be " << be;
        }
    }
    std::uint8_t out[2] = {};
    can_write_int(0x1234, out, 2, true);
    EXPECT_EQ(out[0], 0x12);
    EXPECT_EQ(out[1], 0x34);
}

TEST(CanCodec, ChecksumsSkipTheirOwnByte) {
    const std::uint8_t d[4] = {0x01, 0x02, 0xF0, 0x99};
    EXPECT_EQ(can_checksum(CanChecksum::kXor, d, 4, 3), 0x01 ^ 0x02 ^ 0xF0);
    EXPECT_EQ(can_checksum(CanChecksum::kSum, d, 4, 3), (0x01 + 0x02 + 0xF0) & 0xFF);
    EXPECT_EQ(can_checksum(CanChecksum::kSum, d, 4, -1), (0x01 + 0x02 + 0xF0 + 0x99) & 0xFF);
    EXPECT_EQ(can_checksum(CanChecksum::kNone, d, 4, 3), 0);
    CanChecksum k{};
    EXPECT_TRUE(parse_can_checksum("sum", &k));
    EXPECT_EQ(k, CanChecksum::kSum);
    EXPECT_FALSE(parse_can_checksum("crc8", &k));
}

struct SplitFrames {
    CanFrame a;  // accel
    CanFrame g;  // gyro
};

// The two split-mode frames of sample s, stamped as if received at accel_ns and gyro_ns.
SplitFrames split_frames(const ImuFrameMap& map, const core::ImuSample& s, std::uint8_t counter,
                         std::int64_t accel_ns, std::int64_t gyro_ns) {
    SplitFrames f;
    encode_imu_frames(map, s, counter, &f.a, &f.g);
    f.a.stamp_ns = accel_ns;
    f.g.stamp_ns = gyro_ns;
    return f;
}

TEST(CanCodec, SplitFramesRoundTripWithinHalfAnLsb) {
    const ImuFrameMap map = map_of(split_config());
    ImuFrameDecoder dec(map);
    for (int i = 0; i < 40; ++i) {
        const core::ImuSample in = sample(0.0, 0.37 * i - 5.0, 0.011 * i - 0.2);
        CanFrame a;
        CanFrame g;
        ASSERT_EQ(encode_imu_frames(map, in, static_cast<std::uint8_t>(i), &a, &g), 2);
        EXPECT_EQ(a.id, 0x100U);
        EXPECT_EQ(g.id, 0x101U);
        EXPECT_EQ(a.len, 8);
        EXPECT_EQ(a.data[6], i & 0xF);  // 4-bit counter
        a.stamp_ns = kT0Ns + i * 10000000LL;
        g.stamp_ns = a.stamp_ns + 400000;  // gyro 0.4 ms after accel
        core::ImuSample out;
        ASSERT_EQ(dec.push(a, &out), ImuFrameDecoder::Result::kPending);
        ASSERT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kSample);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(out.acc_mps2[k], in.acc_mps2[k], 0.5e-3 + 1e-12);
            EXPECT_NEAR(out.gyr_radps[k], in.gyr_radps[k], 0.5e-4 + 1e-12);
        }
        // Midpoint of the two kernel stamps.
        EXPECT_DOUBLE_EQ(out.stamp_s, static_cast<double>(a.stamp_ns + 200000) * 1e-9);
    }
    EXPECT_EQ(dec.samples(), 40U);
    EXPECT_EQ(dec.rejects().total(), 0U);
}

TEST(CanCodec, GyroBeforeAccelPairsToo) {
    const ImuFrameMap map = map_of(split_config());
    ImuFrameDecoder dec(map);
    const auto [a, g] = split_frames(map, sample(0, 1.0, 0.1), 0, kT0Ns + 1000000, kT0Ns);
    core::ImuSample out;
    EXPECT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kPending);
    EXPECT_EQ(dec.push(a, &out), ImuFrameDecoder::Result::kSample);
    EXPECT_NEAR(out.acc_mps2.x(), 1.0, 1e-9);
    EXPECT_NEAR(out.gyr_radps.x(), 0.1, 1e-9);
    EXPECT_DOUBLE_EQ(out.stamp_s, static_cast<double>(kT0Ns + 500000) * 1e-9);
}

TEST(CanCodec, CombinedFdBigEndianUnsignedWithOffsetsAndSumChecksum) {
    CanConfig c;
    c.imu_map.mode = "combined";
    c.imu_map.fd = true;
    c.imu_map.extended_ids = true;
    c.imu_map.accel_id = 0x18FF1234;
    c.imu_map.dlc = 32;
    c.imu_map.value_bytes = 4;
    c.imu_map.is_signed = false;
    c.imu_map.big_endian = true;
    c.imu_map.accel_bytes = {0, 4, 8};
    c.imu_map.gyro_bytes = {12, 16, 20};
    c.imu_map.accel_scale_mps2 = {1e-6, -1e-6, 1e-6};  // y flipped
    c.imu_map.accel_offset_mps2 = {-100, 100, -100};   // unsigned raw, centred
    c.imu_map.gyro_scale_radps = {1e-7, 1e-7, 1e-7};
    c.imu_map.gyro_offset_radps = {-10, -10, -10};
    c.imu_map.counter_byte = 30;
    c.imu_map.checksum = "sum";
    c.imu_map.checksum_byte = 31;
    const ImuFrameMap map = map_of(c);
    ImuFrameDecoder dec(map);
    const core::ImuSample in = sample(0, 3.25, -1.5);
    CanFrame f;
    ASSERT_EQ(encode_imu_frames(map, in, 200, &f, nullptr), 1);
    EXPECT_TRUE(f.extended);
    EXPECT_TRUE(f.fd);
    EXPECT_EQ(f.len, 32);
    EXPECT_EQ(f.data[30], 200);
    // x = (3.25 + 100) / 1e-6 = 103250000 = 0x0627_8D50, most significant byte first.
    EXPECT_EQ(f.data[0], 0x06);
    EXPECT_EQ(f.data[3], 0x50);
    f.stamp_ns = kT0Ns;
    core::ImuSample out;
    ASSERT_EQ(dec.push(f, &out), ImuFrameDecoder::Result::kSample);
    EXPECT_DOUBLE_EQ(out.stamp_s, static_cast<double>(kT0Ns) * 1e-9);
    for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(out.acc_mps2[k], in.acc_mps2[k], 0.5e-6 + 1e-9);
        EXPECT_NEAR(out.gyr_radps[k], in.gyr_radps[k], 0.5e-7 + 1e-9);
    }
}

TEST(CanCodec, EncodingSaturatesOutOfRangeValues) {
    CanConfig c = split_config();
    c.imu_map.checksum = "none";
    c.imu_map.counter_byte = -1;
    const ImuFrameMap map = map_of(c);
    core::ImuSample in;
    in.acc_mps2 = {1e6, -1e6, 0.0};  // beyond +-32.767 m/s^2 at 1e-3 per LSB
    CanFrame a;
    CanFrame g;
    encode_imu_frames(map, in, 0, &a, &g);
    EXPECT_EQ(can_read_int(&a.data[0], 2, true, false), 32767);
    EXPECT_EQ(can_read_int(&a.data[2], 2, true, false), -32768);
    EXPECT_EQ(can_read_int(&a.data[4], 2, true, false), 0);
}

// Every reason: the frame is counted under it and no sample comes out.
TEST(CanCodec, EachBadFrameIsCountedUnderItsReason) {
    const ImuFrameMap map = map_of(split_config());
    CanFrame a;
    CanFrame g;
    encode_imu_frames(map, sample(0, 1, 0.1), 0, &a, &g);
    a.stamp_ns = kT0Ns;
    core::ImuSample out;
    CanReject why{};

    struct Case {
        const char* name;
        CanFrame frame;
        CanReject reason;
    };
    std::vector<Case> cases;
    CanFrame f = a;
    f.id = 0x102;
    cases.push_back({"foreign id", f, CanReject::kUnknownId});
    f = a;
    f.extended = true;  // the same number as a 29-bit id is another id
    cases.push_back({"extended twin", f, CanReject::kUnknownId});
    f = a;
    f.len = 7;
    cases.push_back({"short", f, CanReject::kWrongDlc});
    f = a;
    f.data[1] ^= 0x10;  // one flipped bit
    cases.push_back({"corrupt", f, CanReject::kChecksumMismatch});
    for (const Case& k : cases) {
        ImuFrameDecoder dec(map);
        EXPECT_EQ(dec.push(k.frame, &out, &why), ImuFrameDecoder::Result::kRejected) << k.name;
        EXPECT_EQ(why, k.reason) << k.name;
        EXPECT_EQ(dec.rejects()[k.reason], 1U) << k.name;
        EXPECT_EQ(dec.rejects().total(), 1U) << k.name;
        EXPECT_EQ(dec.samples(), 0U) << k.name;
    }
    EXPECT_EQ(to_string(CanReject::kChecksumMismatch), "checksum_mismatch");
}

TEST(CanCodec, CounterJumpRejectsOneFrameThenResynchronises) {
    const ImuFrameMap map = map_of(split_config());
    ImuFrameDecoder dec(map);
    core::ImuSample out;
    CanReject why{};
    int samples = 0;
    // Counters 14, 15, 0 (wrap at 16), then 3 (jump), then 4.
    const int counters[] = {14, 15, 0, 3, 4};
    for (int i = 0; i < 5; ++i) {
        CanFrame a;
        CanFrame g;
        encode_imu_frames(map, sample(0, i, 0), static_cast<std::uint8_t>(counters[i]), &a, &g);
        a.stamp_ns = kT0Ns + i * 5000000LL;
        g.stamp_ns = a.stamp_ns + 100000;
        const auto ra = dec.push(a, &out, &why);
        const auto rg = dec.push(g, &out, &why);
        if (counters[i] == 3) {
            EXPECT_EQ(ra, ImuFrameDecoder::Result::kRejected);
            EXPECT_EQ(rg, ImuFrameDecoder::Result::kRejected);
            EXPECT_EQ(why, CanReject::kCounterJump);
        } else {
            EXPECT_EQ(rg, ImuFrameDecoder::Result::kSample) << i;
            EXPECT_NEAR(out.acc_mps2.x(), i, 1e-9);
            ++samples;
        }
    }
    EXPECT_EQ(samples, 4);
    EXPECT_EQ(dec.rejects()[CanReject::kCounterJump], 2U);  // accel and gyro of that sample
    EXPECT_EQ(dec.rejects().total(), 2U);
}

TEST(CanCodec, FramesTooFarApartOrUnpairedArePairMismatches) {
    const ImuFrameMap map = map_of(split_config());
    CanConfig no_counter = split_config();
    no_counter.imu_map.counter_byte = -1;
    const ImuFrameMap loose = map_of(no_counter);
    core::ImuSample out;
    {
        ImuFrameDecoder dec(map);
        // 1 ns beyond max_pair_dt.
        const auto [a, g] = split_frames(map, sample(0, 1, 0.1), 0, kT0Ns, kT0Ns + 2000001);
        EXPECT_EQ(dec.push(a, &out), ImuFrameDecoder::Result::kPending);
        EXPECT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kPending);
        EXPECT_EQ(dec.rejects()[CanReject::kPairMismatch], 1U);
        // The gyro frame is kept: a next accel frame close to it pairs.
        CanFrame a2;
        CanFrame g2;
        encode_imu_frames(map, sample(0, 2, 0.1), 1, &a2, &g2);
        a2.stamp_ns = g.stamp_ns + 1000000;
        EXPECT_EQ(dec.push(a2, &out), ImuFrameDecoder::Result::kSample);
        EXPECT_NEAR(out.acc_mps2.x(), 2.0, 1e-9);
        EXPECT_EQ(dec.samples(), 1U);
    }
    {
        // Exactly max_pair_dt apart still pairs.
        ImuFrameDecoder dec(map);
        const auto [a, g] = split_frames(map, sample(0, 1, 0.1), 0, kT0Ns, kT0Ns + 2000000);
        dec.push(a, &out);
        EXPECT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kSample);
    }
    {
        // Two accel frames in a row: the first never found its gyro frame.
        ImuFrameDecoder dec(loose);
        CanFrame a;
        CanFrame g;
        encode_imu_frames(loose, sample(0, 1, 0.1), 0, &a, &g);
        a.stamp_ns = kT0Ns;
        EXPECT_EQ(dec.push(a, &out), ImuFrameDecoder::Result::kPending);
        a.stamp_ns += 10000000;
        EXPECT_EQ(dec.push(a, &out), ImuFrameDecoder::Result::kPending);
        EXPECT_EQ(dec.rejects()[CanReject::kPairMismatch], 1U);
        g.stamp_ns = a.stamp_ns + 1000;
        EXPECT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kSample);
        EXPECT_EQ(dec.rejects().total(), 1U);
    }
}

TEST(CanCodec, ResetForgetsPendingFramesAndCounters) {
    const ImuFrameMap map = map_of(split_config());
    ImuFrameDecoder dec(map);
    CanFrame a;
    CanFrame g;
    core::ImuSample out;
    encode_imu_frames(map, sample(0, 1, 0.1), 5, &a, &g);
    a.stamp_ns = kT0Ns;
    dec.push(a, &out);
    dec.reset();
    // After a reset the gyro frame has no accel partner and any counter value is accepted.
    encode_imu_frames(map, sample(0, 1, 0.1), 9, &a, &g);
    g.stamp_ns = kT0Ns + 1000;
    EXPECT_EQ(dec.push(g, &out), ImuFrameDecoder::Result::kPending);
    EXPECT_EQ(dec.rejects().total(), 0U);
}

TEST(CanCodec, MapRefusesAnInvalidConfigNamingTheKey) {
    CanConfig c = split_config();
    c.imu_map.dlc = 6;  // the x/y/z values fit, the counter in byte 6 does not
    const auto m = make_imu_frame_map(c);
    ASSERT_FALSE(m.ok());
    EXPECT_NE(m.error().find("can.imu_map.counter_byte"), std::string::npos) << m.error();
}

TEST(CanCodec, HeartbeatRoundTripsAndSaturates) {
    CanConfig c;
    c.heartbeat.id = 0x7F0;
    c.heartbeat.checksum = "sum";
    const auto map = make_heartbeat_map(c);
    ASSERT_TRUE(map.ok()) << map.error();
    Heartbeat hb;
    hb.level = HeartbeatLevel::kWarn;
    hb.layout = 5;
    hb.gap_ms = heartbeat_gap_ms(0.1234);
    hb.resets = heartbeat_resets(3);
    hb.counter = 255;
    const CanFrame f = encode_heartbeat(*map, hb);
    EXPECT_EQ(f.id, 0x7F0U);
    EXPECT_EQ(f.len, 8);
    EXPECT_EQ(f.data[0], 1);
    EXPECT_EQ(f.data[1], 5);
    EXPECT_EQ(f.data[2], 123);  // 123 ms, little-endian
    EXPECT_EQ(f.data[3], 0);
    EXPECT_EQ(f.data[4], 3);
    EXPECT_EQ(f.data[6], 255);
    EXPECT_EQ(f.data[7], (1 + 5 + 123 + 3 + 255) & 0xFF);
    Heartbeat back;
    CanReject why{};
    ASSERT_TRUE(decode_heartbeat(*map, f, &back, &why));
    EXPECT_EQ(back.level, HeartbeatLevel::kWarn);
    EXPECT_EQ(back.layout, 5);
    EXPECT_EQ(back.gap_ms, 123);
    EXPECT_EQ(back.resets, 3);
    EXPECT_EQ(back.counter, 255);

    EXPECT_EQ(heartbeat_gap_ms(-1.0), 0);
    EXPECT_EQ(heartbeat_gap_ms(65.5349), 65535);
    EXPECT_EQ(heartbeat_gap_ms(1e9), kHeartbeatSaturated);
    EXPECT_EQ(heartbeat_gap_ms(std::numeric_limits<double>::quiet_NaN()), kHeartbeatSaturated);
    EXPECT_EQ(heartbeat_resets(70000), kHeartbeatSaturated);

    CanFrame bad = f;
    bad.data[2] ^= 1;
    EXPECT_FALSE(decode_heartbeat(*map, bad, &back, &why));
    EXPECT_EQ(why, CanReject::kChecksumMismatch);
    bad = f;
    bad.len = 7;
    EXPECT_FALSE(decode_heartbeat(*map, bad, &back, &why));
    EXPECT_EQ(why, CanReject::kWrongDlc);
    bad = f;
    bad.id = 0x7F1;
    EXPECT_FALSE(decode_heartbeat(*map, bad, &back, &why));
    EXPECT_EQ(why, CanReject::kUnknownId);
}

}  // namespace
}  // namespace plumb::io
