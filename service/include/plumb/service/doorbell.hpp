// Wakes a consumer that sleeps on empty rings without a lock on the producer side: a counter the
// producers bump after each push and a futex the consumer sleeps on. The consumer reads the
// counter, checks its rings and sleeps only while the counter still has the value it read, so
// a push between the check and the sleep is never missed. No busy polling.
//
// Thread contract: any number of producers call ring(); one consumer calls value() / wait().
#pragma once

#include <atomic>
#include <cstdint>

namespace plumb::service {

class Doorbell {
  public:
    // Producer side, after the push is published: bumps the counter, wakes a sleeper if any.
    void ring() noexcept;
    // Consumer side: the value to pass to wait() after checking the rings.
    std::uint32_t value() const noexcept { return seq_.load(std::memory_order_seq_cst); }
    // Sleeps until ring() was called after `seen` was read, or `timeout_s` passed (spurious
    // wake-ups are possible; callers re-check their condition). Returns immediately when the
    // counter already moved on.
    void wait(std::uint32_t seen, double timeout_s) noexcept;

  private:
    std::atomic<std::uint32_t> seq_{0};
    std::atomic<std::uint32_t> sleepers_{0};
};

}  // namespace plumb::service
