#include "plumb/service/doorbell.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cmath>
#include <ctime>

namespace plumb::service {

namespace {

// std::atomic<uint32_t> is a plain 32-bit word on Linux, which is what the futex call needs.
static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));

std::uint32_t* word(std::atomic<std::uint32_t>* a) { return reinterpret_cast<std::uint32_t*>(a); }

}  // namespace

void Doorbell::ring() noexcept {
    seq_.fetch_add(1, std::memory_order_seq_cst);
    // seq_cst on both sides: either this load sees the sleeper, or the sleeper's futex sees the
    // new counter value and does not sleep.
    if (sleepers_.load(std::memory_order_seq_cst) != 0) {
        syscall(SYS_futex, word(&seq_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
    }
}

void Doorbell::wait(std::uint32_t seen, double timeout_s) noexcept {
    if (!(timeout_s > 0.0)) return;
    timespec ts{};
    const double whole = std::floor(timeout_s);
    ts.tv_sec = static_cast<time_t>(whole);
    ts.tv_nsec = static_cast<long>((timeout_s - whole) * 1e9);
    sleepers_.fetch_add(1, std::memory_order_seq_cst);
    if (seq_.load(std::memory_order_seq_cst) == seen) {
        // Relative timeout; EAGAIN when the counter moved on, EINTR on a signal: both return.
        syscall(SYS_futex, word(&seq_), FUTEX_WAIT_PRIVATE, seen, &ts, nullptr, 0);
    }
    sleepers_.fetch_sub(1, std::memory_order_seq_cst);
}

}  // namespace plumb::service
