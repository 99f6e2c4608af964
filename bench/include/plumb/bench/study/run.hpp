// Running a campaign: each job is one `plumb replay` subprocess writing RESULTS/<job-id>/, and
// RESULTS/jobs.csv records them all (read back by the admission, the audit and the report).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "plumb/bench/study/campaign.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::bench {

// What happened to one job in this or an earlier invocation.
struct JobRecord {
    std::string id;
    std::string status;  // "ran", "skipped" (manifest already there), "failed", "dry-run"
    int exit_code = 0;
    double wall_s = 0.0;
    double sleep_growth_s = 0.0;  // growth of CLOCK_BOOTTIME - CLOCK_MONOTONIC over the job
    bool sleep_known = false;     // false for a manifest no runner of ours produced
    std::string host;             // the node the job ran on
    std::string attempt;          // Slurm: "slurm-<array job>_<task>" or "slurm-<job>"
    std::string log;              // the job's log, relative to RESULTS/<id>/
    std::string first_error;      // failed: the first error line of its log (or how it ended)
    long pid = 0;                 // while "running": the replay process
};

struct StudyRunOptions {
    std::string binary;  // the `plumb` executable (default: /proc/self/exe)
    int workers = 0;     // 0: the campaign's
    bool dry_run = false;
    bool lock_wait = true;  // serial mode: wait for the timing lock (false: fail when held)
    bool quiet = false;
};

struct StudyRunSummary {
    std::vector<JobRecord> jobs;  // in job order
    std::size_t ran = 0;
    std::size_t skipped = 0;
    std::size_t failed = 0;
    double wall_s = 0.0;
};

// Runs (or, dry, lists) the jobs; writes RESULTS/campaign.yaml (a copy), RESULTS/<id>/job.json,
// RESULTS/<id>/replay.log and RESULTS/jobs.csv. A job whose manifest exists is skipped. Errors
// only for the results directory or the lock; a failing job is counted, not fatal.
io::Expected<StudyRunSummary> run_campaign(const Campaign& campaign,
                                           const std::vector<StudyJob>& jobs,
                                           const StudyRunOptions& options);

// One row of RESULTS/jobs.csv.
struct JobsCsvRow {
    std::string id, sequence, modifier, layout, status, outcome, dir;
    int repeat = 0;
    int exit_code = 0;
    double wall_s = 0.0;
    double sleep_growth_s = 0.0;
    bool sleep_known = false;
};
io::Expected<std::vector<JobsCsvRow>> read_jobs_csv(const std::string& path);

}  // namespace plumb::bench
