// The `service` section: defaults, every key applied, range/type/choice errors with file:line,
// the power-of-two and CPU-list rules, and the dump round trip.
#include <gtest/gtest.h>

#include <string>

#include "common/config_expect.hpp"
#include "plumb/io/config.hpp"
#include "support/io_config_errors.hpp"

namespace plumb::io {
namespace {

const test::ConfigErrorCheck expect_error("svc.yaml");

TEST(ConfigService, DefaultsWhenTheSectionIsAbsent) {
    const auto c = parse_config("common:\n  lid_topic: /points\n", "svc.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    const ServiceConfig& s = c->service;
    EXPECT_EQ(s.imu_ring_capacity, 4096U);
    EXPECT_EQ(s.scan_ring_capacity, 4U);
    EXPECT_EQ(s.output_ring_capacity, 64U);
    EXPECT_EQ(s.log_level, "info");
    EXPECT_EQ(s.sched_fifo_priority, 0);
    EXPECT_TRUE(s.watchdog);
    EXPECT_TRUE(s.trajectory_path.empty());
    EXPECT_EQ(s.cloud_every_n, 0);
    EXPECT_DOUBLE_EQ(s.health_period_s, 0.5);
    EXPECT_FALSE(s.mlockall);
    EXPECT_TRUE(s.timing_path.empty());
}

TEST(ConfigService, EveryKeyIsApplied) {
    const std::string yaml =
        "service:\n"
        "  imu_ring_capacity: 1024\n"
        "  scan_ring_capacity: 8\n"
        "  output_ring_capacity: 16\n"
        "  log_ring_capacity: 32\n"
        "  max_scan_points: 70000\n"
        "  sync_wait_s: 0.02\n"
        "  late_scan_s: 0.25\n"
        "  log_level: debug\n"
        "  log_repeat_period_s: 2\n"
        "  status_period_s: 0.5\n"
        "  sched_fifo_priority: 40\n"
        "  cpu_affinity: \"2,3\"\n"
        "  watchdog: false\n"
        "  stall_timeout_s: 3\n"
        "  trajectory_path: /tmp/t.tum\n"
        "  cloud_every_n: 5\n"
        "  health_period_s: 2.5\n"
        "  mlockall: true\n"
        "  timing_path: /tmp/timing.csv\n";
    const auto c = parse_config(yaml, "svc.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    const ServiceConfig& s = c->service;
    EXPECT_EQ(s.imu_ring_capacity, 1024U);
    EXPECT_EQ(s.scan_ring_capacity, 8U);
    EXPECT_EQ(s.output_ring_capacity, 16U);
    EXPECT_EQ(s.log_ring_capacity, 32U);
    EXPECT_EQ(s.max_scan_points, 70000U);
    EXPECT_DOUBLE_EQ(s.sync_wait_s, 0.02);
    EXPECT_DOUBLE_EQ(s.late_scan_s, 0.25);
    EXPECT_EQ(s.log_level, "debug");
    EXPECT_DOUBLE_EQ(s.log_repeat_period_s, 2.0);
    EXPECT_DOUBLE_EQ(s.status_period_s, 0.5);
    EXPECT_EQ(s.sched_fifo_priority, 40);
    EXPECT_EQ(s.cpu_affinity, "2,3");
    EXPECT_FALSE(s.watchdog);
    EXPECT_DOUBLE_EQ(s.stall_timeout_s, 3.0);
    EXPECT_EQ(s.trajectory_path, "/tmp/t.tum");
    EXPECT_EQ(s.cloud_every_n, 5);
    EXPECT_DOUBLE_EQ(s.health_period_s, 2.5);
    EXPECT_TRUE(s.mlockall);
    EXPECT_EQ(s.timing_path, "/tmp/timing.csv");

    // dump_config writes the section back to the same values.
    const PlumbConfig again = test::expect_dump_round_trip(*c);
    EXPECT_EQ(again.service.cpu_affinity, "2,3");
    EXPECT_EQ(again.service.imu_ring_capacity, 1024U);
    EXPECT_TRUE(again.service.mlockall);
}

TEST(ConfigService, ErrorsNameKeyAndLine) {
    expect_error("service:\n  imu_ring_capacity: 1000\n", "service.imu_ring_capacity", 2,
                 "power of two, got 1000");
    expect_error("service:\n  watchdog: true\n  scan_ring_capacity: 6\n",
                 "service.scan_ring_capacity", 3, "power of two");
    expect_error("service:\n  log_level: loud\n", "service.log_level", 2,
                 "one of trace,debug,info,warn,error,off");
    expect_error("service:\n  sched_fifo_priority: 120\n", "service.sched_fifo_priority", 2,
                 "[0, 99]");
    expect_error("service:\n  cpu_affinity: \"3-1\"\n", "service.cpu_affinity", 2, "lo <= hi");
    expect_error("service:\n  cpu_affinity: \"a\"\n", "service.cpu_affinity", 2, "CPU list");
    expect_error("service:\n  late_scan_s: 0\n", "service.late_scan_s", 2, "(0, 60]");
    expect_error("service:\n  mlockall: yes please\n", "service.mlockall", 2, "yes please");
    expect_error("service:\n  health_period_s: -1\n", "service.health_period_s", 2, "[0, 60]");
    expect_error("service:\n  cloud_every_n: 1001\n", "service.cloud_every_n", 2, "[0, 1000]");
    expect_error("service:\n  watchdg: true\n", "service.watchdg", 2, "known keys in 'service'");
}

TEST(ConfigService, CpuList) {
    EXPECT_TRUE(parse_cpu_list("")->empty());
    EXPECT_EQ(*parse_cpu_list("2"), (std::vector<int>{2}));
    EXPECT_EQ(*parse_cpu_list("5,0-2,2"), (std::vector<int>{0, 1, 2, 5}));
    EXPECT_FALSE(parse_cpu_list("1,").ok());
    EXPECT_FALSE(parse_cpu_list("1 2").ok());
    EXPECT_FALSE(parse_cpu_list("2000").ok());
    EXPECT_FALSE(parse_cpu_list("-1").ok());
}

TEST(ConfigService, ShippedDaemonConfigLoads) {
    const auto c = load_config(std::string(PLUMB_SOURCE_DIR) + "/config/plumbd.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->service.status_period_s, 10.0);
    EXPECT_TRUE(c->service.watchdog);
}

}  // namespace
}  // namespace plumb::io
