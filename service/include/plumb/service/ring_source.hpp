// The live input as an io::Source: the estimator thread reads the IMU and scan rings through
// the same interface replay reads a bag, in the order a recording would have them. The rule
// (the simulator's and a bag's): every IMU sample stamped at or before a scan's end comes
// before that scan, so the estimator sees the same sequence live as in replay whatever the
// thread timing was, as long as nothing was dropped. A scan waits at most sync_wait_s (wall) for
// IMU to cover its end; a scan that ends more than late_scan_s before IMU already handed on is
// late and dropped whole (counted).
//
// Thread contract: one consumer thread calls next(); producers push into the rings and ring
// the doorbell; close() and request_stop() may be called from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "plumb/io/source.hpp"
#include "plumb/service/doorbell.hpp"
#include "plumb/service/records.hpp"
#include "plumb/service/spsc_ring.hpp"

namespace plumb::service {

struct RingSourceOptions {
    double sync_wait_s = 0.05;
    double late_scan_s = 0.5;
    double idle_wake_s = 0.1;  // longest sleep, so the heartbeat moves while input is absent
    // False without IMU (layout lidar_only): a scan is due at once, no IMU can cover it.
    bool imu_expected = true;
};

class RingSource final : public io::Source {
  public:
    RingSource(SpscRing<ImuRecord>* imu, SpscRing<ScanRecord>* scan, Doorbell* bell,
               PipelineCounters* counters, const RingSourceOptions& options);

    // Blocks until an event is due; false once close() was called and the rings are drained,
    // or at once after request_stop(). For a scan, event->scan is copied into the event's
    // reserved buffer, marked preprocessed, with its facts (raw count, timings) in scan_prep;
    // event->arrival_ns is the reader's receipt of either kind.
    bool next(io::SourceEvent* event) override;
    const io::Diagnostics& diagnostics() const override { return diagnostics_; }
    std::string describe() const override { return "live rings (imu, scan)"; }

    // Producers are done: drain what is queued, then end the stream.
    void close() noexcept;
    // End now, leaving whatever is queued.
    void request_stop() noexcept;
    // Bumped on every pass of next(), sleeping or not: the watchdog's sign of life.
    std::uint64_t heartbeat() const noexcept { return heartbeat_.load(std::memory_order_relaxed); }

  private:
    SpscRing<ImuRecord>* imu_;
    SpscRing<ScanRecord>* scan_;
    Doorbell* bell_;
    PipelineCounters* counters_;
    RingSourceOptions options_;
    io::Diagnostics diagnostics_;  // decode rejections are counted by the readers, not here
    double last_imu_stamp_s_;
    std::int64_t scan_waiting_since_ns_ = -1;  // wall time the head scan started to wait
    std::atomic<bool> closed_{false};
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> heartbeat_{0};
};

}  // namespace plumb::service
