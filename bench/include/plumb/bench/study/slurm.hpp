// Campaigns on a Slurm cluster (DESIGN.md §6): the plan a submission writes into RESULTS, the
// job array script, the array task that runs jobs on a node, gathering the tasks' records into
// jobs.csv, and the list of jobs a resubmission runs again.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "plumb/bench/study/campaign.hpp"
#include "plumb/bench/study/run.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::bench {

// #SBATCH options; empty (or 0) leaves Slurm's default.
struct SlurmOptions {
    std::string partition;
    std::string account;
    std::string time;       // --time, e.g. "30:00" or "1-00:00:00"
    std::string mem;        // --mem per node, e.g. "2G"
    int cpus_per_task = 0;  // 0: 1 for parallel campaigns, the whole node (exclusive) for serial
    int workers = 0;        // array throttle %N (parallel); 0: the campaign's workers
};

// Everything an array task and `plumb study gather|resubmit` need, fixed when the script is
// written: RESULTS/plan.json. Every path in it is absolute.
struct StudyPlan {
    std::string campaign;   // the campaign's name
    std::string origin;     // the campaign file it came from
    bool serial = false;    // timing campaign: one exclusive node, jobs in order, timing lock
    std::string lock_path;  // serial: the timing lock, on the node
    int workers = 1;        // the campaign's own
    std::string binary;     // the plumb executable the tasks run
    std::string root;       // --chdir: the directory the campaign was expanded in
    std::string results;    // RESULTS
    SlurmOptions slurm;
    std::vector<StudyJob> jobs;  // in job order; job.index is its array index
};

// The plan for these jobs: bags, configs, ground truth, output and binary made absolute
// against the working directory. Errors for paths Slurm's #SBATCH lines cannot carry.
io::Expected<StudyPlan> make_study_plan(const Campaign& campaign, const std::vector<StudyJob>& jobs,
                                        const std::string& binary, const SlurmOptions& slurm);

// RESULTS/, RESULTS/slurm/ (the array's log folder), RESULTS/campaign.yaml (a copy, for the
// report) and RESULTS/plan.json, written before anything is submitted.
io::Status write_study_plan(const StudyPlan& plan);
io::Expected<StudyPlan> read_study_plan(const std::string& results_dir);

// The jobs that have no readable manifest (never ran, failed, cancelled, killed), in order.
std::vector<std::size_t> unfinished_jobs(const StudyPlan& plan);

// "0-3,7,9-10" from sorted indices, and back (with the job count as the bound).
std::string index_ranges(const std::vector<std::size_t>& indices);
io::Expected<std::vector<std::size_t>> parse_index_ranges(const std::string& text,
                                                          std::size_t count);

// The sbatch script over `indices`: a job array (parallel, throttled to the workers) or, for a
// serial campaign, one exclusive single-node job that runs them in order under the timing
// lock. Each task runs `plumb study task RESULTS INDICES`.
std::string slurm_script(const StudyPlan& plan, const std::vector<std::size_t>& indices);

struct StudyTaskSummary {
    std::size_t ran = 0;
    std::size_t skipped = 0;  // manifest already there
    std::size_t failed = 0;
};

// `plumb study task`: runs the plan's jobs `indices` one after another on this node. Each job
// writes RESULTS/<id>/job.json atomically ("running" with its pid, then "ran" or "failed" with
// the first error line), logs into RESULTS/<id>/replay.<attempt>.log (one per attempt, never
// overwritten), and skips when its manifest is there. Serial plans hold the timing lock.
io::Expected<StudyTaskSummary> run_study_tasks(const StudyPlan& plan,
                                               const std::vector<std::size_t>& indices,
                                               bool quiet = false);

struct StudyGather {
    std::vector<JobRecord> jobs;  // in job order
    std::size_t done = 0;         // with a manifest
    std::size_t failed = 0;       // ran (or started) and left no manifest
    std::size_t missing = 0;      // never started (pending, cancelled before it ran)
};

// `plumb study gather`: RESULTS/jobs.csv from the tasks' job.json records and manifests, as
// the local runner writes it, without running anything. A job whose record says "running"
// but has no manifest was cancelled or killed: failed, its reason from the array's log.
io::Expected<StudyGather> gather_study(const StudyPlan& plan);

}  // namespace plumb::bench
