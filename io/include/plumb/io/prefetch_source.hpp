// A Source decorator that reads its inner source on a worker thread, a few events ahead, so
// that bag reading and message decoding overlap the estimator instead of queueing in front of
// it (replay as fast as the CPU allows, DESIGN.md §7). The order of events is the inner
// source's, so outputs stay bit-identical; only the wall time changes.
//
// Thread contract: next() from one consumer thread. diagnostics() is the inner source's and is
// meaningful once next() has returned false (the worker has finished by then); before that it
// is an empty set, never a racing read. describe() is fixed at construction.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/io/source.hpp"

namespace plumb::io {

class PrefetchSource final : public Source {
  public:
    // At most `depth` events are buffered (at least 2), of which at most `scans` are scans (at
    // least 1). The look-ahead is counted in scans because a scan period holds tens of IMU and
    // ground-truth events: an event count below one period (the 16 replay had) keeps the
    // worker from decoding the next scan while the estimator runs the current one. The scans
    // live in `scans` buffers of their own, each reserving `max_scan_points`; IMU and
    // ground-truth slots hold no point buffer.
    PrefetchSource(std::unique_ptr<Source> inner, std::size_t depth, std::size_t scans,
                   std::size_t max_scan_points);
    ~PrefetchSource() override;
    PrefetchSource(const PrefetchSource&) = delete;
    PrefetchSource& operator=(const PrefetchSource&) = delete;

    bool next(SourceEvent* event) override;
    const Diagnostics& diagnostics() const override;
    std::string describe() const override { return description_; }

  private:
    void run();

    std::unique_ptr<Source> inner_;
    std::string description_;
    std::vector<SourceEvent> slots_;  // a ring; a slot's own `scan` stays empty
    std::vector<int> slot_scan_;      // per slot: its scan's buffer in scans_, or -1
    std::vector<core::Scan> scans_;   // the queued scans' point buffers
    std::vector<int> free_scans_;     // buffers of scans_ not queued
    std::size_t max_scan_points_ = 0;
    std::size_t head_ = 0;   // next slot the consumer takes
    std::size_t count_ = 0;  // filled slots
    bool done_ = false;      // the inner source ended
    bool stop_ = false;      // the consumer is going away
    mutable std::mutex mutex_;
    std::condition_variable filled_;
    std::condition_variable emptied_;
    Diagnostics empty_;
    std::thread worker_;
};

}  // namespace plumb::io
