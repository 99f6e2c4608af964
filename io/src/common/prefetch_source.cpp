#include "plumb/io/prefetch_source.hpp"

#include <algorithm>
#include <utility>

namespace plumb::io {

PrefetchSource::PrefetchSource(std::unique_ptr<Source> inner, std::size_t depth, std::size_t scans,
                               std::size_t max_scan_points)
    : inner_(std::move(inner)),
      description_(inner_ ? inner_->describe() : std::string("(no source)")),
      slots_(std::max<std::size_t>(depth, 2)),
      slot_scan_(slots_.size(), -1),
      scans_(std::max<std::size_t>(scans, 1)),
      max_scan_points_(max_scan_points) {
    for (std::size_t k = 0; k < scans_.size(); ++k) {
        scans_[k].points.reserve(max_scan_points);
        free_scans_.push_back(static_cast<int>(k));
    }
    if (inner_) worker_ = std::thread([this] { run(); });
}

PrefetchSource::~PrefetchSource() {
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    emptied_.notify_all();
    if (worker_.joinable()) worker_.join();
}

void PrefetchSource::run() {
    // The worker fills its own event. Handing it over swaps the event into a free slot and its
    // point buffer back out; a scan's points then swap with a free buffer of scans_. Buffers
    // change hands, their capacity is kept, and nothing is allocated per event once warmed up:
    // the point buffers in play are scans_, this one and the consumer's.
    SourceEvent local;
    local.scan.points.reserve(max_scan_points_);
    for (;;) {
        const bool got = inner_->next(&local);
        std::unique_lock<std::mutex> lock(mutex_);
        if (!got) {
            done_ = true;
            lock.unlock();
            filled_.notify_all();
            return;
        }
        const bool scan = local.kind == EventKind::kScan;
        emptied_.wait(lock, [&] {
            return stop_ || (count_ < slots_.size() && (!scan || !free_scans_.empty()));
        });
        if (stop_) return;
        const std::size_t at = (head_ + count_) % slots_.size();
        std::swap(slots_[at], local);
        std::swap(slots_[at].scan, local.scan);  // the slot's empty buffer stays there
        slot_scan_[at] = -1;
        if (scan) {
            const int k = free_scans_.back();
            free_scans_.pop_back();
            std::swap(scans_[static_cast<std::size_t>(k)], local.scan);
            slot_scan_[at] = k;
        }
        ++count_;
        lock.unlock();
        filled_.notify_one();
    }
}

bool PrefetchSource::next(SourceEvent* event) {
    if (!inner_) return false;
    std::unique_lock<std::mutex> lock(mutex_);
    filled_.wait(lock, [this] { return count_ > 0 || done_; });
    if (count_ == 0) return false;  // done and drained
    std::swap(slots_[head_], *event);
    std::swap(slots_[head_].scan, event->scan);  // the consumer keeps its buffer ...
    if (const int k = slot_scan_[head_]; k >= 0) {
        // ... or, for a scan, trades it for the queued points.
        std::swap(scans_[static_cast<std::size_t>(k)], event->scan);
        free_scans_.push_back(k);
        slot_scan_[head_] = -1;
    }
    head_ = (head_ + 1) % slots_.size();
    --count_;
    lock.unlock();
    emptied_.notify_one();
    return true;
}

const Diagnostics& PrefetchSource::diagnostics() const {
    if (!inner_) return empty_;
    // done_ is written under the mutex by the worker before it exits; next() returned false
    // only after seeing it, so the inner diagnostics are final and no longer written.
    const std::lock_guard<std::mutex> lock(mutex_);
    return done_ ? inner_->diagnostics() : empty_;
}

}  // namespace plumb::io
