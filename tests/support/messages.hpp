// Small builders of plumb::io messages for the io tests.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/io/messages.hpp"

namespace plumb::test {

inline io::Header header_at(std::int64_t stamp_ns, const std::string& frame = "sensor",
                            std::uint32_t seq = 0) {
    io::Header h;
    h.stamp_ns = stamp_ns;
    h.frame_id = frame;
    h.seq = seq;
    return h;
}

}  // namespace plumb::test
