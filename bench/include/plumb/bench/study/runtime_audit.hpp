// The runtime audit over every job's scans.csv timing columns, with serial A/B pairs.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::bench {

struct RunTiming {
    std::string id, sequence, modifier, layout;
    int repeat = 0;
    std::string host;       // the node it ran on (job.json), "" when unrecorded
    std::size_t scans = 0;  // corrected scans after the first kRuntimeSkipScans
    double core_ms_median = 0.0;
    double match_ms_median = 0.0;
    double jacobian_ms_median = 0.0;
    double algebra_ms_median = 0.0;
    double match_share = 0.0;    // sum(match) / sum(core)
    double algebra_share = 0.0;  // sum(algebra) / sum(core)
};

struct RuntimePair {
    std::string sequence, modifier;
    int repeat = 0;
    std::string first_layout;  // the layout whose run came first in jobs.csv (A B or B A)
    double a_core_ms = 0.0, b_core_ms = 0.0;        // run medians
    double a_algebra_ms = 0.0, b_algebra_ms = 0.0;  // run medians
    bool same_host = true;                          // both runs on one node
    double core_diff_ms = 0.0;                      // B - A of the run medians
    double algebra_diff_ms = 0.0;                   // B - A of the run medians
};

struct RuntimeAudit {
    std::string layout_a, layout_b;
    std::vector<RunTiming> runs;
    std::vector<RuntimePair> pairs;
    std::vector<std::string> skipped;  // "id: reason"
    double core_diff_median_ms = 0.0;
    double core_diff_median_pct = 0.0;  // of the median of A's core medians
    double algebra_diff_median_ms = 0.0;
    double algebra_diff_median_pct = 0.0;
    std::size_t pairs_a_first = 0;       // serial order of the pairs: A B
    std::size_t pairs_b_first = 0;       // and B A (alternating order gives both)
    std::vector<std::string> hosts;      // the nodes the timed runs ran on, first seen first
    std::size_t pairs_across_hosts = 0;  // pairs whose A and B ran on different nodes
};

constexpr std::size_t kRuntimeSkipScans = 100;

// Reads every job's scans.csv; A and B default to the first two layouts seen.
io::Expected<RuntimeAudit> runtime_audit(const std::string& results_dir,
                                         const std::string& layout_a = "",
                                         const std::string& layout_b = "");

}  // namespace plumb::bench
