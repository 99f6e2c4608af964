#include "plumb/service/ring_source.hpp"

#include <algorithm>
#include <chrono>
#include <limits>

#include "plumb/io/steady_clock.hpp"

namespace plumb::service {

namespace {

using io::steady_now_ns;

}  // namespace

RingSource::RingSource(SpscRing<ImuRecord>* imu, SpscRing<ScanRecord>* scan, Doorbell* bell,
                       PipelineCounters* counters, const RingSourceOptions& options)
    : imu_(imu),
      scan_(scan),
      bell_(bell),
      counters_(counters),
      options_(options),
      last_imu_stamp_s_(-std::numeric_limits<double>::infinity()) {}

void RingSource::close() noexcept {
    closed_.store(true, std::memory_order_release);
    bell_->ring();
}

void RingSource::request_stop() noexcept {
    stop_.store(true, std::memory_order_release);
    bell_->ring();
}

bool RingSource::next(io::SourceEvent* event) {
    for (;;) {
        heartbeat_.fetch_add(1, std::memory_order_relaxed);
        if (stop_.load(std::memory_order_acquire)) return false;
        // Read the doorbell and the closed flag before looking at the rings: a push or a
        // close after this point rings the bell and cuts the wait short.
        const std::uint32_t seen = bell_->value();
        const bool closed = closed_.load(std::memory_order_acquire);
        ImuRecord* imu = imu_->front();
        ScanRecord* scan = scan_->front();
        if (imu != nullptr && (scan == nullptr || imu->imu.stamp_s <= scan->scan.end_stamp_s())) {
            event->kind = io::EventKind::kImu;
            event->imu = imu->imu;
            event->imu_orientation_valid = false;
            event->arrival_ns = imu->arrival_ns;
            last_imu_stamp_s_ = imu->imu.stamp_s;
            imu_->pop();
            scan_waiting_since_ns_ = -1;
            return true;
        }
        if (scan != nullptr) {
            const double end_s = scan->scan.end_stamp_s();
            if (last_imu_stamp_s_ - end_s > options_.late_scan_s) {
                counters_->scan_late.fetch_add(1, std::memory_order_relaxed);
                scan_->pop();
                scan_waiting_since_ns_ = -1;
                continue;
            }
            // Covered: the next IMU sample (if any) is after the scan end, so none may still
            // come before it.
            const bool covered =
                !options_.imu_expected || imu != nullptr || last_imu_stamp_s_ >= end_s;
            const std::int64_t now = steady_now_ns();
            if (scan_waiting_since_ns_ < 0) scan_waiting_since_ns_ = now;
            const double waited_s = 1e-9 * static_cast<double>(now - scan_waiting_since_ns_);
            if (covered || closed || waited_s >= options_.sync_wait_s) {
                event->kind = io::EventKind::kScan;
                event->scan = scan->scan;         // into the reserved buffer: no allocation
                event->scan_preprocessed = true;  // the reader thread preprocessed it
                event->scan_prep = scan->facts;
                event->scan_prep.popped_ns = now;
                event->arrival_ns = scan->facts.arrival_ns;
                scan_->pop();
                scan_waiting_since_ns_ = -1;
                return true;
            }
            bell_->wait(seen, std::min(options_.idle_wake_s, options_.sync_wait_s - waited_s));
            continue;
        }
        if (closed) {
            // The producers may have pushed between our ring checks and their close(): the
            // rings were read after `closed`, so an empty look here is final.
            return false;
        }
        bell_->wait(seen, options_.idle_wake_s);
    }
}

}  // namespace plumb::service
