// Helpers for the tests that run the built plumbd / plumb binaries as processes in the test's
// private network namespace: a config file written from a shipped one plus overrides, plumbd
// started with its output in a log file, stopped by a signal, and the log read back.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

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

namespace plumb::test {

inline std::string read_text(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

inline int run_shell(const std::string& cmd) {
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline std::string plumbd_exe() { return std::string(PLUMB_BINARY_DIR) + "/service/plumbd"; }
inline std::string plumb_exe() { return std::string(PLUMB_BINARY_DIR) + "/bench/plumb"; }

// A scratch folder removed at the end unless the test failed (then it is kept for reading).
struct ScratchDir {
    explicit ScratchDir(const std::string& name)
        : path("/tmp/" + name + "_" + std::to_string(getpid())) {
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~ScratchDir() {
        if (!::testing::Test::HasFailure()) std::filesystem::remove_all(path);
    }
    std::string operator/(const std::string& f) const { return path + "/" + f; }
    std::string path;
};

// config/sim.yaml on the loopback XML with reliable inputs, status lines off, plus `extra` YAML
// appended under the given sections (each entry: "section:\n    key: value\n...").
inline std::string write_sim_config(const std::string& path, const std::string& dds_extra,
                                    const std::string& service_extra) {
    std::ofstream out(path);
    // sim.yaml includes its rig by a relative path: include it, do not copy it.
    out << "include: " << PLUMB_SOURCE_DIR << "/config/sim.yaml\ndds:\n"
        << "    config_xml: " << loopback_dds_xml()
        << "\n"
        // Reliable inputs: the tests compare plumbd with replay, which holds only when nothing
        // is lost (the default, best effort, repairs nothing).
        << "    input_best_effort: false\n"
        << dds_extra << "service:\n    status_period_s: 0\n"
        << service_extra;
    return path;
}

// plumbd as a child process with stdout and stderr in `log_path`.
class PlumbdProcess {
  public:
    PlumbdProcess(const std::vector<std::string>& args, const std::string& log_path)
        : log_path_(log_path) {
        pid_ = fork();
        if (pid_ == 0) {
            if (std::freopen(log_path.c_str(), "w", stdout) == nullptr) _exit(126);
            if (std::freopen(log_path.c_str(), "a", stderr) == nullptr) _exit(126);
            std::vector<char*> argv;
            const std::string exe = plumbd_exe();
            argv.push_back(const_cast<char*>(exe.c_str()));
            for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
            argv.push_back(nullptr);
            execv(exe.c_str(), argv.data());
            _exit(127);
        }
    }
    ~PlumbdProcess() {
        if (pid_ > 0 && !reaped_) {
            kill(pid_, SIGKILL);
            waitpid(pid_, nullptr, 0);
        }
    }
    pid_t pid() const { return pid_; }
    bool started() const { return pid_ > 0; }
    // Sends `sig` and waits up to `timeout_s` for the exit; returns the exit status (-1: it did
    // not exit in time and was killed, -2: it died of a signal).
    int stop(int sig, double timeout_s, double* took_s = nullptr) {
        const auto t0 = std::chrono::steady_clock::now();
        kill(pid_, sig);
        return wait(timeout_s, t0, took_s);
    }
    // Waits for the process to end on its own.
    int wait(double timeout_s,
             std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now(),
             double* took_s = nullptr) {
        const auto deadline = t0 + std::chrono::duration<double>(timeout_s);
        int status = 0;
        for (;;) {
            const pid_t r = waitpid(pid_, &status, WNOHANG);
            if (r == pid_) break;
            if (std::chrono::steady_clock::now() > deadline) {
                kill(pid_, SIGKILL);
                waitpid(pid_, nullptr, 0);
                reaped_ = true;
                return -1;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        reaped_ = true;
        if (took_s != nullptr) {
            *took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
        return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
    }
    std::string log() const { return read_text(log_path_); }

  private:
    std::string log_path_;
    pid_t pid_ = -1;
    bool reaped_ = false;
};

}  // namespace plumb::test
