// SocketCAN: a thin raw-socket layer under the codec (DESIGN.md §4, §5). The IMU reader decodes
// frames into core::ImuSample and hands each to a sink (the service pushes it into its IMU ring);
// the heartbeat sender sends the health heartbeat at a fixed rate. Both own no thread: the
// service runs `run()` on a thread of its own and ends it with `request_stop()`.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "plumb/core/types.hpp"
#include "plumb/io/can_codec.hpp"
#include "plumb/io/can_config.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::io {

inline constexpr std::uint32_t kInvalidCanId = 0xFFFFFFFFU;

struct CanFilterId {
    std::uint32_t id = 0;
    bool extended = false;
};

// A raw CAN socket (PF_CAN, SOCK_RAW, CAN_RAW) bound to one interface.
class CanSocket {
  public:
    // Receives only `ids` (kernel CAN_RAW_FILTER, exact id and id kind; empty: nothing), with
    // kernel receive stamps (SO_TIMESTAMPNS). `fd`: CAN FD frames too. Errors name the interface
    // and say what to do (no AF_CAN in the kernel, no such interface, interface down).
    static Expected<CanSocket> open(const std::string& interface,
                                    const std::vector<CanFilterId>& ids, bool fd);

    CanSocket(CanSocket&& other) noexcept;
    CanSocket& operator=(CanSocket&& other) noexcept;
    CanSocket(const CanSocket&) = delete;
    CanSocket& operator=(const CanSocket&) = delete;
    ~CanSocket();

    // One frame, non-blocking: true and *frame filled, false when none is queued. A remote or
    // error frame comes back with id kInvalidCanId, which no map holds, so decoders count it.
    Expected<bool> receive(CanFrame* frame);
    Status send(const CanFrame& frame);
    // Frames dropped by the kernel because the socket's receive queue was full (SO_RXQ_OVFL),
    // as of the last receive.
    std::uint32_t kernel_drops() const { return kernel_drops_; }
    // errno of the last failed receive or send (ENETDOWN: the interface went down).
    int last_error() const { return last_error_; }
    int native_handle() const { return fd_; }

  private:
    explicit CanSocket(int fd) : fd_(fd) {}
    int fd_ = -1;
    std::uint32_t kernel_drops_ = 0;
    int last_error_ = 0;
};

// Whether `interface` exists and is up (SIOCGIFFLAGS). libsocketcan's controller state (bitrate,
// bus-off) is not used: vcan has none, and a bus-off shows as silence the service already times.
Expected<bool> can_interface_up(const std::string& interface);

// Counters a reader thread publishes; any thread may read a snapshot.
struct CanReaderStats {
    std::uint64_t frames = 0;        // received from the socket
    std::uint64_t samples = 0;       // handed to the sink
    CanRejectCounts rejects;         // frames that never reached the sink, per reason
    std::uint64_t kernel_drops = 0;  // receive-queue overflows (frames lost before plumb saw them)
    std::uint64_t read_errors = 0;   // failed reads (interface down, ...), retried
};

class CanImuReader {
  public:
    using Sink = std::function<void(const core::ImuSample&)>;
    using RejectSink = std::function<void(std::uint64_t frames)>;

    // Socket on config.interface filtered to the map's IMU ids. Error for a bad map or socket.
    static Expected<std::unique_ptr<CanImuReader>> open(const CanConfig& config);
    ~CanImuReader();
    CanImuReader(const CanImuReader&) = delete;
    CanImuReader& operator=(const CanImuReader&) = delete;

    // Reads until request_stop(), calling `sink` on this thread once per decoded sample, in
    // arrival order, and `on_reject` (may be empty) with the frames each push made the decoder
    // reject, so a consumer can count bad frames forward with its data. Transient read errors
    // (interface down) are counted and retried; returns an error only when the socket itself
    // breaks.
    Status run(const Sink& sink, const RejectSink& on_reject = {});
    // Any thread, async-signal-safe; a run() already stopped returns at once next time.
    void request_stop();
    CanReaderStats stats() const;

  private:
    CanImuReader(CanSocket socket, const ImuFrameMap& map, int stop_fd);
    void publish_stats();

    CanSocket socket_;
    ImuFrameDecoder decoder_;
    int stop_fd_ = -1;  // eventfd: wakes poll() for request_stop()
    std::uint64_t frames_ = 0;
    std::uint64_t read_errors_ = 0;
    // Snapshot for other threads; written by the run() thread only.
    std::atomic<std::uint64_t> pub_frames_{0};
    std::atomic<std::uint64_t> pub_samples_{0};
    std::array<std::atomic<std::uint64_t>, kNumCanRejects> pub_rejects_{};
    std::atomic<std::uint64_t> pub_drops_{0};
    std::atomic<std::uint64_t> pub_read_errors_{0};
};

class CanHeartbeatSender {
  public:
    // Socket on config.interface (it receives nothing). Error for a bad map or socket.
    static Expected<std::unique_ptr<CanHeartbeatSender>> open(const CanConfig& config);
    ~CanHeartbeatSender();
    CanHeartbeatSender(const CanHeartbeatSender&) = delete;
    CanHeartbeatSender& operator=(const CanHeartbeatSender&) = delete;

    // What the next frames say. Any thread, lock-free (one atomic word), never blocks the
    // estimator thread.
    void set_status(HeartbeatLevel level, int layout, double correction_gap_s,
                    std::uint64_t resets);
    // Sends one frame every 1 / rate_hz on an absolute schedule (CLOCK_MONOTONIC timerfd, so no
    // drift) until request_stop(); the counter advances per frame sent. A send that fails
    // (queue full, interface down) is counted and the schedule goes on.
    Status run();
    void request_stop();
    std::uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }
    std::uint64_t send_errors() const { return send_errors_.load(std::memory_order_relaxed); }

  private:
    CanHeartbeatSender(CanSocket socket, const HeartbeatMap& map, double rate_hz, int stop_fd);

    CanSocket socket_;
    HeartbeatMap map_;
    double rate_hz_;
    int stop_fd_ = -1;
    std::uint8_t counter_ = 0;
    std::atomic<std::uint64_t> status_{0};  // level | layout << 8 | gap_ms << 16 | resets << 32
    std::atomic<std::uint64_t> sent_{0};
    std::atomic<std::uint64_t> send_errors_{0};
};

}  // namespace plumb::io
