// SocketCAN frame codec (DESIGN.md §4): pure functions and a small stateful decoder, no sockets.
// The IMU frame map comes from CanConfig; the heartbeat frame has a fixed layout (below).
//
// Checksums (can.imu_map.checksum, can.heartbeat.checksum), over every data byte of the frame
// except the checksum byte itself, counter included:
//   xor: b0 ^ b1 ^ ... ;  sum: (b0 + b1 + ...) mod 256.
// Rolling counter: the low `counter_bits` bits of `counter_byte`, +1 per frame of one id,
// wrapping at 2^bits.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "plumb/core/types.hpp"
#include "plumb/io/can_config.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::io {

inline constexpr int kCanMaxDataBytes = 64;  // CAN FD; classic CAN carries up to 8

// One CAN frame as plumb sees it: flags split out of the id, data, kernel receive time.
struct CanFrame {
    std::uint32_t id = 0;   // 11 or 29 bits, no flag bits
    bool extended = false;  // 29-bit id
    bool fd = false;        // CAN FD frame
    std::uint8_t len = 0;   // data bytes
    std::array<std::uint8_t, kCanMaxDataBytes> data{};
    std::int64_t stamp_ns = 0;  // CLOCK_REALTIME of reception (SO_TIMESTAMPNS)
};

enum class CanChecksum : std::uint8_t { kNone, kXor, kSum };
// "none" | "xor" | "sum"; false for anything else.
bool parse_can_checksum(std::string_view name, CanChecksum* out);
// The checksum of data[0, len) without data[skip] (skip < 0: every byte).
std::uint8_t can_checksum(CanChecksum kind, const std::uint8_t* data, int len, int skip);

// Integer at data[0, bytes) (1, 2 or 4 bytes), two's complement when `is_signed`.
std::int64_t can_read_int(const std::uint8_t* data, int bytes, bool is_signed, bool big_endian);
// Writes the low `bytes` bytes of `value` (the caller saturates it to the field's range).
void can_write_int(std::int64_t value, std::uint8_t* data, int bytes, bool big_endian);

// Why a frame never reached the filter. Counted per reason.
enum class CanReject : std::uint8_t {
    kWrongDlc,          // data length differs from the map's
    kUnknownId,         // id (or id kind) not in the map, remote or error frame
    kCounterJump,       // rolling counter did not advance by one
    kChecksumMismatch,  // checksum byte disagrees with the data
    kPairMismatch,      // split mode: accel and gyro frames not within max_pair_dt, or unpaired
};
inline constexpr int kNumCanRejects = 5;
std::string_view to_string(CanReject reason);

struct CanRejectCounts {
    std::array<std::uint64_t, kNumCanRejects> count{};
    std::uint64_t& operator[](CanReject r) { return count[static_cast<int>(r)]; }
    std::uint64_t operator[](CanReject r) const { return count[static_cast<int>(r)]; }
    std::uint64_t total() const;
};

// CanImuMapConfig checked and turned into what the decoder reads per frame.
struct ImuFrameMap {
    bool combined = false;
    bool extended = false;
    bool fd = false;
    std::uint32_t accel_id = 0;
    std::uint32_t gyro_id = 0;  // == accel_id when combined
    int dlc = 8;
    int value_bytes = 2;
    bool is_signed = true;
    bool big_endian = false;
    std::array<int, 3> accel_bytes{};
    std::array<int, 3> gyro_bytes{};
    Eigen::Vector3d accel_scale = Eigen::Vector3d::Ones();
    Eigen::Vector3d accel_offset = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyro_scale = Eigen::Vector3d::Ones();
    Eigen::Vector3d gyro_offset = Eigen::Vector3d::Zero();
    int counter_byte = -1;
    int counter_bits = 8;
    CanChecksum checksum = CanChecksum::kNone;
    int checksum_byte = 0;
    std::int64_t max_pair_dt_ns = 0;
};
// Error (naming the key) when the config breaks a rule of can_config_issue().
Expected<ImuFrameMap> make_imu_frame_map(const CanConfig& config);

// Turns received frames into IMU samples. Split mode pairs the latest accel and gyro frames;
// the sample's stamp is the midpoint of their kernel stamps. Not thread-safe: one reader owns it.
class ImuFrameDecoder {
  public:
    enum class Result : std::uint8_t {
        kSample,    // *out holds a new sample
        kPending,   // accepted, waiting for its partner frame (split mode)
        kRejected,  // counted in rejects(); *reason says why
    };

    explicit ImuFrameDecoder(const ImuFrameMap& map) : map_(map) {}

    Result push(const CanFrame& frame, core::ImuSample* out, CanReject* reason = nullptr);

    const ImuFrameMap& map() const { return map_; }
    const CanRejectCounts& rejects() const { return rejects_; }
    std::uint64_t samples() const { return samples_; }
    // Forgets pending frames and counters (after a bus-off or a reconnect); keeps the counts.
    void reset();

  private:
    struct Pending {
        bool valid = false;
        std::int64_t stamp_ns = 0;
        Eigen::Vector3d value = Eigen::Vector3d::Zero();
    };
    struct Counter {
        bool seen = false;
        std::uint8_t last = 0;
    };
    Result reject(CanReject r, CanReject* reason);
    bool counter_ok(Counter* c, std::uint8_t value);
    Eigen::Vector3d read_vec(const CanFrame& f, const std::array<int, 3>& bytes,
                             const Eigen::Vector3d& scale, const Eigen::Vector3d& offset) const;

    ImuFrameMap map_;
    Pending accel_;
    Pending gyro_;
    Counter accel_counter_;
    Counter gyro_counter_;
    CanRejectCounts rejects_;
    std::uint64_t samples_ = 0;
};

// The frames an IMU following `map` sends for `sample` (tests, simulators, the VM test): one in
// combined mode (written to *accel_frame), accel and gyro in split mode. Values are rounded to the
// nearest LSB and saturated to the field; `counter` is masked to counter_bits. Returns the number
// of frames written. stamp_ns is left 0: the kernel stamps on reception.
int encode_imu_frames(const ImuFrameMap& map, const core::ImuSample& sample, std::uint8_t counter,
                      CanFrame* accel_frame, CanFrame* gyro_frame);

// Heartbeat frame, 8 bytes, little-endian:
//   [0] level (0 OK, 1 WARN, 2 ERROR)   [1] layout (core::LayoutId value)
//   [2..3] correction gap, ms, saturated at 65535   [4..5] resets, saturated at 65535
//   [6] rolling counter, +1 per frame   [7] checksum of [0..6] (0 when none)
enum class HeartbeatLevel : std::uint8_t { kOk = 0, kWarn = 1, kError = 2 };
inline constexpr int kHeartbeatBytes = 8;
inline constexpr std::uint16_t kHeartbeatSaturated = 0xFFFF;

struct Heartbeat {
    HeartbeatLevel level = HeartbeatLevel::kOk;
    std::uint8_t layout = 0;
    std::uint16_t gap_ms = 0;
    std::uint16_t resets = 0;
    std::uint8_t counter = 0;
};
// The gap as sent: rounded to ms, negative as 0, non-finite or too long as 65535.
std::uint16_t heartbeat_gap_ms(double correction_gap_s);
std::uint16_t heartbeat_resets(std::uint64_t resets);

struct HeartbeatMap {
    std::uint32_t id = 0;
    bool extended = false;
    CanChecksum checksum = CanChecksum::kXor;
};
Expected<HeartbeatMap> make_heartbeat_map(const CanConfig& config);

CanFrame encode_heartbeat(const HeartbeatMap& map, const Heartbeat& hb);
// False with *reason for a frame of another id, a wrong length or a bad checksum (the
// supervisor's side, and the tests'). The level byte is passed through as sent.
bool decode_heartbeat(const HeartbeatMap& map, const CanFrame& frame, Heartbeat* out,
                      CanReject* reason);

}  // namespace plumb::io
