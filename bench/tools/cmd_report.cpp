// `plumb report RESULTS [--out REPORT.md | --out DIR]`: a campaign's Markdown report (the
// study's tables) with its data files and PNG plots (DESIGN.md §6). `plumb study report` is an
// alias.
#include <cstdio>
#include <string>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/study/report.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb report RESULTS [--out REPORT.md | --out DIR] [--no-plots] [--script report.py]\n"
    "                            [--python PYTHON]\n"
    "\n"
    "Reads a campaign results directory (jobs.csv, each run's manifest.json, scans.csv and\n"
    "trajectory.tum) and writes a Markdown report: admission, the nominal factorial (each layout\n"
    "against the baseline, TOST at 5% and 2% on ATE and RMSE_z, the g x b_a interaction with\n"
    "Wilcoxon), the correction-regime boundary (each layout per dropout gap length), the\n"
    "direction-factor effects, every modifier's cell, declared contrasts and the runtime audit.\n"
    "Outcomes R and A are counted in every table, never dropped.\n"
    "\n"
    "options:\n"
    "  --out REPORT.md   the Markdown file; data and plots go to REPORT_files/ beside it\n"
    "  --out DIR         a directory for report.md, data and plots (default RESULTS/report)\n"
    "  --no-plots        tables and data only\n"
    "  --script PATH     the plot script (default bench/scripts/report.py of the source tree)\n"
    "  --python PATH     interpreter with matplotlib (default /usr/bin/python3)\n";

}  // namespace

int cmd_report(int argc, char** argv) {
    std::string dir, out;
    ReportOptions opt;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        }
        if (a == "--out" || a == "--script" || a == "--python") {
            if (i + 1 >= argc || argv[i + 1][0] == '\0') {
                std::fprintf(stderr, "plumb report: %s needs a value\n\n%s", a.c_str(), kUsage);
                return 2;
            }
            const std::string v = argv[++i];
            if (a == "--out") out = v;
            if (a == "--script") opt.script = v;
            if (a == "--python") opt.python = v;
            continue;
        }
        if (a == "--no-plots") {
            opt.plots = false;
            continue;
        }
        if (a.empty() || a[0] == '-' || !dir.empty()) {
            std::fprintf(stderr, "plumb report: unexpected '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        }
        dir = a;
    }
    if (dir.empty()) {
        std::fprintf(stderr, "plumb report: RESULTS is required\n\n%s", kUsage);
        return 2;
    }
    const bool md_file = out.size() > 3 && out.compare(out.size() - 3, 3, ".md") == 0;
    (md_file ? opt.markdown_path : opt.out_dir) = out;
    auto r = write_report(dir, opt);
    if (!r) {
        std::fprintf(stderr, "plumb report: %s\n", r.error().c_str());
        return 1;
    }
    std::printf("written %s\n", r->markdown_path.c_str());
    for (const auto& p : r->plots) std::printf("written %s\n", p.c_str());
    if (!r->plot_message.empty()) std::printf("%s\n", r->plot_message.c_str());
    return 0;
}

}  // namespace plumb::bench
