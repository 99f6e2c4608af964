// Campaigns for the study protocol (DESIGN.md §6): a YAML campaign file expands into a
// deterministic job list (layout x sequence x modifier x repeat); each job is one `plumb replay`
// subprocess writing RESULTS/<job-id>/. Then admission (hashes, paired frame counts, host sleep,
// structural audits), the runtime audit over scans.csv, and the Markdown report.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::bench {

// One recorded or simulated sequence: a bag, its TUM ground truth (may be empty) and the plumb
// config it is replayed with.
struct StudySequence {
    std::string name;
    std::string bag;
    std::string gt;
    std::string config;
};

// A named set of replay flags ("dropout_3_20" = {"--dropout", "3/20"}); "clean" has none.
struct StudyModifier {
    std::string name;
    std::vector<std::string> args;
};

// A report contrast within one layout: treatment cell against baseline cell (modifier names),
// per sequence. With a control pair, the report also tests the difference of differences
// I = (treatment - baseline) - (control_treatment - control_baseline) in metres (Wilcoxon).
struct StudyContrast {
    std::string name;
    std::string baseline;
    std::string treatment;
    std::string control_baseline;   // empty: no interaction
    std::string control_treatment;  // empty: no interaction
    int line = 0;
};

enum class StudyMode { kParallel, kSerial };
// Serial A/B timing: grouped runs the layouts of a cell in campaign order; alternating reverses
// the layout order on every other repeat (A B, B A, ...) so drift in the host hits both.
enum class StudyOrder { kGrouped, kAlternating };

struct Campaign {
    std::string path;                       // the campaign file
    std::string name;                       // "factorial"
    std::string output;                     // results directory
    std::string suite;                      // directory with suite.csv, or empty
    std::vector<std::string> suite_filter;  // suite sequence names to keep (empty: all)
    std::vector<StudySequence> sequences;   // explicit ones, then the suite's at expansion
    std::vector<std::string> layouts;
    std::vector<StudyModifier> modifiers;  // in file order
    std::vector<std::string> replay_args;  // for every job, e.g. {"--no-timing"}
    std::vector<StudyContrast> contrasts;
    std::string baseline_layout = "online";
    int repeats = 1;
    int workers = 1;
    StudyMode mode = StudyMode::kParallel;
    StudyOrder order = StudyOrder::kGrouped;
    std::string lock_path = "/tmp/plumb-study-timing.lock";  // serial mode only
    double sleep_limit_s = 1.0;  // admission: BOOTTIME - MONOTONIC may grow this much per job
    double gravity_tolerance_mps2 = 1e-3;          // admission: | |g| - configured |
    double gravity_direction_tolerance_deg = 0.1;  // admission: g0 of paired runs
};

// Parses and validates a campaign's text. Errors read "ORIGIN:LINE: error: KEY: message" like
// the config loader's. Paths are kept as written; files are checked by expand_campaign.
// `--set KEY=VALUE` keys must be config keys of this binary unless check_config_keys is false
// (the report reads a finished campaign's copy, whose keys the binary that ran it checked).
io::Expected<Campaign> parse_campaign(const std::string& yaml_text, const std::string& origin,
                                      bool check_config_keys = true);
io::Expected<Campaign> load_campaign(const std::string& path, bool check_config_keys = true);

struct StudyJob {
    std::string id;  // "<sequence>__<modifier>__<layout>__r<repeat>", stable under resume
    std::size_t index = 0;
    StudySequence sequence;
    std::string modifier;
    std::string layout;
    int repeat = 0;
    std::string out_dir;            // RESULTS/<id>
    std::vector<std::string> args;  // after the binary: {"replay", bag, "--config", ...}
};

// The suite's sequences (from SUITE/suite.csv: name,bag,gt,...,config; bag and gt relative to
// SUITE, config relative to the working directory) joined to the explicit ones, then the jobs
// in a fixed order: layout x sequence x modifier x repeat (grouped), or for alternating order
// sequence x modifier x repeat x layouts (reversed on odd repeats). Missing bags/configs and
// duplicate sequence names are errors.
io::Expected<std::vector<StudyJob>> expand_campaign(const Campaign& campaign);

// Shell-quoted command line of a job (for logs, dry runs and Slurm).
std::string job_command_line(const std::string& binary, const StudyJob& job);

// What happened to one job in this or an earlier invocation.
struct JobRecord {
    std::string id;
    std::string status;  // "ran", "skipped" (manifest already there), "failed", "dry-run"
    int exit_code = 0;
    double wall_s = 0.0;
    double sleep_growth_s = 0.0;  // growth of CLOCK_BOOTTIME - CLOCK_MONOTONIC over the job
    bool sleep_known = false;     // false for a manifest no runner of ours produced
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

// Slurm job array script: one array task per job, the same command lines; serial campaigns
// ask for exclusive nodes and one task at a time.
std::string slurm_script(const Campaign& campaign, const std::vector<StudyJob>& jobs,
                         const std::string& binary);

// ---- Admission ----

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

// ---- Runtime audit ----

struct RunTiming {
    std::string id, sequence, modifier, layout;
    int repeat = 0;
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
    std::size_t pairs_a_first = 0;  // serial order of the pairs: A B
    std::size_t pairs_b_first = 0;  // and B A (alternating order gives both)
};

constexpr std::size_t kRuntimeSkipScans = 100;

// Reads every job's scans.csv; A and B default to the first two layouts seen.
io::Expected<RuntimeAudit> runtime_audit(const std::string& results_dir,
                                         const std::string& layout_a = "",
                                         const std::string& layout_b = "");

// ---- Report ----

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
