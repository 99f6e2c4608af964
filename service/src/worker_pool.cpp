#include "plumb/service/worker_pool.hpp"

#include <chrono>
#include <stdexcept>

namespace plumb::service {
namespace {

// The workers run at normal priority on any CPU. With a SCHED_FIFO, CPU-pinned estimator thread
// (service.sched_fifo_priority, service.cpu_affinity) keep estimator.threads at 1 unless another
// CPU is free for them: a worker preempted mid-chunk makes the estimator wait for it.
constexpr int kYieldsBeforeSleep = 2000;

}  // namespace

WorkerPool::WorkerPool(int threads) {
    if (threads < 1) throw std::invalid_argument("WorkerPool: threads must be >= 1");
    workers_.reserve(static_cast<std::size_t>(threads - 1));
    try {
        for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { worker_loop(); });
    } catch (...) {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            stop_ = true;
        }
        wake_.notify_all();
        for (std::thread& t : workers_) t.join();
        throw;
    }
}

WorkerPool::~WorkerPool() {
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
}

void WorkerPool::take_chunks(int num_chunks, ChunkFn fn, void* context) noexcept {
    for (;;) {
        const int c = next_chunk_.fetch_add(1, std::memory_order_relaxed);
        if (c >= num_chunks) return;
        fn(context, c);
        // Release: the chunk's writes happen before the caller sees it counted.
        done_chunks_.fetch_add(1, std::memory_order_release);
    }
}

void WorkerPool::run(int num_chunks, ChunkFn fn, void* context) noexcept {
    if (num_chunks <= 0) return;
    if (workers_.empty() || num_chunks == 1) {
        for (int c = 0; c < num_chunks; ++c) fn(context, c);
        return;
    }
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        // A worker that joined the previous run after its last chunk was taken is still about
        // to find the counter exhausted and leave; the counters are reset only once it has.
        while (workers_in_run_.load(std::memory_order_acquire) != 0) std::this_thread::yield();
        fn_ = fn;
        context_ = context;
        num_chunks_ = num_chunks;
        next_chunk_.store(0, std::memory_order_relaxed);
        done_chunks_.store(0, std::memory_order_relaxed);
        ++generation_;
    }
    wake_.notify_all();
    take_chunks(num_chunks, fn, context);
    // Only chunks a worker is running are left: wait for them. Usually short, so yield first;
    // then sleep, because a caller under SCHED_FIFO that only yielded would never let a
    // normal-priority worker preempted on the caller's CPU finish its chunk.
    for (int spins = 0; done_chunks_.load(std::memory_order_acquire) != num_chunks; ++spins) {
        if (spins < kYieldsBeforeSleep) {
            std::this_thread::yield();
        } else {
            std::this_thread::sleep_for(std::chrono::microseconds(20));
        }
    }
}

void WorkerPool::worker_loop() noexcept {
    std::uint64_t seen = 0;
    for (;;) {
        ChunkFn fn = nullptr;
        void* context = nullptr;
        int num_chunks = 0;
        {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
            if (stop_) return;
            seen = generation_;
            fn = fn_;
            context = context_;
            num_chunks = num_chunks_;
            workers_in_run_.fetch_add(1, std::memory_order_relaxed);
        }
        take_chunks(num_chunks, fn, context);
        workers_in_run_.fetch_sub(1, std::memory_order_release);
    }
}

}  // namespace plumb::service
