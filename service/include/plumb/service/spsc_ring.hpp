// A fixed-capacity single-producer single-consumer lock-free ring (after rigtorp's SPSCQueue and
// iceoryx): every slot is constructed once, at construction, and a push or pop copies into or
// out of an existing slot, so nothing is allocated afterwards. A slot that owns storage (a scan
// buffer) is reserved once by the constructor's `init`, and a copy-assignment into it reuses
// that capacity.
//
// Thread contract: exactly one producer thread calls try_push / try_push_with, exactly one
// consumer thread calls front / pop / try_pop / try_pop_with; size() and empty() may be called
// from anywhere and are a snapshot. The two indices live on separate cache lines, each side
// keeps a cached copy of the other's index so that a push or pop touches the shared line only
// when the cached value says the ring looks full (or empty).
#pragma once

#include <atomic>
#include <cstddef>
#include <new>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

namespace plumb::service {

inline constexpr std::size_t kCacheLine = 64;

template <class T>
class SpscRing {
    static_assert(std::is_copy_assignable_v<T>, "slots are filled by copy-assignment");
    static_assert(std::atomic<std::size_t>::is_always_lock_free, "indices must be lock-free");

  public:
    // `capacity` is a power of two >= 2; every slot is value-initialised and then passed to
    // `init(T&)` (e.g. to reserve a buffer). Throws std::invalid_argument otherwise: this runs
    // at start-up, never on a hot path.
    template <class Init>
    SpscRing(std::size_t capacity, Init&& init) : mask_(capacity - 1), slots_(capacity) {
        if (capacity < 2 || (capacity & (capacity - 1)) != 0) {
            throw std::invalid_argument("SpscRing capacity must be a power of two >= 2");
        }
        for (T& slot : slots_) init(slot);
    }
    explicit SpscRing(std::size_t capacity) : SpscRing(capacity, [](T&) {}) {}

    SpscRing(const SpscRing&) = delete;
    SpscRing& operator=(const SpscRing&) = delete;

    std::size_t capacity() const noexcept { return mask_ + 1; }

    // Producer: copies `value` into the next slot; false (nothing written) when full.
    bool try_push(const T& value) noexcept(std::is_nothrow_copy_assignable_v<T>) {
        return try_push_with([&value](T& slot) {
            slot = value;
            return true;
        });
    }

    // Producer: `fill(T& slot) -> bool` writes the next slot in place (no intermediate copy);
    // returning false abandons the slot. False when the ring is full or `fill` declined.
    template <class Fill>
    bool try_push_with(Fill&& fill) {
        const std::size_t tail = tail_.load(std::memory_order_relaxed);
        if (tail - head_cache_ > mask_) {
            head_cache_ = head_.load(std::memory_order_acquire);
            if (tail - head_cache_ > mask_) return false;
        }
        if (!fill(slots_[tail & mask_])) return false;
        // Release: the slot's contents are visible before the consumer sees the new tail.
        tail_.store(tail + 1, std::memory_order_release);
        return true;
    }

    // Consumer: the oldest element, or nullptr when empty. Valid until pop().
    T* front() noexcept {
        const std::size_t head = head_.load(std::memory_order_relaxed);
        if (head == tail_cache_) {
            tail_cache_ = tail_.load(std::memory_order_acquire);
            if (head == tail_cache_) return nullptr;
        }
        return &slots_[head & mask_];
    }

    // Consumer: releases the slot front() returned. Must follow a non-null front().
    void pop() noexcept {
        const std::size_t head = head_.load(std::memory_order_relaxed);
        // Release: the consumer's reads of the slot happen before the producer may reuse it.
        head_.store(head + 1, std::memory_order_release);
    }

    // Consumer: copies the oldest element into `*out` and releases its slot; false when empty.
    bool try_pop(T* out) noexcept(std::is_nothrow_copy_assignable_v<T>) {
        T* slot = front();
        if (slot == nullptr) return false;
        *out = *slot;
        pop();
        return true;
    }

    // Snapshot of the number of queued elements (exact only on a quiescent ring).
    std::size_t size() const noexcept {
        const std::size_t head = head_.load(std::memory_order_acquire);
        const std::size_t tail = tail_.load(std::memory_order_acquire);
        return tail - head;
    }
    bool empty() const noexcept { return size() == 0; }

  private:
    // Monotonic indices (wrap at 2^64, far beyond any run); slot = index & mask_.
    alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // consumer writes
    std::size_t tail_cache_ = 0;                            // consumer's copy of tail_
    alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // producer writes
    std::size_t head_cache_ = 0;                            // producer's copy of head_
    alignas(kCacheLine) const std::size_t mask_;
    std::vector<T> slots_;
};

}  // namespace plumb::service
