#include "plumb/service/timing_sink.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "plumb/io/steady_clock.hpp"

namespace plumb::service {

io::Expected<std::unique_ptr<TimingSink>> TimingSink::open(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) return io::Error{"cannot write " + path + ": " + std::strerror(errno)};
    std::fprintf(
        f,
        "scan_index,stamp_ns,status,core_ms,pre_ms,points_raw,arrival_ns,decoded_ns,queued_ns,"
        "popped_ns,trigger_arrival_ns,trigger_ns,done_ns,publish_ns,sent_ns\n");
    return std::unique_ptr<TimingSink>(new TimingSink(f));
}

void TimingSink::publish(const OutputRecord& r, const PublishInfo& info) {
    if (r.heartbeat) return;
    const std::int64_t sent = io::steady_now_ns();
    std::fprintf(
        file_, "%llu,%lld,%s,%.4f,%.4f,%zu,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld\n",
        static_cast<unsigned long long>(r.scan_index),
        static_cast<long long>(std::llround(r.stamp_s * 1e9)), core::to_string(r.result.status),
        r.core_ms, r.pre_ms, r.points_raw, static_cast<long long>(r.scan_arrival_ns),
        static_cast<long long>(r.scan_decoded_ns), static_cast<long long>(r.scan_queued_ns),
        static_cast<long long>(r.scan_popped_ns), static_cast<long long>(r.trigger_arrival_ns),
        static_cast<long long>(r.trigger_ns), static_cast<long long>(r.done_ns),
        static_cast<long long>(info.publish_ns), static_cast<long long>(sent));
}

}  // namespace plumb::service
