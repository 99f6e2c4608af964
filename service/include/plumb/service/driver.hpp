// The one estimator driver (docs/design.md, "The driver"): it takes events from an io::Source,
// feeds the estimator `estimator.kind` chose (AnyEstimator: the filter or the smoother; add_imu,
// add_scan, poll after every event, flush at the end of the stream), keeps the facts of every scan
// the estimator holds, times the core's phases and hands each result to a DriverSink. plumbd's
// estimator thread runs it behind the rings (RingSource); `plumb replay` runs it behind the bag's
// read stages. What the daemon publishes and what replay writes therefore come from the same loop,
// and replay benchmarks the field code.
//
// It owns no threads and speaks no middleware. It reads the steady clock only through the
// phase timer. After construction it allocates nothing itself; a sink may (replay's writes
// files, the daemon's does not).
//
// Thread contract: one thread calls run/handle/finish and the sink runs on that thread;
// counters() may be read from any thread (relaxed atomics).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "plumb/core/estimator.hpp"
#include "plumb/core/phase.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/preprocess.hpp"
#include "plumb/io/source.hpp"
#include "plumb/service/any_estimator.hpp"

namespace plumb::service {

// The estimator side's counts. Written by the driver's thread, readable from any thread.
struct DriverCounters {
    std::atomic<std::uint64_t> imu_processed{0};
    std::atomic<std::uint64_t> scans_processed{0};
    std::atomic<std::uint64_t> corrected{0};
    std::atomic<std::uint64_t> heartbeats{0};  // health-only outcomes between scans
    std::array<std::atomic<std::uint64_t>, core::kNumImuStatuses> imu_status{};  // by ImuStatus
    std::array<std::atomic<std::uint64_t>, 6> scan_queue_status{};  // by core::ScanQueueStatus
    std::array<std::atomic<std::uint64_t>, 5> scan_status{};        // by core::ScanStatus
    std::atomic<std::uint64_t> points_nonfinite{0};  // removed by preprocessing, all scans
};

// Wall time of each core phase within one poll, read at the phase boundaries the core reports.
class PhaseTimer final : public core::PhaseObserver {
  public:
    void reset() noexcept { total_ms_.fill(0.0); }
    void on_phase(core::Phase phase, bool begin) noexcept override;
    double ms(core::Phase p) const noexcept { return total_ms_[static_cast<std::size_t>(p)]; }
    double total_ms() const noexcept;

  private:
    std::array<std::chrono::steady_clock::time_point, core::kNumPhases> start_{};
    std::array<double, core::kNumPhases> total_ms_{};
};

// One processed scan, as the sinks see it.
struct ScanOutcome {
    core::UpdateResult result;
    io::ScanPrepFacts facts;       // of this scan: preprocessing and arrival (zero when unknown)
    std::uint64_t scan_index = 0;  // processed scans so far, from 1
    const PhaseTimer* timer = nullptr;  // the core's phase times for this scan
    double core_ms() const noexcept { return timer != nullptr ? timer->total_ms() : 0.0; }
};

// The estimator's health between scans (a sensor outage), with the correction gap measured to
// the newest input of either sensor: an outage of the LiDAR (gap to the newest IMU) or of the IMU
// (gap to the newest scan) shows while it lasts.
struct HeartbeatOutcome {
    double stamp_s = 0.0;  // newest input stamp
    core::HealthStatus health;
    std::uint64_t scans_processed = 0;
};

// Receives what the driver does, on the driver's thread. Every hook but on_result is optional.
class DriverSink {
  public:
    virtual ~DriverSink() = default;
    // Any event, before the estimator sees it.
    virtual void on_event(const io::SourceEvent& event) { static_cast<void>(event); }
    // The estimator's verdict on an IMU sample / on queueing a scan (after preprocessing).
    virtual void on_imu(const core::ImuSample& imu, core::ImuStatus status) {
        static_cast<void>(imu);
        static_cast<void>(status);
    }
    virtual void on_scan_queued(const io::SourceEvent& event, core::ScanQueueStatus status) {
        static_cast<void>(event);
        static_cast<void>(status);
    }
    // A ground-truth pose recorded with the input; never input to the estimator.
    virtual void on_ground_truth(const io::GroundTruthPose& pose) { static_cast<void>(pose); }
    // Once, after the event that finished the IMU initialisation.
    virtual void on_initialized(const AnyEstimator& estimator) { static_cast<void>(estimator); }
    // Every processed scan. The estimator's state, map and last scan belong to this outcome.
    virtual void on_result(const AnyEstimator& estimator, const ScanOutcome& outcome) = 0;
    virtual void on_heartbeat(const AnyEstimator& estimator, const HeartbeatOutcome& beat) {
        static_cast<void>(estimator);
        static_cast<void>(beat);
    }
    // After an IMU or scan event and the results it produced.
    virtual void after_event(const io::SourceEvent& event) { static_cast<void>(event); }
};

struct DriverOptions {
    // Preprocess scans that arrive raw (scan_preprocessed false) on the driver's thread. The
    // daemon's readers always preprocess, so it leaves this off and holds no preprocessor.
    bool preprocess_inline = true;
    // A heartbeat outcome when no result went out for this long in sensor time (0: none).
    double health_period_s = 0.0;
};

class Driver {
  public:
    // `sink` must outlive the driver; `counters` too when given (else the driver has its own).
    Driver(const io::PlumbConfig& config, const DriverOptions& options, DriverSink* sink,
           DriverCounters* counters = nullptr);
    Driver(const Driver&) = delete;
    Driver& operator=(const Driver&) = delete;

    // Reads the source to its end, handling each event, then finishes. Returns the events read.
    std::uint64_t run(io::Source& source);
    // One event. A raw scan may be preprocessed in place (the event's buffer is swapped).
    void handle(io::SourceEvent& event);
    // End of the stream: processes every pending scan.
    void finish();

    const AnyEstimator& estimator() const noexcept { return estimator_; }
    AnyEstimator& estimator() noexcept { return estimator_; }
    const DriverCounters& counters() const noexcept { return *counters_; }
    // Stamp of the last accepted correction (or map initialisation), NaN before any.
    double last_correction_s() const noexcept { return last_correction_s_; }

  private:
    void on_imu_event(const io::SourceEvent& event);
    void on_scan_event(io::SourceEvent& event);
    void poll_all(bool flush);
    void emit(const core::UpdateResult& r);
    void maybe_heartbeat();

    AnyEstimator estimator_;
    DriverOptions options_;
    DriverSink* sink_;
    DriverCounters own_counters_;
    DriverCounters* counters_;
    std::size_t reserve_points_;
    std::optional<io::Preprocessor> preprocessor_;
    core::Scan down_;  // inline preprocessing's output buffer
    PhaseTimer timer_;
    ScanOutcome outcome_;
    // Facts of the scans the estimator holds, oldest first; the estimator processes (or drops)
    // its pending scans in the same order, so the head belongs to the next result. It holds at
    // most a handful, so a fixed ring is enough.
    std::array<io::ScanPrepFacts, 16> queued_{};
    std::size_t queued_head_ = 0;
    std::size_t queued_count_ = 0;
    bool was_initialized_ = false;
    double last_correction_s_;
    double newest_stamp_s_;
    double last_output_stamp_s_;
};

}  // namespace plumb::service
