#include "plumb/io/diagnostics.hpp"

#include <cstdio>

namespace plumb::io {

void Diagnostics::reject(const std::string& reason, const std::string& topic, double stamp_s,
                         const std::string& detail) {
    ++counts_[reason];
    int& kept = kept_[reason];
    if (kept < kMaxMessagesPerReason) {
        ++kept;
        char stamp[32];
        std::snprintf(stamp, sizeof(stamp), "%.6f", stamp_s);
        messages_.push_back(reason + ": " + topic + " @ t=" + stamp + " s: " + detail);
    }
}

void Diagnostics::count(const std::string& reason, std::uint64_t n) { counts_[reason] += n; }

std::uint64_t Diagnostics::total() const {
    std::uint64_t sum = 0;
    for (const auto& [reason, n] : counts_) sum += n;
    return sum;
}

std::uint64_t Diagnostics::count_of(const std::string& reason) const {
    const auto it = counts_.find(reason);
    return it == counts_.end() ? 0 : it->second;
}

void Diagnostics::merge(const Diagnostics& other) {
    for (const auto& [reason, n] : other.counts_) counts_[reason] += n;
    for (const auto& m : other.messages_) messages_.push_back(m);
}

}  // namespace plumb::io
