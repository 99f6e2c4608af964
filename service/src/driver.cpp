#include "plumb/service/driver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace plumb::service {

namespace {

using Clock = std::chrono::steady_clock;

template <class Array, class E>
void bump(Array& a, E e) {
    const auto i = static_cast<std::size_t>(e);
    if (i < a.size()) a[i].fetch_add(1, std::memory_order_relaxed);
}

bool anchors(core::ScanStatus s) {
    return s == core::ScanStatus::kCorrected || s == core::ScanStatus::kMapInitialized;
}

}  // namespace

void PhaseTimer::on_phase(core::Phase phase, bool begin) noexcept {
    const auto i = static_cast<std::size_t>(phase);
    if (begin) {
        start_[i] = Clock::now();
    } else {
        total_ms_[i] += std::chrono::duration<double, std::milli>(Clock::now() - start_[i]).count();
    }
}

double PhaseTimer::total_ms() const noexcept {
    double sum = 0.0;
    for (double v : total_ms_) sum += v;
    return sum;
}

Driver::Driver(const io::PlumbConfig& config, const DriverOptions& options, DriverSink* sink,
               DriverCounters* counters)
    : estimator_(config),
      options_(options),
      sink_(sink),
      counters_(counters != nullptr ? counters : &own_counters_),
      reserve_points_(config.estimator.max_scan_points),
      last_correction_s_(std::nan("")),
      newest_stamp_s_(-std::numeric_limits<double>::infinity()),
      last_output_stamp_s_(std::nan("")) {
    if (options_.preprocess_inline) {
        preprocessor_.emplace(config.preprocess, config.estimator.max_scan_points);
        down_.points.reserve(config.estimator.max_scan_points);
    }
    outcome_.timer = &timer_;
}

std::uint64_t Driver::run(io::Source& source) {
    io::SourceEvent event;
    // Sources refill the event's scan in place; reserved once, copying a scan allocates nothing.
    event.scan.points.reserve(reserve_points_);
    std::uint64_t events = 0;
    while (source.next(&event)) {
        ++events;
        handle(event);
    }
    finish();
    return events;
}

void Driver::handle(io::SourceEvent& event) {
    sink_->on_event(event);
    switch (event.kind) {
        case io::EventKind::kImu:
            on_imu_event(event);
            break;
        case io::EventKind::kScan:
            on_scan_event(event);
            break;
        case io::EventKind::kGroundTruth:
            // Recorded with the input for the evaluation; not input to the estimator.
            sink_->on_ground_truth(event.ground_truth);
            return;
    }
    poll_all(false);
    if (!was_initialized_ && estimator_.initialized()) {
        was_initialized_ = true;
        sink_->on_initialized(estimator_);
    }
    maybe_heartbeat();
    sink_->after_event(event);
}

void Driver::finish() { poll_all(true); }

void Driver::on_imu_event(const io::SourceEvent& event) {
    newest_stamp_s_ = std::max(newest_stamp_s_, event.imu.stamp_s);
    const core::ImuStatus s = estimator_.add_imu(event.imu);
    bump(counters_->imu_status, s);
    counters_->imu_processed.fetch_add(1, std::memory_order_relaxed);
    sink_->on_imu(event.imu, s);
}

void Driver::on_scan_event(io::SourceEvent& event) {
    if (!event.scan_preprocessed && preprocessor_) {
        const auto t0 = Clock::now();
        const io::PreprocessStats st = preprocessor_->run(event.scan, &down_);
        std::swap(event.scan, down_);
        event.scan_preprocessed = true;
        event.scan_prep.points_raw = st.points_in;
        event.scan_prep.points_nonfinite = st.nonfinite;
        event.scan_prep.pre_ms =
            std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    }
    newest_stamp_s_ = std::max(newest_stamp_s_, event.scan.end_stamp_s());
    counters_->points_nonfinite.fetch_add(event.scan_prep.points_nonfinite,
                                          std::memory_order_relaxed);
    const core::ScanQueueStatus q = estimator_.add_scan(event.scan);
    bump(counters_->scan_queue_status, q);
    // A dropped oldest scan takes its facts with it; a queued one leaves its facts behind.
    if (q == core::ScanQueueStatus::kDroppedOldest && queued_count_ > 0) {
        queued_head_ = (queued_head_ + 1) % queued_.size();
        --queued_count_;
    }
    if ((q == core::ScanQueueStatus::kQueued || q == core::ScanQueueStatus::kDroppedOldest) &&
        queued_count_ < queued_.size()) {
        queued_[(queued_head_ + queued_count_) % queued_.size()] = event.scan_prep;
        ++queued_count_;
    }
    sink_->on_scan_queued(event, q);
}

void Driver::poll_all(bool flush) {
    core::UpdateResult r;
    for (;;) {
        timer_.reset();
        const bool got = flush ? estimator_.flush(&r, &timer_) : estimator_.poll(&r, &timer_);
        if (!got) break;
        emit(r);
    }
}

void Driver::emit(const core::UpdateResult& r) {
    ScanOutcome& o = outcome_;
    o.facts = io::ScanPrepFacts{};
    if (queued_count_ > 0) {
        o.facts = queued_[queued_head_];
        queued_head_ = (queued_head_ + 1) % queued_.size();
        --queued_count_;
    }
    if (anchors(r.status)) last_correction_s_ = r.stamp_s;
    if (r.status == core::ScanStatus::kCorrected) {
        counters_->corrected.fetch_add(1, std::memory_order_relaxed);
    }
    bump(counters_->scan_status, r.status);
    o.scan_index = counters_->scans_processed.fetch_add(1, std::memory_order_relaxed) + 1;
    o.result = r;
    last_output_stamp_s_ = r.stamp_s;
    sink_->on_result(estimator_, o);
}

void Driver::maybe_heartbeat() {
    // Between scans (a sensor outage) health still goes out, in sensor time, so the growing
    // correction gap is visible while it grows.
    const double period_s = options_.health_period_s;
    if (!(period_s > 0.0) || !std::isfinite(last_output_stamp_s_) ||
        newest_stamp_s_ - last_output_stamp_s_ < period_s) {
        return;
    }
    HeartbeatOutcome beat;
    beat.stamp_s = newest_stamp_s_;
    beat.health = estimator_.health();
    // The monitor measures the gap to the newest IMU sample; without IMU the scans still tell
    // how long the estimator has gone uncorrected.
    const double gap =
        std::isfinite(last_correction_s_) ? newest_stamp_s_ - last_correction_s_ : 0.0;
    beat.health.current_gap_s = std::max(gap, beat.health.current_gap_s);
    if (beat.health.current_gap_s > estimator_.health_config().warn_gap_s) {
        beat.health.bits |= core::kHealthCorrectionGap;
        beat.health.level = core::level_of(beat.health.bits);
    }
    beat.scans_processed = counters_->scans_processed.load(std::memory_order_relaxed);
    counters_->heartbeats.fetch_add(1, std::memory_order_relaxed);
    last_output_stamp_s_ = newest_stamp_s_;
    sink_->on_heartbeat(estimator_, beat);
}

}  // namespace plumb::service
