// `plumb`: the command-line tool (git style: `plumb <command> [args]`, `--help` on each).
#include <cstdio>
#include <cstring>

#include "plumb/bench/commands.hpp"

namespace {

struct Command {
    const char* name;
    int (*run)(int, char**);
    const char* summary;
};

constexpr Command kCommands[] = {
    {"sim", plumb::bench::cmd_sim, "simulate a sensor rig with ground truth into a bag"},
    {"replay", plumb::bench::cmd_replay, "run the estimator on a recorded stream"},
    {"eval", plumb::bench::cmd_eval, "score a trajectory against ground truth"},
    {"play", plumb::bench::cmd_play, "publish a bag onto DDS with its original timing"},
    {"echo", plumb::bench::cmd_echo, "print odometry or health samples from a DDS topic"},
    {"stats", plumb::bench::cmd_stats, "paired statistics: TOST, Wilcoxon signed-rank"},
    {"study", plumb::bench::cmd_study, "campaigns: run, admission, runtime audit, report"},
    {"report", plumb::bench::cmd_report, "a campaign's report: study tables and plots"},
    {"bag", plumb::bench::cmd_bag, "bag info: storage, duration, topics of a ROS1 or rosbag2 bag"},
};

void usage(std::FILE* out) {
    std::fprintf(out, "usage: plumb <command> [options]   (plumb <command> --help)\n\ncommands:\n");
    for (const auto& c : kCommands) std::fprintf(out, "  %-8s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    for (const auto& c : kCommands) {
        if (std::strcmp(argv[1], c.name) == 0) return c.run(argc - 1, argv + 1);
    }
    std::fprintf(stderr, "plumb: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
