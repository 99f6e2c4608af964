// Counting global allocation functions for the tests that prove a hot path allocates nothing:
// every operator new of the process goes through here, so a window with no increment of
// `g_allocations` shows that the code inside it did not allocate.
//
// Include in exactly one translation unit of a test binary (each tests/<folder>/<unit>_test.cpp
// is its own binary): it defines the replaceable global operators.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace plumb::test_support {
inline std::atomic<std::size_t> g_allocations{0};
}  // namespace plumb::test_support

// GCC 12 pairs the inlined malloc of these definitions with the free of the deletes and warns
// of a mismatch that is not there (both sides are ours).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
    plumb::test_support::g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
    plumb::test_support::g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
