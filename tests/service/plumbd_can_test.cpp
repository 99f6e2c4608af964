// plumbd with IMU over SocketCAN: the host kernel has no AF_CAN (the socket layer itself is
// tested in the qemu VM, tests/can_vm), so here the daemon's wiring is checked where it can
// fail: a CAN interface that is not there stops plumbd with a message naming it and a non-zero
// exit, before READY, and the demo refuses CAN input. It runs in a private network namespace.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include "common/netns.hpp"

namespace {

struct DaemonRun {
    int exit_code = -1;
    std::string output;
};

DaemonRun run_plumbd(const std::string& yaml, const std::string& extra_args) {
    const std::string tag = std::to_string(::getpid());
    const std::string cfg = "/tmp/plumbd_can_test_" + tag + ".yaml";
    const std::string log = "/tmp/plumbd_can_test_" + tag + ".log";
    std::ofstream(cfg) << yaml;
    const std::string cmd = "CYCLONEDDS_URI=file://" + plumb::test::loopback_dds_xml() +
                            " timeout 20 " + std::string(PLUMB_BINARY_DIR) +
                            "/service/plumbd --config " + cfg + " " + extra_args + " > " + log +
                            " 2>&1";
    const int status = std::system(cmd.c_str());
    DaemonRun r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    r.output = ss.str();
    std::remove(cfg.c_str());
    std::remove(log.c_str());
    return r;
}

// plumbd run with `can_yaml` stops with `exit_code` and says each of `expected`.
DaemonRun expect_stop(const std::string& can_yaml, const std::string& args, int exit_code,
                      std::initializer_list<const char*> expected) {
    const DaemonRun r = run_plumbd(can_yaml, args);
    EXPECT_EQ(r.exit_code, exit_code) << r.output;
    for (const char* text : expected) {
        EXPECT_NE(r.output.find(text), std::string::npos) << text << "\n" << r.output;
    }
    return r;
}

TEST(PlumbdCan, MissingImuInterfaceStopsWithItsName) {
    // The DDS IMU reader is not created when the IMU comes over CAN ("IMU over CAN ...").
    expect_stop("can:\n  enabled: true\n  interface: vcan_absent\n", "", 1,
                {"CAN IMU input", "vcan_absent", "IMU over CAN vcan_absent"});
}

TEST(PlumbdCan, MissingHeartbeatInterfaceStopsWithItsName) {
    expect_stop("can:\n  interface: vcan_absent\n  heartbeat:\n    enabled: true\n", "", 1,
                {"CAN heartbeat", "vcan_absent"});
}

TEST(PlumbdCan, DemoRefusesCanInput) {
    expect_stop("can:\n  enabled: true\n  interface: vcan_absent\n", "--demo --duration-s 2", 2,
                {"disable can for --demo"});
}

}  // namespace
