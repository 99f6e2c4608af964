// A campaign for the study protocol (DESIGN.md §6): its YAML file, and its expansion into a
// deterministic job list (layout x sequence x modifier x repeat).
#pragma once

#include <cstddef>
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

// `s` as one POSIX shell word: unchanged when it is plain, else in single quotes.
std::string shell_quote(const std::string& s);

// Shell-quoted command line of a job (for logs, dry runs and Slurm).
std::string job_command_line(const std::string& binary, const StudyJob& job);

}  // namespace plumb::bench
