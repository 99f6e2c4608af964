// The campaign's Markdown report with its tables, data files and plots.
#pragma once

#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::bench {

// `plumb report RESULTS [--out REPORT.md]` (and its alias `plumb study report`): the Markdown
// report with the study's tables (nominal factorial, correction-regime boundary under
// dropouts, direction-factor effects, declared contrasts, runtime audit) and its data and
// plots: effects.csv/png (paired effects with 90% CIs), runs.csv, ape/<id>.csv (per-pose
// errors, same association and alignment as the metrics), gravity/<id>.csv (angle of g from its
// initial direction per scan), gaps.csv (LiDAR gaps: no scans), ape_<modifier>.png and
// gravity_<modifier>.png (one panel per sequence, gaps shaded), ate_ratios.png and
// runtime_shares.png.
struct ReportOptions {
    std::string out_dir;        // data and plots; default RESULTS/report, or REPORT_files next to
                                // markdown_path when only that is given
    std::string markdown_path;  // default out_dir/report.md
    std::string python = "/usr/bin/python3";
    std::string script;  // bench/scripts/report.py (default: next to the source tree)
    bool plots = true;
};

struct ReportSummary {
    std::string markdown_path;
    std::vector<std::string> plots;
    std::string plot_message;  // why plots are missing, when they are
};

io::Expected<ReportSummary> write_report(const std::string& results_dir,
                                         const ReportOptions& options);

}  // namespace plumb::bench
