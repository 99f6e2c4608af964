// The executor the driver lends the filter's matching (core/parallel.hpp, issue 19): threads - 1
// persistent worker threads plus the calling thread take chunks from a shared counter until none
// is left. Which thread runs which chunk varies from run to run; the core's results do not,
// because every chunk writes only its own outputs and any sum over chunks is done by the core
// afterwards, in chunk order.
//
// Workers sleep on a condition variable between runs (no busy polling: on a 2-core machine the
// replay's reader thread wants the other core); the caller yields, then sleeps (worker_pool.cpp)
// only while the last chunks it could not take itself finish. run() neither allocates nor throws.
//
// Thread contract: one thread calls run() at a time (the estimator thread).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "plumb/core/parallel.hpp"

namespace plumb::service {

class WorkerPool final : public core::ChunkExecutor {
  public:
    // `threads` counts the caller: 1 starts no worker (run() then runs every chunk itself).
    // Throws std::invalid_argument for threads < 1 and std::system_error when a thread cannot
    // be started.
    explicit WorkerPool(int threads);
    ~WorkerPool() override;
    WorkerPool(const WorkerPool&) = delete;
    WorkerPool& operator=(const WorkerPool&) = delete;

    void run(int num_chunks, ChunkFn fn, void* context) noexcept override;
    int threads() const noexcept override { return static_cast<int>(workers_.size()) + 1; }

  private:
    void worker_loop() noexcept;
    // Takes chunks of the current run until none is left.
    void take_chunks(int num_chunks, ChunkFn fn, void* context) noexcept;

    std::mutex mutex_;
    std::condition_variable wake_;
    // The current run, written under mutex_ before generation_ moves on.
    std::uint64_t generation_ = 0;
    ChunkFn fn_ = nullptr;
    void* context_ = nullptr;
    int num_chunks_ = 0;
    bool stop_ = false;
    std::atomic<int> next_chunk_{0};
    std::atomic<int> done_chunks_{0};
    std::atomic<int> workers_in_run_{0};  // workers between joining a run and leaving it
    std::vector<std::thread> workers_;
};

}  // namespace plumb::service
