// A parallel-for the caller may lend the core (issue 19). The core owns no threads: it splits
// its per-point work into a FIXED number of chunks (kMatchChunks), independent of how many
// threads run them, and each chunk writes only its own outputs. So a result never depends on
// which thread ran which chunk, nor on how many there were: one thread or N give the same bits.
// service/'s WorkerPool implements it with persistent threads; without an executor the core
// runs the chunks itself, in order.
#pragma once

namespace plumb::core {

// Chunks per pass (PointToPlane::search, Estimator::deskew). Fixed, so results never depend on
// the thread count; 16 leaves room for up to 16 threads and makes a late chunk of a descheduled
// thread cost at most a sixteenth of the pass.
inline constexpr int kMatchChunks = 16;

class ChunkExecutor {
  public:
    using ChunkFn = void (*)(void* context, int chunk) noexcept;

    virtual ~ChunkExecutor() = default;

    // Calls fn(context, c) exactly once for every c in [0, num_chunks), on any of its threads
    // (the caller's included), in any order and possibly concurrently, and returns when every
    // call has returned. Must neither allocate nor throw.
    virtual void run(int num_chunks, ChunkFn fn, void* context) noexcept = 0;
    // Threads that may run chunks at once, the caller's included (>= 1).
    virtual int threads() const noexcept = 0;

  protected:
    ChunkExecutor() = default;
    ChunkExecutor(const ChunkExecutor&) = default;
    ChunkExecutor& operator=(const ChunkExecutor&) = default;
};

// Runs the chunks through `executor`, or in order on this thread when it is null.
inline void run_chunks(ChunkExecutor* executor, int num_chunks, ChunkExecutor::ChunkFn fn,
                       void* context) noexcept {
    if (executor != nullptr && executor->threads() > 1) {
        executor->run(num_chunks, fn, context);
        return;
    }
    for (int c = 0; c < num_chunks; ++c) fn(context, c);
}

}  // namespace plumb::core
