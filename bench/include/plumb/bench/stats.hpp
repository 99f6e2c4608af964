// Paired statistics for the study protocol (DESIGN.md §6): TOST equivalence on paired log
// ratios, the Wilcoxon signed-rank test, the 2x2 factorial interaction, and the readers that
// feed them (a `sequence,value` CSV, a campaign results directory of run manifests). Used by
// `plumb stats`, the campaign runner and the report.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::bench {

// One metric value of one sequence (a row of a `sequence,value` CSV).
struct NamedValue {
    std::string sequence;
    double value = 0.0;
    int line = 0;  // 1-based line in its file, 0 when not read from a file
};

// A named column of values to pair with others, e.g. {"baseline", rows of A.csv}.
struct SampleSet {
    std::string label;
    std::vector<NamedValue> values;
};

// What a value must be to enter a pair: ratios need positive values, differences only finite.
enum class ValueRule { kFinite, kPositiveFinite };

// A value kept out of the pairs, and why ("non-finite", "not positive").
struct ExcludedValue {
    std::string sequence;
    std::string label;
    double value = 0.0;
    std::string reason;
};

// A sequence that some sets lack.
struct UnpairedSequence {
    std::string sequence;
    std::vector<std::string> missing_from;  // labels of the sets without it
};

// Sets joined by sequence name. Rows are in the order the sequences first appear in the first
// set (then in the later sets), so output follows the user's file.
struct PairedTable {
    std::vector<std::string> labels;
    std::vector<std::string> sequences;        // one per row
    std::vector<std::vector<double>> columns;  // columns[set][row]
    std::vector<UnpairedSequence> unpaired;    // present in some sets but not all
    std::vector<ExcludedValue> excluded;       // present in all sets, but a value failed rule
    std::size_t rows() const { return sequences.size(); }
};

// Joins `sets` by sequence. A sequence named twice within one set is an error (it would make
// the pairing ambiguous); values failing `rule` drop their row into `excluded`.
io::Expected<PairedTable> pair_by_sequence(const std::vector<SampleSet>& sets, ValueRule rule);

// Reads a `sequence,value` CSV: a header line `sequence,value`, then one row per sequence.
// Blank lines and lines starting with '#' are skipped; surrounding spaces and a CR are
// trimmed. "nan"/"inf" parse (and are later excluded with a reason); anything else that is
// not a number is an error naming the file and line.
io::Expected<std::vector<NamedValue>> parse_sequence_csv(const std::string& text,
                                                         const std::string& source_name);
io::Expected<std::vector<NamedValue>> read_sequence_csv(const std::string& path);

// Mean, spread and order statistics of a sample. sd uses n-1 (NaN when n < 2).
struct Summary {
    std::size_t n = 0;
    double mean = 0.0;
    double sd = 0.0;
    double median = 0.0;
    double min = 0.0;
    double max = 0.0;
};
Summary summarize(const std::vector<double>& x);

// Percent change for a log ratio: 100 (e^x - 1).
double log_ratio_to_pct(double log_ratio);

struct TostOptions {
    double margin = 0.05;    // equivalence margin m: bounds ln(1/(1+m)) and ln(1+m)
    double ci_level = 0.90;  // two-sided level of the reported CI (TOST at alpha = (1-level)/2)
};

// TOST on d_i = ln(B_i / A_i): two one-sided t-tests on mean(d) with n-1 degrees of freedom,
// H0_lower: mean <= ln(1/(1+m)) and H0_upper: mean >= ln(1+m). p = max(p_lower, p_upper);
// equivalence at level alpha when p < alpha, which matches the (1 - 2 alpha) CI lying inside
// the bounds.
struct TostResult {
    std::size_t n = 0;
    double margin = 0.0;
    double ci_level = 0.0;
    double bound_lower_log = 0.0;
    double bound_upper_log = 0.0;
    Summary log_ratio;  // of d_i
    double se_log = 0.0;
    double dof = 0.0;
    double t_lower = 0.0;  // (mean - bound_lower) / se
    double t_upper = 0.0;  // (mean - bound_upper) / se
    double p_lower = 1.0;  // P(T >= t_lower): small when the mean is clearly above the lower bound
    double p_upper = 1.0;  // P(T <= t_upper): small when the mean is clearly below the upper bound
    double p = 1.0;
    bool equivalent = false;  // p < (1 - ci_level) / 2
    // Back-transformed: 100 (e^x - 1) of mean(d), of the CI ends, and of the median/min/max d_i.
    double mean_effect_pct = 0.0;
    double ci_lo_pct = 0.0;
    double ci_hi_pct = 0.0;
    double median_effect_pct = 0.0;
    double min_effect_pct = 0.0;
    double max_effect_pct = 0.0;
    // Absolute differences B_i - A_i in the metric's unit (metres for ATE and RMSE_z).
    Summary diff_m;
};

// a[i], b[i] are a pair (same sequence); all values positive and finite, n >= 2, margin > 0,
// 0 < ci_level < 1. Otherwise an error saying which.
io::Expected<TostResult> tost_log_ratio(const std::vector<double>& a, const std::vector<double>& b,
                                        const TostOptions& options = {});

enum class WilcoxonMethod { kExact, kNormal };
const char* to_string(WilcoxonMethod method);

struct WilcoxonOptions {
    // Exact null distribution up to this many nonzero differences, normal approximation above.
    // At most kWilcoxonExactLimit.
    std::size_t exact_max_n = 25;
    bool continuity_correction = true;  // normal approximation only
};
constexpr std::size_t kWilcoxonExactLimit = 60;

// Two-sided Wilcoxon signed-rank test of "d is symmetric about zero". Zero differences are
// dropped before ranking (scipy's default zero_method "wilcox"); tied |d| get their mean rank.
// Exact: the distribution of W+ over all 2^n sign assignments of the observed (mid)ranks, so
// ties are handled exactly (for untied data this is the classic table); p = min(1, 2 min(
// P(W+ <= w), P(W+ >= w))). Normal: mean n(n+1)/4, variance (n(n+1)(2n+1) - sum t(t^2-1)/2)/24
// over tie groups of size t, T = min(W+, W-), z = (T - mean - 0.5 sign(T - mean)) / sd with the
// continuity correction, p = 2 Phi(-|z|).
struct WilcoxonResult {
    std::size_t n_total = 0;     // differences given
    std::size_t n_zero = 0;      // dropped as zero
    std::size_t n = 0;           // ranked
    std::size_t tie_groups = 0;  // groups of equal |d| with two or more members
    bool ties = false;
    WilcoxonMethod method = WilcoxonMethod::kExact;
    double w_plus = 0.0;     // sum of the ranks of positive differences
    double w_minus = 0.0;    // sum of the ranks of negative differences
    double statistic = 0.0;  // min(w_plus, w_minus), as scipy reports it
    double z = 0.0;          // normal approximation only (0 for exact)
    double p = 1.0;          // two-sided
    Summary d;               // of all given differences, zeros included
};

// Errors: a non-finite difference, or nothing left after dropping zeros.
io::Expected<WilcoxonResult> wilcoxon_signed_rank(const std::vector<double>& d,
                                                  const WilcoxonOptions& options = {});

// The 2x2 layout factorial per sequence: Delta(x) = x - Online, and
// I = Delta(g,ba) - Delta(g) - Delta(ba) = FixG+Ba - FixG - FixBa + Online, in the metric's
// unit. I > 0 means fixing both costs more than the two single fixes add up to.
struct InteractionResult {
    std::vector<std::string> sequences;
    std::vector<double> interaction;  // I per sequence, same order
    Summary interaction_summary;
    Summary delta_g;          // FixG - Online
    Summary delta_ba;         // FixBa - Online
    Summary delta_gba;        // FixG+Ba - Online
    WilcoxonResult wilcoxon;  // of I against zero
};

// The four vectors are aligned (same sequence at each index); n >= 2.
io::Expected<InteractionResult> factorial_interaction(const std::vector<std::string>& sequences,
                                                      const std::vector<double>& online,
                                                      const std::vector<double>& fix_g,
                                                      const std::vector<double>& fix_ba,
                                                      const std::vector<double>& fix_g_ba,
                                                      const WilcoxonOptions& options = {});

// ---- Campaign results directory (`plumb stats DIR`) ----

// One run's manifest.json, as far as the statistics need it.
struct RunRecord {
    std::string path;      // of the manifest
    std::string sequence;  // manifest "sequence", else the stem of "input"
    std::string layout;    // manifest "layout"
    std::string outcome;   // manifest "outcome": "ok", "R" reset, "A" path-length anomaly, ...
    bool has_eval = false;
    double ate_rmse_m = 0.0;
    double rmse_z_m = 0.0;
};

// A manifest that could not be used, and why.
struct UnreadableRun {
    std::string path;
    std::string reason;
};

struct CampaignRuns {
    std::vector<RunRecord> runs;  // sorted by path
    std::vector<UnreadableRun> unreadable;
};

// Reads one manifest.json's text. Errors name what is missing.
io::Expected<RunRecord> parse_run_manifest(const std::string& text, const std::string& path);
// Every manifest.json under dir (recursively), in path order. An unreadable or incomplete
// manifest is listed, not fatal; a missing directory is an error.
io::Expected<CampaignRuns> scan_campaign(const std::string& dir);

enum class CampaignMetric { kAte, kRmseZ };
const char* to_string(CampaignMetric metric);

// How the runs of one layout fared.
struct LayoutCounts {
    std::size_t runs = 0;
    std::size_t resets = 0;  // outcome "R": a stability outcome, no accuracy value
    // Outcome "A" (estimated path length implausible against the reference): its metrics are
    // kept in the pairs, as the replay keeps them, and the count is shown.
    std::size_t arc_flagged = 0;
    // Other outcomes than "ok", "A" and "R", and "no_eval" for runs without metrics: not paired.
    std::map<std::string, std::size_t> other;
    std::size_t accuracy_runs = 0;  // runs whose metrics enter the pairs ("ok" and "A")
};

// One layout against the baseline for one metric.
struct CampaignComparison {
    std::string layout;
    CampaignMetric metric = CampaignMetric::kAte;
    std::vector<std::string> sequences;  // paired
    std::vector<UnpairedSequence> unpaired;
    std::vector<ExcludedValue> excluded;
    bool has_result = false;
    std::string why_not;  // when !has_result (e.g. fewer than 2 pairs)
    TostResult tost;
};

// The 2x2 factorial interaction over the layouts online, fix_g, fix_ba and fix_g_ba, for one
// metric, on the sequences all four have accuracy values for.
struct CampaignInteraction {
    CampaignMetric metric = CampaignMetric::kAte;
    std::vector<UnpairedSequence> unpaired;
    std::vector<ExcludedValue> excluded;
    bool has_result = false;
    std::string why_not;  // when !has_result
    InteractionResult result;
};

struct CampaignOptions {
    std::string baseline_layout = "online";
    TostOptions tost;
};

struct CampaignStats {
    std::string baseline_layout;
    std::map<std::string, LayoutCounts> counts;   // by layout
    std::vector<CampaignComparison> comparisons;  // layouts in name order, ATE then RMSE_z
    // ATE then RMSE_z, when all four factorial layouts have runs; empty otherwise.
    std::vector<CampaignInteraction> interactions;
    // (sequence, layout) cells with more than one accuracy run: the median is used.
    std::size_t repeated_cells = 0;
};

// Groups runs by sequence and layout (median over repeats of a cell), keeps resets and other
// failed outcomes out of the accuracy pairs while counting them (an "A" run stays in, counted),
// runs TOST for every layout against the baseline for ATE and RMSE_z, and the factorial
// interaction when all four layouts are there. Errors only when the baseline layout has no runs.
io::Expected<CampaignStats> campaign_stats(const std::vector<RunRecord>& runs,
                                           const CampaignOptions& options = {});

}  // namespace plumb::bench
