// Configuration of the daemon's pipeline (DESIGN.md §5): ring capacities, logging, scheduling,
// watchdog. Loaded from the config's `service` section.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::io {

struct ServiceConfig {
    // Ring capacities are powers of two (the ring masks its indices). The IMU ring holds the
    // samples of a stalled estimator: 4096 at 1 kHz is 4 s before a sample is refused.
    std::size_t imu_ring_capacity = 4096;
    std::size_t scan_ring_capacity = 4;     // preprocessed scans waiting for the estimator
    std::size_t output_ring_capacity = 64;  // results waiting for the publisher
    std::size_t log_ring_capacity = 256;    // log records waiting for the logger thread
    // Raw points a scan may carry (buffers are reserved once); 0: estimator.max_scan_points.
    // A larger cloud is dropped whole and counted.
    std::size_t max_scan_points = 0;
    // How long a scan waits for IMU to cover its end before it is handed in anyway, s.
    double sync_wait_s = 0.05;
    // A scan that ends this much before the newest IMU sample already processed is late and is
    // dropped whole, s.
    double late_scan_s = 0.5;
    std::string log_level = "info";    // trace|debug|info|warn|error|off
    double log_repeat_period_s = 5.0;  // identical messages within this window are counted
    double status_period_s = 1.0;      // status line (and STATUS=) period, 0: off
    int sched_fifo_priority = 0;       // SCHED_FIFO priority of the estimator thread, 0: off
    std::string cpu_affinity;          // CPUs of the estimator thread ("2", "2,3", "0-3"), "": any
    bool watchdog = true;              // kick systemd's watchdog while the loop makes progress
    // The estimator loop is stalled (no kick) when it has had input for this long but produced
    // nothing, s.
    double stall_timeout_s = 2.0;
    std::string trajectory_path;  // TUM file the daemon appends poses to, "": none
    // Publish every n-th corrected scan, deskewed and in the world frame, on dds.cloud_topic;
    // 0: no cloud.
    int cloud_every_n = 0;
    // Health also goes out when no scan result came for this long in sensor time (a LiDAR or
    // IMU outage), with the correction gap growing, s; 0: only with results.
    double health_period_s = 0.5;
    // mlockall(MCL_CURRENT | MCL_FUTURE) after the buffers are allocated, before READY=1, so
    // no page of the pipeline is ever swapped out or faulted in late; a refusal is a warning.
    bool mlockall = false;
    // CSV the daemon writes one line per published pose to: scan end stamp and the steady-clock
    // time of each pipeline stage (the latency breakdown, bench/scripts/latency.sh); "": none.
    std::string timing_path;
};

// Parses a CPU list such as "2", "2,3" or "0-3,6" into ascending, distinct CPU numbers
// (0..1023). "" gives an empty list (no affinity).
Expected<std::vector<int>> parse_cpu_list(const std::string& text);

}  // namespace plumb::io
