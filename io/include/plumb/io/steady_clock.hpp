// The one steady-clock reading in nanoseconds that the readers, rings, daemon and tools stamp
// their stage times with (comparable across threads of one process).
#pragma once

#include <chrono>
#include <cstdint>

namespace plumb::io {

inline std::int64_t steady_now_ns() noexcept {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

}  // namespace plumb::io
