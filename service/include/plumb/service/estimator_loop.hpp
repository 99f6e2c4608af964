// The estimator side of the daemon, shared with the direct (single-thread) path the tests
// compare against: it drives core::Estimator exactly as `plumb replay` does (add_imu, add_scan,
// poll after every event, flush at the end) and turns each UpdateResult into an OutputRecord.
// Scans arrive preprocessed (ScanRecord): preprocessing is a pure function of the scan, so doing
// it on the reader thread gives the same input to the estimator as replay's in-loop call.
//
// Thread contract: one thread calls everything; nothing allocates after construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "plumb/core/estimator.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/records.hpp"

namespace plumb::service {

class ResultHandler {
  public:
    virtual ~ResultHandler() = default;
    // Called on the estimator thread for every processed scan; must not block or allocate.
    virtual void on_result(const OutputRecord& record) noexcept = 0;
};

class EstimatorLoop {
  public:
    // `counters` and `handler` must outlive the loop; handler may be null.
    EstimatorLoop(const io::PlumbConfig& config, PipelineCounters* counters,
                  ResultHandler* handler);

    void on_imu(const core::ImuSample& imu) noexcept;
    void on_scan(const core::Scan& scan, const ScanFacts& facts) noexcept;
    // End of the stream: processes every pending scan (replay's flush).
    void finish() noexcept;
    // The event about to be handed in: when it was taken and when its reader received it
    // (steady clock ns), copied into the results it produces (the latency breakdown).
    void set_trigger(std::int64_t taken_ns, std::int64_t arrival_ns) noexcept {
        trigger_ns_ = taken_ns;
        trigger_arrival_ns_ = arrival_ns;
    }
    // Hands the handler a heartbeat record: the current state and health with the correction
    // gap measured to `newest_stamp_s` (the newest input of either sensor), so an outage of the
    // LiDAR (gap to the newest IMU) or of the IMU (gap to the newest scan) shows in Health.
    void heartbeat(double newest_stamp_s) noexcept;
    // Stamp of the last result or heartbeat handed out, NaN before any.
    double last_output_stamp_s() const noexcept { return last_output_stamp_s_; }

    const core::Estimator& estimator() const noexcept { return estimator_; }
    // Stamp of the newest IMU sample handed in (for the late-scan rule), -inf before any.
    double last_imu_stamp_s() const noexcept { return last_imu_stamp_s_; }

  private:
    void poll_all(bool flush) noexcept;
    void emit(const core::UpdateResult& r, double core_ms) noexcept;
    void fill_state(OutputRecord* o) const noexcept;

    core::Estimator estimator_;
    PipelineCounters* counters_;
    ResultHandler* handler_;
    double imu_gyr_cov_ = 0.0;
    double last_correction_s_;
    double last_imu_stamp_s_;
    double last_output_stamp_s_;
    std::int64_t trigger_ns_ = 0;
    std::int64_t trigger_arrival_ns_ = 0;
    core::ImuSample last_imu_;
    // Facts of the scans the estimator holds, oldest first (replay's FIFO, fixed capacity: the
    // estimator holds at most a handful).
    std::array<ScanFacts, 16> queued_{};
    std::size_t queued_head_ = 0;
    std::size_t queued_count_ = 0;
    OutputRecord out_;
};

}  // namespace plumb::service
