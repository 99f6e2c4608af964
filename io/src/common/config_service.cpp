// Rows and cross checks of the config's `service` section (the struct is ServiceConfig in
// plumb/io/service_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp.
#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "config_schema.hpp"

namespace plumb::io {

Expected<std::vector<int>> parse_cpu_list(const std::string& text) {
    constexpr long kMaxCpu = 1023;
    std::vector<int> cpus;
    std::size_t i = 0;
    auto read_number = [&](long* out) {
        const std::size_t start = i;
        while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])) != 0) ++i;
        if (i == start || i - start > 4) return false;
        *out = std::strtol(text.substr(start, i - start).c_str(), nullptr, 10);
        return *out <= kMaxCpu;
    };
    while (i < text.size()) {
        long lo = 0;
        if (!read_number(&lo)) {
            return Error{"expected a CPU list like \"2,3\" or \"0-3\" (CPUs 0..1023), got \"" +
                         text + "\""};
        }
        long hi = lo;
        if (i < text.size() && text[i] == '-') {
            ++i;
            if (!read_number(&hi) || hi < lo) {
                return Error{"expected a CPU range lo-hi with lo <= hi, got \"" + text + "\""};
            }
        }
        for (long c = lo; c <= hi; ++c) cpus.push_back(static_cast<int>(c));
        if (i < text.size()) {
            if (text[i] != ',' || i + 1 == text.size()) {
                return Error{"expected ',' between CPUs in \"" + text + "\""};
            }
            ++i;
        }
    }
    std::sort(cpus.begin(), cpus.end());
    cpus.erase(std::unique(cpus.begin(), cpus.end()), cpus.end());
    return cpus;
}

namespace config_detail {

void append_service_rows(std::vector<KeySpec>* rows) {
    const std::initializer_list<KeySpec> service = {
        {"service.imu_ring_capacity", Kind::kSize, closed(2, 1 << 20),
         PLUMB_FIELD(service.imu_ring_capacity), Role::kCanonical,
         "IMU samples queued for the estimator (power of two)"},
        {"service.scan_ring_capacity", Kind::kSize, closed(2, 64),
         PLUMB_FIELD(service.scan_ring_capacity), Role::kCanonical,
         "preprocessed scans queued for the estimator (power of two)"},
        {"service.output_ring_capacity", Kind::kSize, closed(2, 4096),
         PLUMB_FIELD(service.output_ring_capacity), Role::kCanonical,
         "results queued for the publisher (power of two)"},
        {"service.log_ring_capacity", Kind::kSize, closed(2, 65536),
         PLUMB_FIELD(service.log_ring_capacity), Role::kCanonical,
         "log records queued for the logger thread (power of two)"},
        {"service.max_scan_points", Kind::kSize, closed(0, 1e7),
         PLUMB_FIELD(service.max_scan_points), Role::kCanonical,
         "raw points per scan, larger clouds dropped; 0: estimator.max_scan_points"},
        {"service.sync_wait_s", Kind::kDouble, closed(0, 10), PLUMB_FIELD(service.sync_wait_s),
         Role::kCanonical, "s a scan waits for IMU to cover its end"},
        {"service.late_scan_s", Kind::kDouble, left_open(0, 60), PLUMB_FIELD(service.late_scan_s),
         Role::kCanonical, "s behind the processed IMU: the scan is late, dropped whole"},
        {"service.log_level", Kind::kChoice, kAnyValue, PLUMB_FIELD(service.log_level),
         Role::kCanonical, "spdlog level", "trace|debug|info|warn|error|off"},
        {"service.log_repeat_period_s", Kind::kDouble, closed(0, 3600),
         PLUMB_FIELD(service.log_repeat_period_s), Role::kCanonical,
         "s; repeats of one message within it are counted, not written"},
        {"service.status_period_s", Kind::kDouble, closed(0, 3600),
         PLUMB_FIELD(service.status_period_s), Role::kCanonical, "s between status lines, 0: off"},
        {"service.sched_fifo_priority", Kind::kInt, closed(0, 99),
         PLUMB_FIELD(service.sched_fifo_priority), Role::kCanonical,
         "SCHED_FIFO priority of the estimator thread, 0: normal scheduling"},
        {"service.cpu_affinity", Kind::kString, kAnyValue, PLUMB_FIELD(service.cpu_affinity),
         Role::kCanonical, "CPUs of the estimator thread (\"2,3\", \"0-3\"), empty: any"},
        {"service.watchdog", Kind::kBool, kAnyValue, PLUMB_FIELD(service.watchdog),
         Role::kCanonical, "kick systemd's watchdog while the estimator makes progress"},
        {"service.stall_timeout_s", Kind::kDouble, left_open(0, 600),
         PLUMB_FIELD(service.stall_timeout_s), Role::kCanonical,
         "s with input but no result: stalled, no watchdog kick"},
        {"service.trajectory_path", Kind::kString, kAnyValue, PLUMB_FIELD(service.trajectory_path),
         Role::kCanonical, "TUM file the daemon appends poses to, empty: none"},
        {"service.cloud_every_n", Kind::kInt, closed(0, 1000), PLUMB_FIELD(service.cloud_every_n),
         Role::kCanonical, "publish every n-th corrected scan as a world-frame cloud, 0: none"},
        {"service.health_period_s", Kind::kDouble, closed(0, 60),
         PLUMB_FIELD(service.health_period_s), Role::kCanonical,
         "s of sensor time without a result before Health goes out anyway, 0: off"},
        {"service.mlockall", Kind::kBool, kAnyValue, PLUMB_FIELD(service.mlockall),
         Role::kCanonical, "lock all pages in RAM before READY (needs LimitMEMLOCK)"},
        {"service.timing_path", Kind::kString, kAnyValue, PLUMB_FIELD(service.timing_path),
         Role::kCanonical, "CSV of per-pose stage times (latency breakdown), empty: none"},
    };
    rows->insert(rows->end(), service.begin(), service.end());
}

bool check_service(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    const ServiceConfig& s = c.service;
    const std::pair<const char*, std::size_t> rings[] = {
        {"service.imu_ring_capacity", s.imu_ring_capacity},
        {"service.scan_ring_capacity", s.scan_ring_capacity},
        {"service.output_ring_capacity", s.output_ring_capacity},
        {"service.log_ring_capacity", s.log_ring_capacity},
    };
    for (const auto& [key, n] : rings) {
        if ((n & (n - 1)) != 0) {
            return cc.fail({key}, "expected a power of two, got " + std::to_string(n), err);
        }
    }
    const auto cpus = parse_cpu_list(s.cpu_affinity);
    if (!cpus) return cc.fail({"service.cpu_affinity"}, cpus.error(), err);
    return true;
}

}  // namespace config_detail
}  // namespace plumb::io
