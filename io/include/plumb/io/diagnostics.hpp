// Counted, logged rejections of bad input. Every reader and decoder reports here instead of
// throwing; replay writes the counts in its manifest and the daemon publishes them in Health.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace plumb::io {

class Diagnostics {
  public:
    // Counts one rejection under `reason` (a short stable key such as "imu_time_not_increasing")
    // and keeps the first few messages per reason for the log and the manifest.
    void reject(const std::string& reason, const std::string& topic, double stamp_s,
                const std::string& detail);
    // Counts a non-fatal condition (e.g. NaN points removed from a scan).
    void count(const std::string& reason, std::uint64_t n = 1);

    std::uint64_t total() const;
    std::uint64_t count_of(const std::string& reason) const;
    const std::map<std::string, std::uint64_t>& counts() const { return counts_; }
    // "topic @ t=...s: detail" lines, at most kMaxMessagesPerReason per reason.
    const std::vector<std::string>& messages() const { return messages_; }
    void merge(const Diagnostics& other);

    static constexpr int kMaxMessagesPerReason = 5;

  private:
    std::map<std::string, std::uint64_t> counts_;
    std::map<std::string, int> kept_;
    std::vector<std::string> messages_;
};

}  // namespace plumb::io
