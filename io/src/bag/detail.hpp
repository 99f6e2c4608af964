// Internal to plumb_io_bag: what the bag files share beyond the ROS types. librosbag-storage
// reports every problem by throwing; these turn its exceptions and times into message text.
#pragma once

#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

namespace plumb::io::bag_detail {

inline std::string to_string_time(std::int64_t ns) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), "%.9f", static_cast<double>(ns) * 1e-9);
    return buf;
}

inline std::string describe_exception(const std::exception& e) {
    const std::string what = e.what();
    return what.empty() ? std::string("unknown rosbag error") : what;
}

// Walks the record framing of a ROS1 bag v2.0 file before librosbag reads it (structure.cpp).
// Empty when the file is sound (or not a v2.0 bag, which librosbag judges itself); otherwise
// what is wrong and where.
std::string check_bag_structure(const std::string& path);

}  // namespace plumb::io::bag_detail
