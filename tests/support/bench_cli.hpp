// The `plumb` executable run as a child process with its output captured: the command code
// (bench/tools/cmd_*.cpp) lives in the executable only, so its tests run it as a user does.
#pragma once

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace plumb::bench::test {

struct CliRun {
    int rc = -1;  // exit status; -1 when the child did not exit normally
    std::string out;
    std::string err;
};

inline std::string plumb_binary() { return std::string(PLUMB_BINARY_DIR) + "/bench/plumb"; }

// `plumb args...` with stdout and stderr each captured whole (through files, so a chatty child
// cannot block on a full pipe).
inline CliRun run_plumb(const std::vector<std::string>& args) {
    CliRun run;
    char out_path[] = "/tmp/plumb_cli_out_XXXXXX";
    char err_path[] = "/tmp/plumb_cli_err_XXXXXX";
    const int out_fd = ::mkstemp(out_path);
    const int err_fd = ::mkstemp(err_path);
    if (out_fd < 0 || err_fd < 0) return run;
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(out_fd, STDOUT_FILENO);
        ::dup2(err_fd, STDERR_FILENO);
        const std::string binary = plumb_binary();
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(binary.c_str()));
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(binary.c_str(), argv.data());
        ::_exit(127);
    }
    int status = 0;
    if (pid > 0 && ::waitpid(pid, &status, 0) == pid && WIFEXITED(status)) {
        run.rc = WEXITSTATUS(status);
    }
    ::close(out_fd);
    ::close(err_fd);
    auto slurp = [](const char* path) {
        std::ifstream in(path, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    };
    run.out = slurp(out_path);
    run.err = slurp(err_path);
    ::unlink(out_path);
    ::unlink(err_path);
    return run;
}

}  // namespace plumb::bench::test
