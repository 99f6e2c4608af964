#include "plumb/io/prefetch_source.hpp"

#include <algorithm>
#include <utility>

namespace plumb::io {

PrefetchSource::PrefetchSource(std::unique_ptr<Source> inner, std::size_t depth,
                               std::size_t max_scan_points)
    : inner_(std::move(inner)),
      description_(inner_ ? inner_->describe() : std::string("(no source)")),
      slots_(std::max<std::size_t>(depth, 2)) {
    for (SourceEvent& s : slots_) s.scan.points.reserve(max_scan_points);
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
    // The worker fills into its own event and swaps it into a free slot: the vectors change
    // hands, their capacity is kept, and nothing is allocated per event once warmed up.
    SourceEvent local;
    local.scan.points.reserve(slots_.front().scan.points.capacity());
    for (;;) {
        const bool got = inner_->next(&local);
        std::unique_lock<std::mutex> lock(mutex_);
        if (!got) {
            done_ = true;
            lock.unlock();
            filled_.notify_all();
            return;
        }
        emptied_.wait(lock, [this] { return stop_ || count_ < slots_.size(); });
        if (stop_) return;
        std::swap(slots_[(head_ + count_) % slots_.size()], local);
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
