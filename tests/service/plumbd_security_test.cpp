// DDS Security end to end, in the test's private network namespace: a keystore made by
// scripts/make_keystore.sh (openssl), plumbd secured by dds.security.enclave, and plumb play /
// plumb echo as the peers: authenticated, without credentials, without permission, with
// tampered or expired credentials, and with an identity or permissions from CAs plumbd does not
// trust. Runs the built binaries as processes, like the other plumbd tests.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "service/plumbd_process.hpp"

namespace {

using plumb::test::plumb_exe;
using plumb::test::PlumbdProcess;
using plumb::test::read_text;
using plumb::test::run_shell;
using plumb::test::ScratchDir;
using plumb::test::write_sim_config;

// One keystore and one simulated bag for the whole binary (the keystore takes a few seconds).
struct Fixture {
    std::string dir;
    std::string bag;
    std::string error;  // why the fixture could not be made
};

const Fixture& fixture() {
    static const Fixture f = [] {
        Fixture x;
        x.dir = "/tmp/plumb_security_" + std::to_string(getpid());
        std::filesystem::remove_all(x.dir);
        std::filesystem::create_directories(x.dir);
        const std::string ks = std::string(PLUMB_SOURCE_DIR) + "/scripts/make_keystore.sh " +
                               x.dir + "/keystore > " + x.dir + "/keystore.log 2>&1";
        if (run_shell(ks) != 0) {
            x.error = "make_keystore.sh failed: " + read_text(x.dir + "/keystore.log");
            return x;
        }
        x.bag = x.dir + "/seq.bag";
        if (run_shell(plumb_exe() + " sim --duration-s 4 --seed 5 --out " + x.bag + " > " + x.dir +
                      "/sim.log 2>&1") != 0) {
            x.error = "plumb sim failed: " + read_text(x.dir + "/sim.log");
        }
        return x;
    }();
    return f;
}

std::string enclave(const std::string& name) {
    return fixture().dir + "/keystore/enclaves/" + name;
}

bool binaries_built() {
    return access(plumb::test::plumbd_exe().c_str(), X_OK) == 0 &&
           access(plumb_exe().c_str(), X_OK) == 0;
}

// plumbd's config: the simulated rig on loopback, secured by `enclave_dir` ("" for off), poses
// appended to a TUM file, inputs reliable (a test that counts every sample must not lose one).
std::string daemon_config(const ScratchDir& d, const std::string& enclave_dir) {
    std::string dds;  // write_sim_config already asks for reliable inputs
    if (!enclave_dir.empty()) dds += "    security:\n        enclave: " + enclave_dir + "\n";
    // Margins for a loaded test machine, as in daemon_e2e_test: no scan lost to a busy core.
    return write_sim_config(d / "plumbd.yaml", dds,
                            "    trajectory_path: " + d / "live.tum" +
                                "\n    scan_ring_capacity: 16\n    late_scan_s: 5.0\n");
}

// The peers' config: the same topics and XML, no enclave (each names its own with --enclave).
std::string peer_config(const ScratchDir& d) { return write_sim_config(d / "peer.yaml", "", ""); }

// `plumb play` of the fixture's bag with `enclave_arg` ("--enclave DIR" or ""), its output in
// LOG; waits for `wait_readers` readers per topic first. Returns the exit code.
int play(const ScratchDir& d, const std::string& enclave_arg, int wait_readers, double wait_s,
         const std::string& log, bool background = false) {
    const std::string cmd = plumb_exe() + " play " + fixture().bag + " --config " +
                            d / "peer.yaml" + " " + enclave_arg + " --rate 1 --wait-readers " +
                            std::to_string(wait_readers) + " --wait-s " + std::to_string(wait_s) +
                            " > " + log + " 2>&1";
    return run_shell(background ? "(" + cmd + "; echo $? > " + log + ".rc) &" : cmd);
}

// Waits for a background play's exit code (written to LOG.rc).
int background_rc(const std::string& log, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
        std::ifstream in(log + ".rc");
        int rc = -1;
        if (in >> rc) return rc;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
}

// The IMU and cloud counts a play says it published.
std::pair<long, long> published(const std::string& play_log) {
    std::smatch m;
    const std::string text = read_text(play_log);
    if (!std::regex_search(text, m, std::regex("published (\\d+) clouds and (\\d+) IMU"))) {
        return {-1, -1};
    }
    return {std::stol(m[2]), std::stol(m[1])};
}

// The IMU samples plumbd processed, from its shutdown summary.
long plumbd_imu(const std::string& log) {
    std::smatch m;
    if (!std::regex_search(log, m, std::regex("corrected\\), (\\d+) IMU"))) return -1;
    return std::stol(m[1]);
}

// Prints plumbd's refusal lines (the evidence the note quotes).
void print_refusals(const std::string& log) {
    std::istringstream in(log);
    for (std::string line; std::getline(in, line);) {
        if (line.find("DDS Security refused") != std::string::npos) {
            std::printf("plumbd: %s\n", line.substr(0, 300).c_str());
        }
    }
}

std::size_t count_of(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
        ++n;
    }
    return n;
}

// Starts a secured (or plain) plumbd and waits until its DDS readers exist.
PlumbdProcess start_plumbd(const ScratchDir& d, const std::string& cfg) {
    PlumbdProcess p({"--config", cfg}, d / "plumbd.log");
    for (int i = 0; i < 200 && read_text(d / "plumbd.log").find("input: dds") == std::string::npos;
         ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return p;
}

#define REQUIRE_FIXTURE()                                                      \
    do {                                                                       \
        if (!binaries_built()) GTEST_SKIP() << "needs plumb and plumbd built"; \
        ASSERT_TRUE(fixture().error.empty()) << fixture().error;               \
    } while (0)

// (a) An authenticated player feeds plumbd, every sample arrives, poses come out, and an
// authenticated viewer reads them.
TEST(PlumbdSecurity, AuthenticatedPlayerFeedsAndViewerReadsPoses) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_a");
    peer_config(d);
    PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, enclave("plumbd")));
    const std::string echo = plumb_exe() + " echo odom --config " + d / "peer.yaml" +
                             " --enclave " + enclave("viewer") + " --count 5 --timeout-s 30 > " +
                             d / "echo.log" + " 2>&1";
    run_shell("(" + echo + "; echo $? > " + d / "echo.log.rc" + ") &");
    EXPECT_EQ(play(d, "--enclave " + enclave("player"), 1, 20, d / "play.log"), 0)
        << read_text(d / "play.log");
    EXPECT_EQ(background_rc(d / "echo.log", 30), 0) << read_text(d / "echo.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
    const std::string log = plumbd.log();
    const auto [imu, clouds] = published(d / "play.log");
    EXPECT_GT(imu, 700);
    EXPECT_EQ(plumbd_imu(log), imu) << log;
    EXPECT_GE(count_of(read_text(d / "live.tum"), "\n"), 25U);
    EXPECT_EQ(count_of(read_text(d / "echo.log"), "odom stamp="), 5U) << read_text(d / "echo.log");
    EXPECT_NE(log.find("DDS Security on: enclave"), std::string::npos) << log;
    EXPECT_NE(log.find("DDS Security refused 0 peers"), std::string::npos) << log;
}

// (b) A participant without any certificate publishes IMU and clouds and tries to read the
// pose: plumbd takes nothing from it (its IMU count is the authenticated player's alone), the
// intruder reads no pose, and plumbd names the unauthenticated participant in its log.
TEST(PlumbdSecurity, ParticipantWithoutCertificateFeedsNothingAndReadsNothing) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_b");
    peer_config(d);
    PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, enclave("plumbd")));
    run_shell("(" + plumb_exe() + " echo odom --config " + d / "peer.yaml" +
              " --count 1 --timeout-s 12 > " + d / "echo.log 2>&1; echo $? > " +
              d / "echo.log.rc) &");
    play(d, "", 0, 1, d / "intruder.log", true);  // publishes at once, into the void
    EXPECT_EQ(background_rc(d / "intruder.log", 30), 0) << read_text(d / "intruder.log");
    EXPECT_EQ(play(d, "--enclave " + enclave("player"), 1, 20, d / "play.log"), 0)
        << read_text(d / "play.log");
    EXPECT_EQ(background_rc(d / "echo.log", 30), 1) << read_text(d / "echo.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
    const std::string log = plumbd.log();
    EXPECT_GT(published(d / "intruder.log").first, 700) << read_text(d / "intruder.log");
    EXPECT_EQ(plumbd_imu(log), published(d / "play.log").first) << log;
    EXPECT_EQ(count_of(read_text(d / "echo.log"), "odom stamp="), 0U);
    EXPECT_NE(log.find("DDS Security refused remote participant"), std::string::npos) << log;
    EXPECT_NE(log.find("not_authenticated"), std::string::npos) << log;
    print_refusals(log);
}

// (c) A valid identity whose permissions do not include publishing IMU cannot publish it: its
// own access control refuses the IMU writer, and plumbd sees no IMU sample.
TEST(PlumbdSecurity, IdentityWithoutImuPermissionIsRefused) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_c");
    peer_config(d);
    PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, enclave("plumbd")));
    EXPECT_EQ(play(d, "--enclave " + enclave("no_imu"), 0, 1, d / "play.log"), 1);
    const std::string play_log = read_text(d / "play.log");
    EXPECT_NE(play_log.find("rt/imu/data"), std::string::npos) << play_log;
    EXPECT_NE(play_log.find("Not Allowed By Security"), std::string::npos) << play_log;
    EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
    EXPECT_EQ(plumbd_imu(plumbd.log()), 0) << plumbd.log();
}

// (d) Tampered permissions and an expired certificate: a peer holding them is stopped by its
// own Cyclone before it joins (plumbd sees nothing), and plumbd holding them stops before READY
// and says why; so does a missing enclave file.
TEST(PlumbdSecurity, TamperedOrExpiredCredentialsAreRefusedWithTheReason) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_d");
    peer_config(d);
    {
        PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, enclave("plumbd")));
        EXPECT_EQ(play(d, "--enclave " + enclave("tampered"), 0, 1, d / "tampered.log"), 1);
        EXPECT_EQ(play(d, "--enclave " + enclave("expired"), 0, 1, d / "expired.log"), 1);
        EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
        EXPECT_EQ(plumbd_imu(plumbd.log()), 0) << plumbd.log();
    }
    const std::string tampered = read_text(d / "tampered.log");
    EXPECT_NE(tampered.find("signature failure"), std::string::npos) << tampered;
    EXPECT_NE(read_text(d / "expired.log").find("certificate has expired"), std::string::npos)
        << read_text(d / "expired.log");

    struct Case {
        const char* enclave;
        const char* says;
    };
    for (const Case& c :
         {Case{"tampered", "signature failure"}, Case{"expired", "certificate has expired"}}) {
        PlumbdProcess bad({"--config", daemon_config(d, enclave(c.enclave))}, d / "bad.log");
        EXPECT_NE(bad.wait(20), 0) << c.enclave;
        const std::string log = bad.log();
        EXPECT_NE(log.find(c.says), std::string::npos) << log;
        EXPECT_NE(log.find("DDS Security enclave"), std::string::npos) << log;
        EXPECT_EQ(log.find("input: dds"), std::string::npos) << log;  // stopped before its readers
    }
    // A missing file: refused by the config check, naming the file.
    const std::string partial = d / "partial";
    std::filesystem::copy(enclave("plumbd"), partial);
    std::filesystem::remove(partial + "/permissions.p7s");
    PlumbdProcess missing({"--config", daemon_config(d, partial)}, d / "missing.log");
    EXPECT_NE(missing.wait(20), 0);
    EXPECT_NE(missing.log().find(partial + "/permissions.p7s: error: missing"), std::string::npos)
        << missing.log();
}

// (e) Security off: as before, an unsecured player feeds plumbd and nothing is refused.
TEST(PlumbdSecurity, SecurityOffBehavesAsBefore) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_e");
    peer_config(d);
    PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, ""));
    EXPECT_EQ(play(d, "", 1, 20, d / "play.log"), 0) << read_text(d / "play.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
    const std::string log = plumbd.log();
    EXPECT_EQ(plumbd_imu(log), published(d / "play.log").first) << log;
    EXPECT_GE(count_of(read_text(d / "live.tum"), "\n"), 25U);
    EXPECT_EQ(log.find("DDS Security"), std::string::npos) << log;
}

// (f) Peers that pass their own checks but not plumbd's (an identity from a CA plumbd does not
// trust; permissions signed by a foreign permissions CA) are refused AND reported: a log line
// naming the remote participant and the reason, and the count and bit in the published Health.
TEST(PlumbdSecurity, ForeignIdentityAndForeignPermissionsAreRefusedAndReported) {
    REQUIRE_FIXTURE();
    ScratchDir d("plumbd_sec_f");
    peer_config(d);
    PlumbdProcess plumbd = start_plumbd(d, daemon_config(d, enclave("plumbd")));
    play(d, "--enclave " + enclave("foreign_ca"), 1, 8, d / "foreign_ca.log", true);
    play(d, "--enclave " + enclave("foreign_perm"), 1, 8, d / "foreign_perm.log", true);
    EXPECT_EQ(background_rc(d / "foreign_ca.log", 30), 1) << read_text(d / "foreign_ca.log");
    EXPECT_EQ(background_rc(d / "foreign_perm.log", 30), 1) << read_text(d / "foreign_perm.log");
    EXPECT_EQ(play(d, "--enclave " + enclave("player"), 1, 20, d / "play.log"), 0)
        << read_text(d / "play.log");
    // Health is transient-local: the viewer gets the last one plumbd published.
    EXPECT_EQ(
        run_shell(plumb_exe() + " echo health --config " + d / "peer.yaml" + " --enclave " +
                  enclave("viewer") + " --count 1 --timeout-s 15 > " + d / "health.log" + " 2>&1"),
        0)
        << read_text(d / "health.log");
    EXPECT_EQ(plumbd.stop(SIGTERM, 10), 0);
    const std::string log = plumbd.log();
    EXPECT_EQ(plumbd_imu(log), published(d / "play.log").first) << log;
    // Both intruders named: the foreign permissions by Cyclone's own refusal, the foreign
    // identity by Cyclone's refusal when plumbd answered its handshake, or by the discovery
    // watch when plumbd asked and the intruder (which cannot verify plumbd) never answered.
    // Each intruder once: the discovery watch does not repeat a remote Cyclone already named.
    EXPECT_EQ(count_of(log, "DDS Security refused remote participant"), 2U) << log;
    EXPECT_NE(log.find("invalid_permissions"), std::string::npos) << log;
    EXPECT_TRUE(log.find("untrusted_identity") != std::string::npos ||
                log.find("not_authenticated") != std::string::npos)
        << log;
    std::smatch m;
    const std::string health = read_text(d / "health.log");
    ASSERT_TRUE(std::regex_search(health, m, std::regex("peers_refused=(\\d+)"))) << health;
    EXPECT_EQ(std::stol(m[1]), 2) << health;
    ASSERT_TRUE(std::regex_search(health, m, std::regex("status=0x([0-9a-f]+)"))) << health;
    EXPECT_NE(std::stoul(m[1], nullptr, 16) & (1UL << 27), 0UL) << health;
    print_refusals(log);
}

}  // namespace
