// End to end over DDS in a private network namespace: `plumb play` publishes a simulated bag,
// plumbd (field mode) receives it, runs the pipeline and appends its poses to a TUM file; the
// file must equal `plumb replay`'s trajectory.tum of the same bag line for line (bit for bit)
// when nothing was dropped. Runs the built binaries as processes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/netns.hpp"
#include "support/bench_files.hpp"

namespace {

using plumb::bench::test::slurp;

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream ss(text);
    for (std::string line; std::getline(ss, line);) {
        if (!line.empty() && line[0] != '#') out.push_back(line);
    }
    return out;
}

int run(const std::string& cmd) {
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// service.timing_path's CSV (bench/scripts/latency.sh reads it): one line per pose, and every
// scan's stage times in pipeline order, with a decoding stage of its own on the reader thread.
void expect_stages_in_order(const std::string& csv, std::size_t poses) {
    std::stringstream ss(csv);
    std::string line;
    ASSERT_TRUE(std::getline(ss, line));
    std::vector<std::string> names;
    {
        std::stringstream hs(line);
        for (std::string name; std::getline(hs, name, ',');) names.push_back(name);
    }
    const std::vector<std::string> order = {"arrival_ns", "decoded_ns", "queued_ns", "popped_ns",
                                            "done_ns",    "publish_ns", "sent_ns"};
    std::vector<std::size_t> column;
    for (const std::string& name : order) {
        const auto it = std::find(names.begin(), names.end(), name);
        ASSERT_NE(it, names.end()) << name << " missing in " << line;
        column.push_back(static_cast<std::size_t>(it - names.begin()));
    }
    std::size_t rows = 0;
    while (std::getline(ss, line)) {
        std::vector<std::string> cells;
        std::stringstream ls(line);
        for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
        ASSERT_EQ(cells.size(), names.size()) << line;
        ++rows;
        long long previous = 0;
        for (std::size_t i = 0; i < order.size(); ++i) {
            const long long t = std::stoll(cells[column[i]]);
            // Decoding a cloud of thousands of points takes microseconds: strictly later.
            if (order[i] == "decoded_ns") {
                EXPECT_GT(t, previous) << order[i] << ": " << line;
            } else {
                EXPECT_GE(t, previous) << order[i] << ": " << line;
            }
            EXPECT_GT(t, 0) << order[i] << ": " << line;
            previous = t;
        }
    }
    EXPECT_EQ(rows, poses);
}

// plumb sim -> plumb replay and plumb play -> plumbd over DDS, both with `modifiers`; the live
// TUM file must equal replay's trajectory.tum line for line. Returns plumbd's log.
std::string expect_live_equals_replay(const std::string& name, const std::string& modifiers,
                                      std::size_t min_poses) {
    const std::string bin = PLUMB_BINARY_DIR;
    const std::string plumb = bin + "/bench/plumb";
    const std::string plumbd = bin + "/service/plumbd";
    const std::string dir = "/tmp/plumbd_e2e_" + name + "_" + std::to_string(getpid());
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const std::string bag = dir + "/seq.bag";
    EXPECT_EQ(run(plumb + " sim --duration-s 8 --seed 3 --out " + bag + " > " + dir + "/sim.log"),
              0);
    const std::string live_tum = dir + "/live.tum";
    const std::string timing_csv = dir + "/timing.csv";
    const std::string cfg = dir + "/plumbd.yaml";
    {
        std::ofstream out(cfg);
        // sim.yaml includes its rig by a relative path: include it, do not copy it.
        out << "include: " << PLUMB_SOURCE_DIR << "/config/sim.yaml\ndds:\n"
            << "    config_xml: " << plumb::test::loopback_dds_xml()
            << "\n"
            // Reliable inputs: equality with replay needs every sample (README, QoS).
            << "    input_best_effort: false\n"
            << "service:\n    trajectory_path: " << live_tum << "\n    timing_path: " << timing_csv
            << "\n    status_period_s: 0\n"
            // Margins for a loaded test machine: the equality holds only when nothing is
            // dropped, so let the estimator fall 1.6 s behind before a scan is lost.
            << "    scan_ring_capacity: 16\n    late_scan_s: 5.0\n";
    }
    EXPECT_EQ(
        run(plumb + " replay " + bag + " --config " + cfg + " --out " + dir +
            "/replay --no-timing --no-progress " + modifiers + " > " + dir + "/replay.log 2>&1"),
        0);

    const std::string daemon_log = dir + "/plumbd.log";
    const pid_t pid = fork();
    EXPECT_GE(pid, 0);
    if (pid == 0) {
        freopen(daemon_log.c_str(), "w", stdout);
        freopen(daemon_log.c_str(), "a", stderr);
        const std::string cmd = plumbd + " --config " + cfg + " " + modifiers;
        execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), nullptr);
        _exit(127);
    }
    // play waits until plumbd's readers match, then plays at the recorded pace.
    const int play_rc =
        run(plumb + " play " + bag + " --config " + cfg +
            " --rate 1 --wait-readers 1 --wait-s 20 --quiet > " + dir + "/play.log 2>&1");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_EQ(play_rc, 0) << slurp(dir + "/play.log");
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(daemon_log);
    const std::string log = slurp(daemon_log);
    EXPECT_NE(log.find("dropped 0,"), std::string::npos) << log;

    const std::vector<std::string> replay = lines_of(slurp(dir + "/replay/trajectory.tum"));
    const std::vector<std::string> live = lines_of(slurp(live_tum));
    EXPECT_GE(replay.size(), min_poses);
    EXPECT_EQ(live.size(), replay.size()) << log;
    if (live.size() != replay.size()) return log;
    std::size_t differ = 0;
    for (std::size_t i = 0; i < replay.size(); ++i) {
        if (live[i] != replay[i]) {
            if (differ < 3)
                ADD_FAILURE() << "pose " << i << ":\n  " << live[i] << "\n  " << replay[i];
            ++differ;
        }
    }
    EXPECT_EQ(differ, 0U);
    expect_stages_in_order(slurp(timing_csv), live.size());
    if (!::testing::Test::HasFailure()) std::filesystem::remove_all(dir);
    return log;
}

bool binaries_built() {
    const std::string bin = PLUMB_BINARY_DIR;
    return access((bin + "/bench/plumb").c_str(), X_OK) == 0 &&
           access((bin + "/service/plumbd").c_str(), X_OK) == 0;
}

TEST(DaemonEndToEnd, LiveTrajectoryOverDdsEqualsReplay) {
    if (!binaries_built()) GTEST_SKIP() << "needs plumb and plumbd built";
    expect_live_equals_replay("plain", "", 60);
}

// plumbd's stream modifiers are replay's: the same 1.45 s dropout windows (every 4 s from 1.95 s
// after the stream start: scans 2.0-3.3 s and 6.0-7.3 s) remove the same 28 scans, so the
// trajectories still agree line for line.
TEST(DaemonEndToEnd, DropoutInPlumbdEqualsDropoutInReplay) {
    if (!binaries_built()) GTEST_SKIP() << "needs plumb and plumbd built";
    const std::string log = expect_live_equals_replay("dropout", "--dropout 1.45/4@1.95", 40);
    EXPECT_NE(log.find("modifier dropout "), std::string::npos) << log;
    EXPECT_NE(log.find(": 28 of "), std::string::npos) << log;
}

}  // namespace
