// plumbd's process life: SIGINT stops it as cleanly as SIGTERM; service.mlockall locks its
// memory (VmLck in /proc/PID/status, as root); the unit with the real-time drop-in passes
// `systemd-analyze verify`; the unit's `systemd-analyze security` exposure stays at 2.0 or
// lower with and without the drop-in, and it runs as the dedicated `plumb` user; `cmake
// --install` puts binaries, configs, the Cyclone XML, the unit, the drop-in and the sysusers.d
// entry in place.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include "service/plumbd_process.hpp"

namespace {

namespace fs = std::filesystem;
using plumb::test::PlumbdProcess;
using plumb::test::ScratchDir;

bool have_binaries() {
    return access(plumb::test::plumbd_exe().c_str(), X_OK) == 0 &&
           access(plumb::test::plumb_exe().c_str(), X_OK) == 0;
}

// Polls `path` until it contains `text` or `timeout_s` passes.
bool wait_for_text(const std::string& path, const std::string& text, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
        if (plumb::test::read_text(path).find(text) != std::string::npos) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
}

TEST(PlumbdLifecycle, SigintShutsDownCleanly) {
    if (!have_binaries()) GTEST_SKIP() << "plumbd not built";
    ScratchDir dir("plumbd_sigint");
    const std::string log = dir / "plumbd.log";
    PlumbdProcess plumbd({"--demo", "--duration-s", "60"}, log);
    // Running: the demo source is up and the estimator has initialised.
    ASSERT_TRUE(wait_for_text(log, "estimator initialised", 20.0)) << plumbd.log();
    double took_s = 0.0;
    EXPECT_EQ(plumbd.stop(SIGINT, 5.0, &took_s), 0) << plumbd.log();
    EXPECT_LT(took_s, 1.0);
    const std::string text = plumbd.log();
    EXPECT_NE(text.find("received SIGINT, shutting down"), std::string::npos) << text;
    EXPECT_NE(text.find("stopped in "), std::string::npos) << text;
}

TEST(PlumbdLifecycle, MlockallLocksTheDaemonsMemory) {
    if (!have_binaries()) GTEST_SKIP() << "plumbd not built";
    if (geteuid() != 0) GTEST_SKIP() << "mlockall without a raised RLIMIT_MEMLOCK needs root";
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    // plumbd is built with the same flags, and the sanitizers' mlockall interceptor does
    // nothing (their terabytes of shadow cannot be locked): plumbd logs success, VmLck stays 0.
    GTEST_SKIP() << "sanitizer build: mlockall is a no-op under ASan and TSan";
#endif
    ScratchDir dir("plumbd_mlockall");
    const std::string cfg =
        plumb::test::write_sim_config(dir / "plumbd.yaml", "", "    mlockall: true\n");
    const std::string log = dir / "plumbd.log";
    PlumbdProcess plumbd({"--demo", "--config", cfg, "--duration-s", "30"}, log);
    ASSERT_TRUE(wait_for_text(log, "memory locked", 20.0)) << plumbd.log();
    const std::string status =
        plumb::test::read_text("/proc/" + std::to_string(plumbd.pid()) + "/status");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(status, m, std::regex(R"(VmLck:\s+(\d+) kB)"))) << status;
    const long locked_kb = std::stol(m[1]);
    // Everything mapped at that point: the rings, the map's capacity, the DDS buffers.
    EXPECT_GT(locked_kb, 10000) << status;
    EXPECT_EQ(plumbd.stop(SIGTERM, 5.0), 0) << plumbd.log();
}

TEST(PlumbdLifecycle, MlockallOffLocksNothing) {
    if (!have_binaries()) GTEST_SKIP() << "plumbd not built";
    ScratchDir dir("plumbd_nolock");
    const std::string log = dir / "plumbd.log";
    PlumbdProcess plumbd({"--demo", "--duration-s", "30"}, log);
    ASSERT_TRUE(wait_for_text(log, "estimator initialised", 20.0)) << plumbd.log();
    const std::string status =
        plumb::test::read_text("/proc/" + std::to_string(plumbd.pid()) + "/status");
    EXPECT_NE(status.find("VmLck:\t       0 kB"), std::string::npos) << status;
    EXPECT_EQ(plumbd.stop(SIGTERM, 5.0), 0);
    EXPECT_EQ(plumbd.log().find("memory locked"), std::string::npos);
}

TEST(PlumbdLifecycle, UnitWithRealtimeDropInVerifies) {
    if (!have_binaries()) GTEST_SKIP() << "plumbd not built";
    if (plumb::test::run_shell("command -v systemd-analyze > /dev/null") != 0) {
        GTEST_SKIP() << "systemd-analyze not installed";
    }
    ScratchDir dir("plumbd_unit");
    const std::string src = PLUMB_SOURCE_DIR;
    // The unit as shipped, with ExecStart pointing at the built binary (verify checks it).
    std::string unit = plumb::test::read_text(src + "/systemd/plumbd.service");
    const std::string shipped_exec = "/usr/local/bin/plumbd";
    const std::size_t at = unit.find(shipped_exec);
    ASSERT_NE(at, std::string::npos);
    unit.replace(at, shipped_exec.size(), plumb::test::plumbd_exe());
    std::ofstream(dir / "plumbd.service") << unit;
    fs::create_directories(dir / "plumbd.service.d");
    fs::copy_file(src + "/systemd/plumbd-realtime.conf", dir / "plumbd.service.d/realtime.conf");
    const std::string out = dir / "verify.log";
    const int rc = plumb::test::run_shell("systemd-analyze verify " + dir / "plumbd.service" +
                                          " > " + out + " 2>&1");
    const std::string text = plumb::test::read_text(out);
    EXPECT_EQ(rc, 0) << text;
    // verify returns 0 on unknown keys and bad values in a drop-in; it prints them.
    EXPECT_TRUE(text.empty()) << text;
    // The drop-in says what it is for.
    const std::string dropin = plumb::test::read_text(src + "/systemd/plumbd-realtime.conf");
    EXPECT_NE(dropin.find("LimitMEMLOCK=infinity"), std::string::npos);
    EXPECT_NE(dropin.find("service.mlockall: true"), std::string::npos);
}

// The exposure level `systemd-analyze security --offline` gives the unit in DIR ("→ Overall
// exposure level for plumbd.service: 1.2 OK"), or -1 when it prints none.
double exposure_level(const ScratchDir& dir, std::string* text) {
    const std::string out = dir / "security.log";
    plumb::test::run_shell("systemd-analyze security --offline=yes " + dir / "plumbd.service" +
                           " > " + out + " 2>&1");
    *text = plumb::test::read_text(out);
    std::smatch m;
    if (!std::regex_search(*text, m, std::regex(R"(Overall exposure level for \S+: ([0-9.]+))"))) {
        return -1.0;
    }
    return std::stod(m[1]);
}

TEST(PlumbdLifecycle, UnitExposureAtMostTwoAndNeverRoot) {
    if (plumb::test::run_shell("command -v systemd-analyze > /dev/null") != 0) {
        GTEST_SKIP() << "systemd-analyze not installed";
    }
    ScratchDir dir("plumbd_security");
    const std::string src = PLUMB_SOURCE_DIR;
    const std::string unit = plumb::test::read_text(src + "/systemd/plumbd.service");
    std::ofstream(dir / "plumbd.service") << unit;
    std::string text;
    const double base = exposure_level(dir, &text);
    ASSERT_GT(base, 0.0) << text;
    EXPECT_LE(base, 2.0) << text;
    // The real-time drop-in lifts RestrictRealtime, PrivateUsers and the scheduling syscalls
    // and adds CAP_SYS_NICE: still "OK" (2.0 or lower).
    fs::create_directories(dir / "plumbd.service.d");
    fs::copy_file(src + "/systemd/plumbd-realtime.conf", dir / "plumbd.service.d/realtime.conf");
    const double realtime = exposure_level(dir, &text);
    ASSERT_GT(realtime, 0.0) << text;
    EXPECT_LE(realtime, 2.0) << text;
    EXPECT_GT(realtime, base) << "the drop-in must be part of the analysis\n" << text;
    // A dedicated system user, never root, never a user made up at start.
    EXPECT_NE(unit.find("\nUser=plumb\n"), std::string::npos);
    EXPECT_EQ(unit.find("DynamicUser="), std::string::npos);
    EXPECT_EQ(unit.find("User=root"), std::string::npos);
    const std::string sysusers = plumb::test::read_text(src + "/systemd/plumb.sysusers");
    EXPECT_NE(sysusers.find("\nu plumb "), std::string::npos) << sysusers;
}

TEST(PlumbdLifecycle, CmakeInstallPutsEverythingInPlace) {
    if (!have_binaries()) GTEST_SKIP() << "plumbd and plumb not built";
    const std::string bin = PLUMB_BINARY_DIR;
    std::smatch m;
    const std::string cache = plumb::test::read_text(bin + "/CMakeCache.txt");
    ASSERT_TRUE(std::regex_search(cache, m, std::regex(R"(CMAKE_INSTALL_PREFIX:PATH=(\S+))")));
    const std::string prefix = m[1];
    ScratchDir dir("plumbd_install");
    const std::string root = dir / "root";
    ASSERT_EQ(plumb::test::run_shell("DESTDIR=" + root + " cmake --install " + bin + " > " +
                                     dir / "install.log" + " 2>&1"),
              0)
        << plumb::test::read_text(dir / "install.log");
    const std::string p = root + prefix;
    // GNUInstallDirs: configuration under /etc for prefix /usr, PREFIX/etc otherwise.
    const std::string etc = prefix == "/usr" ? "/etc" : prefix + "/etc";
    std::set<std::string> want = {p + "/bin/plumbd",
                                  p + "/bin/plumb",
                                  root + etc + "/plumb/cyclonedds-loopback.xml",
                                  p + "/lib/systemd/system/plumbd.service",
                                  p + "/share/plumb/systemd/plumbd-realtime.conf",
                                  p + "/lib/sysusers.d/plumb.conf"};
    std::size_t configs = 0;
    for (const auto& e : fs::directory_iterator(std::string(PLUMB_SOURCE_DIR) + "/config")) {
        if (e.path().extension() == ".yaml") {
            want.insert(root + etc + "/plumb/" + e.path().filename().string());
            ++configs;
        }
    }
    EXPECT_GE(configs, 5U);  // avia, os1-64, plumbd, sim, vlp16
    EXPECT_TRUE(want.count(root + etc + "/plumb/sim.yaml"));
    for (const std::string& f : want) EXPECT_TRUE(fs::is_regular_file(f)) << f;
    // The installed unit runs the installed binary on the installed config.
    const std::string unit = plumb::test::read_text(p + "/lib/systemd/system/plumbd.service");
    EXPECT_NE(
        unit.find("ExecStart=" + prefix + "/bin/plumbd --config " + etc + "/plumb/plumbd.yaml"),
        std::string::npos)
        << unit;
    EXPECT_EQ(plumb::test::run_shell(p + "/bin/plumbd --help > /dev/null"), 0);
}

}  // namespace
