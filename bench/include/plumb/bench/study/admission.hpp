// Admission of a campaign's runs: hashes, paired frame counts, host sleep and the structural
// audits (removed states, gravity norm and initial direction) before any statistics.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "plumb/bench/study/campaign.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::bench {

struct AdmissionCheck {
    std::string name;    // "binary_hash", "frame_counts", "host_sleep", ...
    std::string status;  // "pass", "fail", "not audited"
    std::string detail;
};

struct AdmittedRun {
    std::string id;
    std::string sequence;
    std::string modifier;
    std::string layout;
    int repeat = 0;
    std::string outcome;  // "ok", "R", "A", ... kept and shown
    bool admitted = false;
    std::vector<std::string> reasons;  // why not admitted
    bool has_eval = false;
    double ate_rmse_m = 0.0;
    double rmse_z_m = 0.0;
};

struct Admission {
    std::vector<AdmissionCheck> checks;
    std::vector<AdmittedRun> runs;                // job order
    std::map<std::string, std::size_t> outcomes;  // over all runs with a manifest
    std::size_t missing = 0;                      // jobs without a manifest
    bool admitted = false;                        // every check passed or was not audited
};

// Reads RESULTS/jobs.csv, every job's manifest.json, job.json and scans.csv, and the configs
// they name. Errors only when jobs.csv is unreadable.
io::Expected<Admission> admit_campaign(const Campaign& campaign, const std::string& results_dir);
std::string admission_json(const Admission& admission);

}  // namespace plumb::bench
