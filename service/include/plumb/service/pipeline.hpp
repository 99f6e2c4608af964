// The daemon's pipeline (DESIGN.md §5): reader threads push IMU samples and scans into SPSC
// rings; the estimator thread reads them through a RingSource (an io::Source, like replay's
// bag) and runs the one estimator driver (Driver, the loop `plumb replay` runs too); results go
// through a third ring to the publisher thread, which hands them to the sinks (DDS writers, the TUM
// file, tests' fakes).
//
// Overflow policy: an IMU sample that finds its ring full is refused and counted as an error
// (the ring is sized for bursts, so this means the estimator stalled); a scan that finds its
// ring full, is larger than the buffers, or arrives late is dropped whole and counted; a
// result the publisher has no room for is counted. Nothing blocks the estimator thread.
//
// Thread contract: one thread calls push_imu, one (possibly the same) calls push_scan; start,
// close_input, stop and the getters are for the owning thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/core/types.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/preprocess.hpp"
#include "plumb/service/doorbell.hpp"
#include "plumb/service/driver.hpp"
#include "plumb/service/log.hpp"
#include "plumb/service/record_builder.hpp"
#include "plumb/service/records.hpp"
#include "plumb/service/ring_source.hpp"
#include "plumb/service/spsc_ring.hpp"

namespace plumb::service {

// Plain copy of the counters for sinks and status lines.
struct CountersSnapshot {
    std::uint64_t imu_in = 0, imu_ring_full = 0, imu_processed = 0, imu_rejected = 0;
    std::uint64_t scan_in = 0, scan_ring_full = 0, scan_oversized = 0, scan_late = 0;
    std::uint64_t scan_queue_rejected = 0;  // refused or dropped by Estimator::add_scan
    std::uint64_t input_imu_rejected = 0, input_scans_rejected = 0, points_nonfinite = 0;
    std::uint64_t scans_processed = 0, corrected = 0, output_ring_full = 0, published = 0;
    std::uint64_t log_dropped = 0;
    std::uint64_t cloud_ring_full = 0, clouds_published = 0, heartbeats = 0;
    std::uint64_t peers_refused = 0;  // DDS Security refusals of remote participants
    std::uint64_t drops() const {
        return imu_ring_full + scan_ring_full + scan_oversized + scan_late + output_ring_full;
    }
};
CountersSnapshot snapshot(const PipelineCounters& c);

struct LatencyStats {
    std::uint64_t samples = 0;
    double p50_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
    double rate_hz = 0.0;                         // results over the last window
    double core_p50_ms = 0.0, core_p99_ms = 0.0;  // per-scan core time, same window
};

// What travels with every record to the sinks, besides the record: counts and latency so far.
struct PublishInfo {
    double latency_ms = 0.0;      // scan end (or reader receipt) to this publish
    std::int64_t publish_ns = 0;  // steady clock when the publisher took the result
    CountersSnapshot counters;
    LatencyStats latency;  // over the results published before this one
};

// Receives results on the publisher thread (may block briefly, may allocate).
class OutputSink {
  public:
    virtual ~OutputSink() = default;
    // Every result and heartbeat (record.heartbeat: health only, no new pose).
    virtual void publish(const OutputRecord& record, const PublishInfo& info) = 0;
    // A registered cloud (service.cloud_every_n), right after the result of its scan.
    virtual void publish_cloud(const CloudRecord& cloud) { static_cast<void>(cloud); }
    // Once, after the last result, before the publisher thread ends (final health).
    virtual void finish(const CountersSnapshot& counters) { static_cast<void>(counters); }
};

class Pipeline final : private DriverSink {
  public:
    explicit Pipeline(const io::PlumbConfig& config);
    ~Pipeline() override;
    Pipeline(const Pipeline&) = delete;
    Pipeline& operator=(const Pipeline&) = delete;

    // Before start().
    void add_sink(OutputSink* sink) { sinks_.push_back(sink); }
    void set_logger(Logger* logger);
    // Latency is measured from the scan end in the sensor clock, converted with
    // steady_clock_s = stamp_s + offset (the demo knows it); otherwise from reader receipt.
    void set_sensor_clock_offset(double steady_minus_sensor_s);
    // Stream modifiers (start offset, dropout, range cap, FoV) between the rings and the
    // driver: the same io::ModifierChain `plumb replay` wraps around a bag. Here they act on the
    // scans as the readers preprocessed them (dropout removes whole scans either way).
    void set_modifiers(const io::ModifierSpec& spec);
    // What each modifier did (after the estimator thread finished); empty without modifiers.
    std::vector<io::ModifierReport> modifier_reports() const;

    // Starts the estimator and publisher threads, applying the configured SCHED_FIFO priority
    // and CPU affinity to the estimator thread. Returns warnings (failures to get them).
    std::vector<std::string> start();

    // Reader side. push_imu: false when the IMU ring is full (counted). push_scan preprocesses
    // on the calling thread straight into a ring slot; false when dropped (counted).
    // `received_ns` is when the reader got the message `raw` was decoded from (steady clock);
    // 0: now, for a caller that has no decoding stage of its own.
    bool push_imu(const core::ImuSample& imu);
    bool push_scan(const core::Scan& raw, std::int64_t received_ns = 0);
    // A scan some other stage already preprocessed (same rules; copied into a reserved slot,
    // so this allocates nothing).
    bool push_preprocessed(const core::Scan& down, const ScanFacts& facts);
    // Inputs count what they refused before the rings (any thread): bad IMU samples or frames,
    // bad clouds, non-finite points removed from delivered clouds. The counts travel with every
    // record to the sinks (PublishInfo::counters), so Health needs nothing from the inputs.
    void count_input_rejected(std::uint64_t imu, std::uint64_t scans) noexcept;
    void count_points_nonfinite(std::uint64_t n) noexcept;
    // Remote DDS participants refused by DDS Security (the DDS edge, from the main loop).
    void count_peers_refused(std::uint64_t n) noexcept;
    // For an input that counts into the pipeline directly (a DDS reader's malformed samples).
    std::atomic<std::uint64_t>* input_imu_rejected_counter() {
        return &counters_.input_imu_rejected;
    }
    std::atomic<std::uint64_t>* input_scans_rejected_counter() {
        return &counters_.input_scans_rejected;
    }
    // Queued entries (producers use them for back-pressure when replaying a recording).
    std::size_t imu_queued() const { return imu_ring_.size(); }
    std::size_t scan_queued() const { return scan_ring_.size(); }
    std::size_t scan_capacity() const { return scan_ring_.capacity(); }
    // Producers are done: the estimator drains the rings, flushes and the publisher drains.
    void close_input();
    // Waits until both threads have finished after close_input(); false on timeout.
    bool wait_finished(double timeout_s);
    // Clean shutdown: close the input, give the threads `drain_timeout_s` to finish, then stop
    // them where they are; joins both. Idempotent.
    void stop(double drain_timeout_s = 0.5);

    const PipelineCounters& counters() const { return counters_; }
    std::uint64_t heartbeat() const { return source_.heartbeat(); }
    // Steady-clock ns of the last result the estimator produced (0: none yet).
    std::int64_t last_result_ns() const { return last_result_ns_.load(); }
    // Rings currently holding input (for the stall rule).
    bool input_pending() const { return !imu_ring_.empty() || !scan_ring_.empty(); }
    LatencyStats latency(bool whole_run = false) const;
    // The last result published (for the status line), false before any.
    bool last_output(OutputRecord* out) const;
    const AnyEstimator& estimator() const { return driver_.estimator(); }
    std::size_t max_raw_points() const { return max_raw_points_; }

  private:
    // DriverSink, on the estimator thread.
    void on_event(const io::SourceEvent& event) override;
    void on_imu(const core::ImuSample& imu, core::ImuStatus status) override;
    void on_initialized(const AnyEstimator& estimator) override;
    void on_result(const AnyEstimator& estimator, const ScanOutcome& outcome) override;
    void on_heartbeat(const AnyEstimator& estimator, const HeartbeatOutcome& beat) override;
    // Hands a record to the publisher through the output ring (never blocks).
    void forward(const OutputRecord& record) noexcept;
    // A scan into a ring slot that `fill` writes (counted: in, oversized, ring full).
    template <class Fill>
    bool push_scan_slot(std::size_t points, std::size_t max_points, Fill&& fill);
    bool push_cloud(const OutputRecord& record) noexcept;
    void estimator_main();
    void publisher_main();
    LatencyStats latency_locked(bool whole_run) const;  // stats_mutex_ held

    io::PlumbConfig config_;
    std::size_t max_raw_points_;
    PipelineCounters counters_;
    SpscRing<ImuRecord> imu_ring_;
    SpscRing<ScanRecord> scan_ring_;
    SpscRing<OutputRecord> out_ring_;
    SpscRing<CloudRecord> cloud_ring_;
    Doorbell input_bell_;
    Doorbell output_bell_;
    RingSource source_;
    io::ModifierSpec modifier_spec_;
    std::unique_ptr<io::ModifierChain> modifiers_;  // built in start(), null without modifiers
    Driver driver_;
    RecordBuilder builder_;
    io::Preprocessor preprocessor_;  // reader side (push_scan's thread)
    LogQueue log_queue_;
    Logger* logger_ = nullptr;
    std::vector<OutputSink*> sinks_;
    bool have_offset_ = false;
    double offset_s_ = 0.0;
    int corrected_since_cloud_ = 0;  // estimator thread

    std::thread estimator_thread_;
    std::thread publisher_thread_;
    std::atomic<bool> estimator_done_{false};
    std::atomic<bool> publisher_done_{false};
    std::atomic<bool> publisher_stop_{false};
    std::atomic<std::int64_t> last_result_ns_{0};
    std::atomic<int> sched_result_{0};  // set by the estimator thread: 1 done, -1 warnings
    std::vector<std::string> sched_warnings_;
    bool started_ = false;
    bool stopped_ = false;

    mutable std::mutex stats_mutex_;          // publisher writes, owner reads
    std::vector<double> latency_window_ms_;   // ring of the last kWindow
    std::vector<double> core_window_ms_;      // same slots: the results' core times
    mutable std::vector<double> scratch_ms_;  // sorted copies for the window's percentiles
    std::size_t latency_next_ = 0;
    std::vector<double> latency_all_ms_;  // whole run, up to kAllCapacity
    std::vector<std::int64_t> publish_ns_window_;
    double latency_max_ms_ = 0.0;
    bool have_last_ = false;
    OutputRecord last_;
};

// SCHED_FIFO at `priority` (0: leave the policy) and affinity to `cpus` (empty: leave it) for
// the calling thread. Returns one warning per failure; never fails hard.
std::vector<std::string> apply_thread_scheduling(int priority, const std::vector<int>& cpus);

}  // namespace plumb::service
