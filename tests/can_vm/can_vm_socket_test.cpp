// SocketCAN layer on a real kernel CAN stack (vcan0 inside the test VM, see can_vm_init.cpp):
// IMU frames in -> decoded samples out in order with kernel stamps, bad frames counted, foreign
// ids dropped by the kernel filter, the heartbeat at its configured rate, a prompt stop.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <mutex>
#include <thread>
#include <vector>

#include "plumb/io/can_codec.hpp"
#include "plumb/io/can_socket.hpp"

namespace plumb::io {
namespace {

constexpr const char* kInterface = "vcan0";

std::int64_t realtime_ns() {
    timespec ts{};
    ::clock_gettime(CLOCK_REALTIME, &ts);
    return std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

CanConfig split_config() {
    CanConfig c;
    c.enabled = true;
    c.interface = kInterface;
    c.imu_map.mode = "split";
    c.imu_map.accel_id = 0x100;
    c.imu_map.gyro_id = 0x101;
    c.imu_map.counter_byte = 6;
    c.imu_map.checksum = "xor";
    c.imu_map.checksum_byte = 7;
    c.imu_map.max_pair_dt_s = 0.05;  // generous: the VM is emulated and can stall between frames
    return c;
}

core::ImuSample sample(int i) {
    core::ImuSample s;
    s.acc_mps2 = {0.01 * i - 1.0, 0.5, 9.81};
    s.gyr_radps = {0.001 * i, -0.002 * i, 0.1};
    return s;
}

// Runs a reader on its own thread, collecting what reaches the sink.
class ReaderThread {
  public:
    explicit ReaderThread(const CanConfig& config) {
        auto r = CanImuReader::open(config);
        EXPECT_TRUE(r.ok()) << r.error();
        if (!r.ok()) return;
        reader_ = std::move(r).value();
        thread_ = std::thread([this] {
            status_ = reader_->run([this](const core::ImuSample& s) {
                std::lock_guard<std::mutex> lock(mutex_);
                samples_.push_back(s);
            });
        });
    }
    ~ReaderThread() { stop(); }
    bool ok() const { return reader_ != nullptr; }
    CanImuReader& reader() { return *reader_; }
    // Waits until the reader has taken `frames` frames off the socket (or 5 s passed).
    bool wait_frames(std::uint64_t frames) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        while (reader_->stats().frames < frames) {
            if (std::chrono::steady_clock::now() > deadline) return false;
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        return true;
    }
    std::vector<core::ImuSample> samples() {
        std::lock_guard<std::mutex> lock(mutex_);
        return samples_;
    }
    void stop() {
        if (!thread_.joinable()) return;
        reader_->request_stop();
        thread_.join();
        EXPECT_TRUE(status_.ok()) << status_.error();
    }

  private:
    std::unique_ptr<CanImuReader> reader_;
    std::thread thread_;
    Status status_ = Ok{};
    std::mutex mutex_;
    std::vector<core::ImuSample> samples_;
};

// What each frame test sets up, in this order: the config's frame map, a reader on its thread
// and a socket to send from (CAN FD when `fd`).
struct FrameRig {
    FrameRig(const CanConfig& config, bool fd)
        : map(make_imu_frame_map(config)), rt(config), tx(CanSocket::open(kInterface, {}, fd)) {}
    // "" when all three are up, else what is not.
    std::string failure() const {
        if (!map.ok()) return "frame map: " + map.error();
        if (!rt.ok()) return "reader did not open";
        if (!tx.ok()) return "send socket: " + tx.error();
        return "";
    }
    Expected<ImuFrameMap> map;
    ReaderThread rt;
    Expected<CanSocket> tx;
};

TEST(CanVm, InterfaceStateAndClearErrors) {
    const auto up = can_interface_up(kInterface);
    ASSERT_TRUE(up.ok()) << up.error();
    EXPECT_TRUE(*up);
    const auto missing = CanSocket::open("nocan7", {}, false);
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("no network interface 'nocan7'"), std::string::npos)
        << missing.error();
}

TEST(CanVm, ImuFramesInSamplesOutInOrderWithKernelStamps) {
    const CanConfig config = split_config();
    FrameRig rig(config, false);
    ASSERT_EQ(rig.failure(), "");

    constexpr int kSamples = 300;
    std::vector<std::int64_t> before(kSamples);
    std::vector<std::int64_t> after(kSamples);
    for (int i = 0; i < kSamples; ++i) {
        CanFrame a;
        CanFrame g;
        ASSERT_EQ(encode_imu_frames(*rig.map, sample(i), static_cast<std::uint8_t>(i), &a, &g), 2);
        before[i] = realtime_ns();
        ASSERT_TRUE(rig.tx->send(a).ok());
        ASSERT_TRUE(rig.tx->send(g).ok());
        after[i] = realtime_ns();
        // Keep the receive queue short, as a 1 kHz IMU would.
        if (i % 25 == 24) {
            ASSERT_TRUE(rig.rt.wait_frames(2U * (i + 1)));
        }
    }
    ASSERT_TRUE(rig.rt.wait_frames(2 * kSamples));
    rig.rt.stop();
    const std::vector<core::ImuSample> got = rig.rt.samples();
    ASSERT_EQ(got.size(), static_cast<std::size_t>(kSamples));
    for (int i = 0; i < kSamples; ++i) {
        const core::ImuSample want = sample(i);
        for (int k = 0; k < 3; ++k) {
            ASSERT_NEAR(got[i].acc_mps2[k], want.acc_mps2[k], 0.5e-3 + 1e-9) << i;
            ASSERT_NEAR(got[i].gyr_radps[k], want.gyr_radps[k], 0.5e-4 + 1e-9) << i;
        }
        // Kernel receive stamps of the two frames, between the sender's clock readings.
        ASSERT_GE(got[i].stamp_s, static_cast<double>(before[i]) * 1e-9 - 1e-6) << i;
        ASSERT_LE(got[i].stamp_s, static_cast<double>(after[i]) * 1e-9 + 1e-3) << i;
        if (i > 0) {
            ASSERT_GT(got[i].stamp_s, got[i - 1].stamp_s) << i;
        }
    }
    const CanReaderStats s = rig.rt.reader().stats();
    EXPECT_EQ(s.frames, 2U * kSamples);
    EXPECT_EQ(s.samples, static_cast<std::uint64_t>(kSamples));
    EXPECT_EQ(s.rejects.total(), 0U);
    EXPECT_EQ(s.kernel_drops, 0U);
}

TEST(CanVm, KernelFilterDropsForeignIds) {
    const CanConfig config = split_config();
    FrameRig rig(config, false);
    ASSERT_EQ(rig.failure(), "");
    CanFrame a;
    CanFrame g;
    encode_imu_frames(*rig.map, sample(1), 0, &a, &g);
    CanFrame foreign = a;
    foreign.id = 0x102;
    CanFrame extended_twin = a;  // 0x100 as a 29-bit id is another id
    extended_twin.extended = true;
    CanFrame high = a;
    high.id = 0x7FF;
    for (int i = 0; i < 20; ++i) {
        ASSERT_TRUE(rig.tx->send(foreign).ok());
        ASSERT_TRUE(rig.tx->send(extended_twin).ok());
        ASSERT_TRUE(rig.tx->send(high).ok());
    }
    ASSERT_TRUE(rig.tx->send(a).ok());
    ASSERT_TRUE(rig.tx->send(g).ok());
    ASSERT_TRUE(rig.rt.wait_frames(2));
    // Anything foreign that got through would be counted before or after the pair: give it time.
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    rig.rt.stop();
    const CanReaderStats s = rig.rt.reader().stats();
    EXPECT_EQ(s.frames, 2U);
    EXPECT_EQ(s.rejects[CanReject::kUnknownId], 0U);
    ASSERT_EQ(rig.rt.samples().size(), 1U);
    EXPECT_NEAR(rig.rt.samples()[0].acc_mps2.x(), sample(1).acc_mps2.x(), 1e-3);
}

TEST(CanVm, BadFramesAreCountedAndNeverReachTheSink) {
    const CanConfig config = split_config();
    FrameRig rig(config, false);
    ASSERT_EQ(rig.failure(), "");
    const auto pair = [&](int i, std::uint8_t counter, CanFrame* a, CanFrame* g) {
        encode_imu_frames(*rig.map, sample(i), counter, a, g);
    };
    CanFrame a;
    CanFrame g;
    pair(0, 0, &a, &g);  // good: counters 0
    ASSERT_TRUE(rig.tx->send(a).ok());
    ASSERT_TRUE(rig.tx->send(g).ok());
    pair(1, 1, &a, &g);
    CanFrame short_frame = a;
    short_frame.len = 6;
    ASSERT_TRUE(rig.tx->send(short_frame).ok());  // wrong DLC
    CanFrame corrupt = a;
    corrupt.data[0] ^= 0x01;
    ASSERT_TRUE(rig.tx->send(corrupt).ok());  // checksum mismatch
    ASSERT_TRUE(rig.tx->send(a).ok());        // good accel, counter 1
    ASSERT_TRUE(rig.tx->send(g).ok());        // good gyro, counter 1
    pair(2, 5, &a, &g);                       // counters jump 1 -> 5 on both frames
    ASSERT_TRUE(rig.tx->send(a).ok());
    ASSERT_TRUE(rig.tx->send(g).ok());
    pair(3, 6, &a, &g);  // in sequence again after the resync
    ASSERT_TRUE(rig.tx->send(a).ok());
    ASSERT_TRUE(rig.tx->send(g).ok());
    ASSERT_TRUE(rig.rt.wait_frames(10));
    rig.rt.stop();
    const CanReaderStats s = rig.rt.reader().stats();
    EXPECT_EQ(s.rejects[CanReject::kWrongDlc], 1U);
    EXPECT_EQ(s.rejects[CanReject::kChecksumMismatch], 1U);
    EXPECT_EQ(s.rejects[CanReject::kCounterJump], 2U);
    EXPECT_EQ(s.rejects[CanReject::kPairMismatch], 0U);
    const auto got = rig.rt.samples();
    ASSERT_EQ(got.size(), 3U);
    EXPECT_NEAR(got[0].acc_mps2.x(), sample(0).acc_mps2.x(), 1e-3);
    EXPECT_NEAR(got[1].acc_mps2.x(), sample(1).acc_mps2.x(), 1e-3);
    EXPECT_NEAR(got[2].acc_mps2.x(), sample(3).acc_mps2.x(), 1e-3);
}

TEST(CanVm, CombinedCanFdFramesWithExtendedIds) {
    CanConfig config;
    config.interface = kInterface;
    config.imu_map.mode = "combined";
    config.imu_map.fd = true;
    config.imu_map.extended_ids = true;
    config.imu_map.accel_id = 0x18FF0010;
    config.imu_map.dlc = 16;
    config.imu_map.accel_bytes = {0, 2, 4};
    config.imu_map.gyro_bytes = {6, 8, 10};
    config.imu_map.big_endian = true;
    config.imu_map.counter_byte = 12;
    config.imu_map.checksum = "sum";
    config.imu_map.checksum_byte = 15;
    FrameRig rig(config, true);
    ASSERT_EQ(rig.failure(), "");
    constexpr int kFrames = 100;
    for (int i = 0; i < kFrames; ++i) {
        CanFrame f;
        ASSERT_EQ(encode_imu_frames(*rig.map, sample(i), static_cast<std::uint8_t>(i), &f, nullptr),
                  1);
        ASSERT_TRUE(rig.tx->send(f).ok());
        if (i % 25 == 24) {
            ASSERT_TRUE(rig.rt.wait_frames(i + 1));
        }
    }
    ASSERT_TRUE(rig.rt.wait_frames(kFrames));
    rig.rt.stop();
    const auto got = rig.rt.samples();
    ASSERT_EQ(got.size(), static_cast<std::size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i) {
        EXPECT_NEAR(got[i].acc_mps2.x(), sample(i).acc_mps2.x(), 0.5e-3 + 1e-9) << i;
        EXPECT_NEAR(got[i].gyr_radps.y(), sample(i).gyr_radps.y(), 0.5e-4 + 1e-9) << i;
        if (i > 0) {
            EXPECT_GT(got[i].stamp_s, got[i - 1].stamp_s) << i;
        }
    }
    EXPECT_EQ(rig.rt.reader().stats().rejects.total(), 0U);
}

TEST(CanVm, HeartbeatAtTheConfiguredRate) {
    CanConfig config = split_config();
    config.heartbeat.enabled = true;
    config.heartbeat.id = 0x180;
    config.heartbeat.rate_hz = 50.0;
    config.heartbeat.checksum = "xor";
    const auto hb_map = make_heartbeat_map(config);
    ASSERT_TRUE(hb_map.ok());
    auto rx = CanSocket::open(kInterface, {{0x180, false}}, false);
    ASSERT_TRUE(rx.ok()) << rx.error();
    auto sender = CanHeartbeatSender::open(config);
    ASSERT_TRUE(sender.ok()) << sender.error();
    (*sender)->set_status(HeartbeatLevel::kWarn, 3, 0.25, 2);
    Status status = Ok{};
    std::thread t([&] { status = (*sender)->run(); });

    constexpr double kWindowS = 1.0;
    std::vector<CanFrame> frames;
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(kWindowS)) {
        CanFrame f;
        const auto got = rx->receive(&f);
        ASSERT_TRUE(got.ok()) << got.error();
        if (*got) {
            frames.push_back(f);
        } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
    }
    const auto stop_at = std::chrono::steady_clock::now();
    (*sender)->request_stop();
    t.join();
    const double stop_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - stop_at)
            .count();
    EXPECT_TRUE(status.ok()) << status.error();
    EXPECT_LT(stop_ms, 250.0) << "run() did not return promptly after request_stop()";

    // One at start, then one per 20 ms: 51 in a 1 s window, give or take the window's edges.
    ASSERT_GE(frames.size(), 46U);
    ASSERT_LE(frames.size(), 53U);
    std::vector<double> dt_ms;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        Heartbeat hb;
        CanReject why{};
        ASSERT_TRUE(decode_heartbeat(*hb_map, frames[i], &hb, &why)) << to_string(why);
        EXPECT_EQ(hb.level, HeartbeatLevel::kWarn);
        EXPECT_EQ(hb.layout, 3);
        EXPECT_EQ(hb.gap_ms, 250);
        EXPECT_EQ(hb.resets, 2);
        EXPECT_EQ(hb.counter, static_cast<std::uint8_t>(i)) << "counter +1 per frame";
        if (i > 0)
            dt_ms.push_back(static_cast<double>(frames[i].stamp_ns - frames[i - 1].stamp_ns) *
                            1e-6);
    }
    std::sort(dt_ms.begin(), dt_ms.end());
    EXPECT_NEAR(dt_ms[dt_ms.size() / 2], 20.0, 3.0) << "median interval";
    const double mean_ms = static_cast<double>(frames.back().stamp_ns - frames.front().stamp_ns) *
                           1e-6 / static_cast<double>(frames.size() - 1);
    // A relative sleep would drift by its wake-up latency every period; 1 ms of slack allows two
    // ticks lost to a stalled emulator.
    EXPECT_NEAR(mean_ms, 20.0, 1.0) << "the timer schedule is absolute: no drift";
    // Every frame sent was received; at most the ones after the window's end were not read.
    EXPECT_GE((*sender)->sent(), frames.size());
    EXPECT_LE((*sender)->sent(), frames.size() + 2);
    EXPECT_EQ((*sender)->send_errors(), 0U);
}

TEST(CanVm, ReaderStopsPromptlyWhileIdle) {
    ReaderThread rt(split_config());
    ASSERT_TRUE(rt.ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto t0 = std::chrono::steady_clock::now();
    rt.stop();
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(ms, 250.0);
}

}  // namespace
}  // namespace plumb::io
