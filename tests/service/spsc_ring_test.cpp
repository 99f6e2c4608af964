// SpscRing: full / empty / wrap behaviour, slots reserved once and reused, and a two-thread
// stress test that checks every item arrives once and in order (run it under TSan too:
// -DPLUMB_SANITIZE=thread).
#include "plumb/service/spsc_ring.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "plumb/service/doorbell.hpp"

namespace plumb::service {
namespace {

TEST(SpscRing, RejectsCapacitiesThatAreNotPowersOfTwo) {
    EXPECT_THROW(SpscRing<int>(0), std::invalid_argument);
    EXPECT_THROW(SpscRing<int>(1), std::invalid_argument);
    EXPECT_THROW(SpscRing<int>(6), std::invalid_argument);
    EXPECT_NO_THROW(SpscRing<int>(8));
}

TEST(SpscRing, FullEmptyAndWrap) {
    SpscRing<int> ring(4);
    EXPECT_EQ(ring.capacity(), 4U);
    EXPECT_TRUE(ring.empty());
    int out = -1;
    EXPECT_FALSE(ring.try_pop(&out));
    EXPECT_EQ(out, -1);
    EXPECT_EQ(ring.front(), nullptr);
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i));
    EXPECT_EQ(ring.size(), 4U);
    EXPECT_FALSE(ring.try_push(99));  // full: refused, nothing overwritten
    // Wrap the indices many times around the 4 slots; FIFO order holds throughout.
    int next_in = 4;
    int next_out = 0;
    for (int round = 0; round < 1000; ++round) {
        ASSERT_TRUE(ring.try_pop(&out));
        EXPECT_EQ(out, next_out++);
        ASSERT_TRUE(ring.try_push(next_in++));
        EXPECT_FALSE(ring.try_push(-1));
    }
    while (ring.try_pop(&out)) EXPECT_EQ(out, next_out++);
    EXPECT_EQ(next_out, next_in);
    EXPECT_TRUE(ring.empty());
}

TEST(SpscRing, FrontPeeksWithoutConsuming) {
    SpscRing<int> ring(2);
    ASSERT_TRUE(ring.try_push(7));
    ASSERT_NE(ring.front(), nullptr);
    EXPECT_EQ(*ring.front(), 7);
    EXPECT_EQ(ring.size(), 1U);
    ring.pop();
    EXPECT_EQ(ring.front(), nullptr);
}

TEST(SpscRing, PushWithDeclinedFillWritesNothing) {
    SpscRing<int> ring(2);
    EXPECT_FALSE(ring.try_push_with([](int& slot) {
        slot = 5;
        return false;
    }));
    EXPECT_TRUE(ring.empty());
    EXPECT_TRUE(ring.try_push_with([](int& slot) {
        slot = 6;
        return true;
    }));
    int out = 0;
    ASSERT_TRUE(ring.try_pop(&out));
    EXPECT_EQ(out, 6);
}

// A slot owning storage is reserved once; pushes and pops copy into existing capacity.
TEST(SpscRing, ReservedSlotsAreReusedWithoutReallocation) {
    constexpr std::size_t kReserve = 1000;
    SpscRing<std::vector<float>> ring(4, [](std::vector<float>& v) { v.reserve(kReserve); });
    std::vector<float> in(kReserve, 1.5F);
    std::vector<float> out;
    out.reserve(kReserve);
    const float* out_data = out.data();
    std::array<const float*, 4> slot_data{};
    for (int round = 0; round < 3; ++round) {
        for (std::size_t k = 0; k < 4; ++k) {
            ASSERT_TRUE(ring.try_push_with([&](std::vector<float>& slot) {
                if (round == 0) slot_data[k] = slot.data();
                EXPECT_EQ(slot.data(), slot_data[k]);  // same buffer every time round
                slot = in;
                return true;
            }));
        }
        for (int k = 0; k < 4; ++k) {
            ASSERT_TRUE(ring.try_pop(&out));
            EXPECT_EQ(out.size(), kReserve);
            EXPECT_EQ(out.data(), out_data);
        }
    }
}

void pin_to_cpu(int cpu) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu % static_cast<int>(std::thread::hardware_concurrency()), &set);
    // Best effort: the test is valid unpinned too.
    static_cast<void>(pthread_setaffinity_np(pthread_self(), sizeof(set), &set));
}

struct Item {
    std::uint64_t seq = 0;
    std::uint64_t check = 0;  // a function of seq: a torn or stale slot shows up as a mismatch
};

// Two threads, millions of items through a small ring (constantly full and empty): every item
// arrives exactly once, in order, intact. Prints the throughput.
TEST(SpscRing, TwoThreadStressKeepsOrderAndCompleteness) {
#if defined(__SANITIZE_THREAD__)
    constexpr std::uint64_t kItems = 2'000'000;  // TSan is ~10x slower
#else
    constexpr std::uint64_t kItems = 20'000'000;
#endif
    SpscRing<Item> ring(256);
    std::uint64_t errors = 0;
    std::uint64_t received = 0;
    const auto t0 = std::chrono::steady_clock::now();
    std::thread consumer([&] {
        pin_to_cpu(1);
        Item it;
        std::uint64_t expect = 0;
        while (expect < kItems) {
            if (!ring.try_pop(&it)) {
                std::this_thread::yield();
                continue;
            }
            if (it.seq != expect || it.check != it.seq * 2654435761ULL + 1) ++errors;
            ++expect;
            ++received;
        }
    });
    pin_to_cpu(0);
    std::uint64_t full_seen = 0;
    for (std::uint64_t i = 0; i < kItems;) {
        if (ring.try_push(Item{i, i * 2654435761ULL + 1})) {
            ++i;
        } else {
            ++full_seen;
            std::this_thread::yield();
        }
    }
    consumer.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(errors, 0U);
    EXPECT_EQ(received, kItems);
    EXPECT_TRUE(ring.empty());
    std::printf(
        "SpscRing stress: %llu items in %.3f s = %.1f M items/s (producer saw full %llu "
        "times)\n",
        static_cast<unsigned long long>(kItems), s, static_cast<double>(kItems) / s / 1e6,
        static_cast<unsigned long long>(full_seen));
}

// The doorbell wakes a sleeping consumer for each push; none is lost between check and sleep.
TEST(Doorbell, WakesTheConsumerForEveryPush) {
    constexpr int kItems = 20000;
    SpscRing<int> ring(16);
    Doorbell bell;
    int received = 0;
    bool in_order = true;
    std::thread consumer([&] {
        int out = 0;
        while (received < kItems) {
            const std::uint32_t seen = bell.value();
            if (ring.try_pop(&out)) {
                in_order = in_order && out == received;
                ++received;
                continue;
            }
            bell.wait(seen, 5.0);  // a lost wake-up would stall here for 5 s
        }
    });
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kItems;) {
        if (ring.try_push(i)) {
            bell.ring();
            ++i;
        } else {
            std::this_thread::yield();
        }
    }
    consumer.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(received, kItems);
    EXPECT_TRUE(in_order);
    EXPECT_LT(s, 4.0);  // no 5 s timeout was needed
}

TEST(Doorbell, WaitTimesOutWithoutARing) {
    Doorbell bell;
    const auto t0 = std::chrono::steady_clock::now();
    bell.wait(bell.value(), 0.05);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(s, 0.045);
    EXPECT_LT(s, 1.0);
    // A counter that already moved on returns at once.
    const std::uint32_t seen = bell.value();
    bell.ring();
    const auto t1 = std::chrono::steady_clock::now();
    bell.wait(seen, 5.0);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 1.0);
}

}  // namespace
}  // namespace plumb::service
