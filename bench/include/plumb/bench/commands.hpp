// Subcommands of the `plumb` tool. Each takes the arguments after its name and returns the
// process exit code (0 ok, 1 failure, 2 usage error).
#pragma once

namespace plumb::bench {

int cmd_sim(int argc, char** argv);
int cmd_replay(int argc, char** argv);
int cmd_eval(int argc, char** argv);
int cmd_play(int argc, char** argv);    // a bag onto DDS with its original timing
int cmd_echo(int argc, char** argv);    // odometry or health samples from DDS, printed
int cmd_stats(int argc, char** argv);   // paired statistics (TOST, Wilcoxon) over results
int cmd_study(int argc, char** argv);   // campaigns: run, admission, runtime audit, report
int cmd_report(int argc, char** argv);  // a campaign's Markdown report with tables and plots
int cmd_bag(int argc, char** argv);     // `bag info`: storage, times, topics of any recording

}  // namespace plumb::bench
