// The pieces write_report() (report.cpp) assembles: the table cells (report_cells.cpp), the
// accuracy sections (report_accuracy.cpp), the runtime section (report_runtime.cpp) and the
// per-run traces for the plots (report_traces.cpp). Private to plumb_bench_study.
#pragma once

#include <cstddef>
#include <fstream>
#include <limits>
#include <map>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "plumb/bench/stats.hpp"
#include "plumb/bench/study/admission.hpp"
#include "plumb/bench/study/campaign.hpp"

namespace plumb::bench::report {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr const char* kFactorEnabled = "estimator.direction_factor.enabled=true";
inline constexpr const char* kFactorSigma = "estimator.direction_factor.sigma_deg=";
inline constexpr const char* kTostHeader =
    "| treatment | metric | margin | n | mean effect | 90% CI | p (TOST) | verdict | median | "
    "range | mean diff | diff range |\n"
    "|---|---|---:|---:|---:|---|---:|---|---:|---|---:|---|\n";
inline constexpr const char* kInteractionHeader =
    "| interaction | metric | n | median I | mean I | test |\n|---|---|---:|---:|---:|---|\n";

// ---- Formatting ----

std::string fmt(const char* f, double x);  // one printf-formatted number
std::string pct(double x);                 // "+1.23%"
std::string p_text(double p);              // "<1e-4" or "0.0123"
std::string join(const std::vector<std::string>& v, const char* sep);

// ---- What each modifier does, read from its replay flags ----

struct ModifierInfo {
    std::string name;
    bool known = false;     // its flags are known (the results have a campaign copy)
    std::string args_text;  // as written, for the headings
    bool has_dropout = false;
    double gap_s = 0.0;
    double period_s = 0.0;
    bool factor_on = false;
    std::string sigma_deg = "default";  // sigma_deg as written
    // The flags without the dropout and without the direction factor: modifiers that agree
    // here differ only in those, so they are compared with each other.
    std::string rest_no_dropout;
    std::string rest_no_factor;  // without the direction-factor flags only
};

ModifierInfo modifier_info(const StudyModifier& m);

// ---- Paired effects of a treatment cell against a baseline cell ----

// A run whose metrics enter the pairs: admitted, scored, outcome ok or A (kept, counted).
bool accuracy_run(const AdmittedRun& r);
double metric_of(const AdmittedRun& r, CampaignMetric m);

struct Effect {
    std::size_t n = 0;
    bool has_tost = false;
    TostResult tost;
    double single_pct = kNaN;     // n == 1: the one ratio, as a percent change
    double single_diff_m = kNaN;  // n == 1: the one difference
    std::string why;              // n == 0, or why TOST failed
};

// Paired by sequence (median over repeats of a cell), like campaign_stats, but an n of 1 still
// shows its one ratio: the boundary table has one sequence per motion class.
Effect paired_effect(const std::vector<const AdmittedRun*>& baseline,
                     const std::vector<const AdmittedRun*>& treatment, CampaignMetric metric,
                     double margin);
// "mean | 90% CI | p | verdict": four table cells.
std::string effect_cells(const Effect& e);

// Whether the effect lies inside the margin: TOST when n >= 2, the one ratio when n == 1.
enum class Within { kYes, kNo, kUnknown };
Within within_margin(const Effect& e, double margin);

std::string outcome_counts(const std::vector<const AdmittedRun*>& runs);
std::string outcome_table(const std::vector<const AdmittedRun*>& runs,
                          const std::vector<std::string>& layouts);
std::string tost_row(const std::string& label, CampaignMetric metric, double margin, std::size_t n,
                     const TostResult* t, const std::string& why);
std::string tost_rows(const CampaignStats& st, double margin);
std::string interaction_rows(const std::vector<CampaignInteraction>& ins, const char* what);
RunRecord record_of(const AdmittedRun& r, const std::string& as_layout);

// effects.csv: the 5% rows of every table, for the paired-effects plot.
struct EffectsCsv {
    std::ofstream out;
    void add(const std::string& section, const std::string& label, CampaignMetric metric,
             const Effect& e);
};

// Sequence class for the boundary table: the motion in front of the suite's names
// ("vehicle_urban_vlp16_static" -> "vehicle").
std::string sequence_class(const std::string& sequence);

// ---- What the report is drawn from ----

struct ReportInputs {
    std::string results_dir;
    Campaign campaign;  // the runner's campaign.yaml copy, else empty
    Admission adm;
    std::vector<std::string> layouts;          // campaign order, then any only jobs.csv names
    std::vector<std::string> modifiers;        // likewise
    std::string baseline;                      // the campaign's baseline layout
    std::map<std::string, ModifierInfo> info;  // of every modifier

    const ModifierInfo& mod(const std::string& m) const { return info.at(m); }
    // Runs of one (modifier, layout) cell.
    std::vector<const AdmittedRun*> cell(const std::string& modifier,
                                         const std::string& layout) const;
};

// The runs of one sequence class ("" keeps all).
std::vector<const AdmittedRun*> of_class(const std::vector<const AdmittedRun*>& runs,
                                         const std::string& cls);

// ---- Sections, in the report's order ----

// (a) the nominal factorial and every modifier's cell; writes ate_ratios.csv.
void write_modifier_sections(const ReportInputs& in, const std::string& out_dir,
                             EffectsCsv* effects, std::ostream& md);
// (b) the correction-regime boundary: each layout against the baseline per dropout gap length.
void write_boundary_section(const ReportInputs& in, std::ostream& md);
// (c) the direction factor: each sigma against the same cell without the factor.
void write_direction_factor_section(const ReportInputs& in, EffectsCsv* effects, std::ostream& md);
// The campaign's declared contrasts, within each layout.
void write_contrast_sections(const ReportInputs& in, EffectsCsv* effects, std::ostream& md);
// The runtime audit, when the runs kept their timing columns; writes runtime.csv.
void write_runtime_section(const std::string& results_dir, const std::string& out_dir,
                           std::ostream& md);

// Per-run traces for the plots (ape/, gravity/, runs.csv, gaps.csv); the runs without one are
// listed in *no_ape and *no_gravity with the reason.
void write_run_traces(const ReportInputs& in, const std::string& out_dir,
                      std::vector<std::string>* no_ape, std::vector<std::string>* no_gravity);

}  // namespace plumb::bench::report
