// `plumb stats`: paired statistics over per-sequence results (DESIGN.md §6): TOST on log
// ratios, the Wilcoxon signed-rank test, the 2x2 factorial interaction, and a campaign
// results directory compared layout by layout against Online.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/stats.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb stats tost --baseline A.csv --treatment B.csv [--margin M] [--json]\n"
    "       plumb stats wilcoxon --a A.csv --b B.csv [--json]\n"
    "       plumb stats interaction --online O.csv --fixg G.csv --fixba B.csv --fixgba GB.csv\n"
    "       plumb stats DIR [--margin M] [--baseline-layout L] [--json]\n"
    "\n"
    "Paired statistics over per-sequence results. CSV files have the header 'sequence,value'\n"
    "and one row per sequence; rows are paired by sequence name. `plumb stats SUBCOMMAND\n"
    "--help` describes each; DIR is a campaign results directory of run manifests.\n";

constexpr const char* kTostUsage =
    "usage: plumb stats tost --baseline A.csv --treatment B.csv [options]\n"
    "\n"
    "TOST equivalence of B against A on paired log ratios d = ln(B/A): two one-sided t-tests\n"
    "(n-1 dof) of mean(d) against ln(1/(1+M)) and ln(1+M), p = the larger of the two; the 90%\n"
    "CI and the effects are back-transformed as 100(e^x - 1)%. Equivalent when p < 0.05.\n"
    "Values that are not positive and finite are listed and left out.\n"
    "\n"
    "options:\n"
    "  --baseline PATH   A, `sequence,value` CSV\n"
    "  --treatment PATH  B, `sequence,value` CSV\n"
    "  --margin M        equivalence margin as a fraction (default 0.05 = +-5%)\n"
    "  --intersect       pair the sequences both files have (default: a sequence in only one\n"
    "                    file is an error)\n"
    "  --json            print one JSON object instead of the table\n"
    "  --help            this text\n";

constexpr const char* kWilcoxonUsage =
    "usage: plumb stats wilcoxon --a A.csv --b B.csv [options]\n"
    "\n"
    "Two-sided Wilcoxon signed-rank test of the paired differences B - A. Zero differences\n"
    "are dropped (scipy's 'wilcox'), ties get mean ranks; exact null distribution for up to\n"
    "--exact-max-n nonzero differences (ties handled exactly), otherwise the normal\n"
    "approximation with tie and continuity correction.\n"
    "\n"
    "options:\n"
    "  --a PATH          A, `sequence,value` CSV\n"
    "  --b PATH          B, `sequence,value` CSV\n"
    "  --exact-max-n N   largest n for the exact distribution (default 25, at most 60)\n"
    "  --no-correction   normal approximation without the continuity correction\n"
    "  --intersect       pair the sequences both files have (default: mismatch is an error)\n"
    "  --json            print one JSON object instead of the table\n"
    "  --help            this text\n";

constexpr const char* kInteractionUsage =
    "usage: plumb stats interaction --online O.csv --fixg G.csv --fixba B.csv --fixgba GB.csv\n"
    "\n"
    "The 2x2 layout factorial per sequence: I = D(g,ba) - D(g) - D(ba) with D(x) = x - Online,\n"
    "in the metric's unit, tested against zero with the Wilcoxon signed-rank test (as\n"
    "`plumb stats wilcoxon`). I > 0: fixing both costs more than the single fixes add up to.\n"
    "\n"
    "options:\n"
    "  --online PATH, --fixg PATH, --fixba PATH, --fixgba PATH   `sequence,value` CSVs\n"
    "  --exact-max-n N   largest n for the exact distribution (default 25, at most 60)\n"
    "  --no-correction   normal approximation without the continuity correction\n"
    "  --intersect       use the sequences all four files have (default: mismatch is an error)\n"
    "  --json            print one JSON object instead of the table\n"
    "  --help            this text\n";

constexpr const char* kDirUsage =
    "usage: plumb stats DIR [options]\n"
    "\n"
    "Reads every manifest.json under DIR (sequence: the manifest's \"sequence\", else the\n"
    "stem of its \"input\"), groups runs by sequence and layout (the median over repeats of a\n"
    "cell), and prints the TOST of each layout against the baseline layout for ATE and RMSE_z,\n"
    "and the factorial interaction (Wilcoxon) when online, fix_g, fix_ba, fix_g_ba all ran.\n"
    "Runs with outcome \"R\" are resets: counted and shown, kept out of the accuracy pairs, as\n"
    "are other outcomes than \"ok\" and \"A\" and runs without metrics. \"A\" runs (path length\n"
    "implausible) keep their metrics in the pairs and are counted.\n"
    "\n"
    "options:\n"
    "  --margin M             equivalence margin as a fraction (default 0.05)\n"
    "  --baseline-layout L    layout the others are compared with (default online)\n"
    "  --json                 print one JSON object instead of the tables\n"
    "  --help                 this text\n";

struct Args {
    std::map<std::string, std::string> values;
    std::set<std::string> flags;
    std::vector<std::string> positional;
    bool help = false;
};

int usage_error(const char* usage, const std::string& message) {
    std::fprintf(stderr, "plumb stats: %s\n\n%s", message.c_str(), usage);
    return 2;
}

// argv[first..]: `--name value`, `--name=value`, boolean `--name`, and positionals.
int parse_args(int argc, char** argv, int first, const std::set<std::string>& value_flags,
               const std::set<std::string>& bool_flags, const char* usage, Args* args) {
    for (int i = first; i < argc; ++i) {
        std::string flag = argv[i];
        if (flag.rfind("--", 0) != 0) {
            args->positional.push_back(flag);
            continue;
        }
        std::string value;
        bool has_inline_value = false;
        if (const auto eq = flag.find('='); eq != std::string::npos) {
            value = flag.substr(eq + 1);
            flag = flag.substr(0, eq);
            has_inline_value = true;
        }
        if (flag == "--help") {
            args->help = true;
            return 0;
        }
        if (bool_flags.count(flag) != 0 && !has_inline_value) {
            args->flags.insert(flag);
            continue;
        }
        if (value_flags.count(flag) == 0)
            return usage_error(usage, "unknown option '" + flag + "'");
        if (!has_inline_value) {
            if (i + 1 >= argc) return usage_error(usage, flag + " needs a value");
            value = argv[++i];
        }
        args->values[flag] = value;
    }
    return 0;
}

// Checks that every required flag was given; 0 or the exit code.
int require(const Args& args, const std::vector<std::string>& names, const char* usage) {
    for (const auto& n : names) {
        if (args.values.count(n) == 0) return usage_error(usage, n + " is required");
    }
    return 0;
}

// The common start of the paired subcommands (tost, wilcoxon, interaction): flags, --help, no
// positional arguments, the required files. Returns -1 to go on, otherwise the exit code.
int parse_paired(int argc, char** argv, const std::set<std::string>& value_flags,
                 const std::set<std::string>& bool_flags, const std::vector<std::string>& required,
                 const char* usage, Args* args) {
    if (int rc = parse_args(argc, argv, 2, value_flags, bool_flags, usage, args); rc != 0) {
        return rc;
    }
    if (args->help) {
        std::fputs(usage, stdout);
        return 0;
    }
    if (!args->positional.empty()) {
        return usage_error(usage, "unexpected argument '" + args->positional[0] + "'");
    }
    if (int rc = require(*args, required, usage); rc != 0) return rc;
    return -1;
}

int parse_margin(const Args& args, const char* usage, double* margin) {
    const auto it = args.values.find("--margin");
    if (it == args.values.end()) return 0;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (end == it->second.c_str() || *end != '\0' || !(v > 0.0) || !(v < 10.0)) {
        return usage_error(usage, "--margin needs a fraction in (0, 10), got '" + it->second + "'");
    }
    *margin = v;
    return 0;
}

int parse_wilcoxon_options(const Args& args, const char* usage, WilcoxonOptions* options) {
    options->continuity_correction = args.flags.count("--no-correction") == 0;
    const auto it = args.values.find("--exact-max-n");
    if (it == args.values.end()) return 0;
    char* end = nullptr;
    const long v = std::strtol(it->second.c_str(), &end, 10);
    if (end == it->second.c_str() || *end != '\0' || v < 0 ||
        v > static_cast<long>(kWilcoxonExactLimit)) {
        return usage_error(usage, "--exact-max-n needs an integer in [0, " +
                                      std::to_string(kWilcoxonExactLimit) + "], got '" +
                                      it->second + "'");
    }
    options->exact_max_n = static_cast<std::size_t>(v);
    return 0;
}

// Reads the CSVs named by `flags` (label = flag without dashes) and pairs them. Prints the
// error and returns false when a file is bad, or when sequences do not match and `intersect`
// is off.
bool load_pairs(const Args& args, const std::vector<std::string>& flags, ValueRule rule,
                PairedTable* table) {
    std::vector<SampleSet> sets;
    for (const auto& flag : flags) {
        auto rows = read_sequence_csv(args.values.at(flag));
        if (!rows) {
            std::fprintf(stderr, "plumb stats: %s\n", rows.error().c_str());
            return false;
        }
        sets.push_back({flag.substr(2), std::move(*rows)});
    }
    auto paired = pair_by_sequence(sets, rule);
    if (!paired) {
        std::fprintf(stderr, "plumb stats: %s\n", paired.error().c_str());
        return false;
    }
    *table = std::move(*paired);
    const bool intersect = args.flags.count("--intersect") != 0;
    for (const auto& u : table->unpaired) {
        std::string missing;
        for (const auto& l : u.missing_from) missing += (missing.empty() ? "" : ", ") + l;
        std::fprintf(stderr, "plumb stats: %s: sequence '%s' is missing from %s\n",
                     intersect ? "note" : "error", u.sequence.c_str(), missing.c_str());
    }
    if (!table->unpaired.empty() && !intersect) {
        std::fprintf(stderr,
                     "plumb stats: %zu sequence(s) not in every file; fix the files or pass "
                     "--intersect to use the common ones\n",
                     table->unpaired.size());
        return false;
    }
    for (const auto& e : table->excluded) {
        std::fprintf(stderr, "plumb stats: note: sequence '%s' left out: %s value %g is %s\n",
                     e.sequence.c_str(), e.label.c_str(), e.value, e.reason.c_str());
    }
    return true;
}

void write_unpaired(JsonWriter& w, const std::vector<UnpairedSequence>& unpaired) {
    w.key("unpaired").begin_array();
    for (const auto& u : unpaired) {
        w.begin_object().field("sequence", u.sequence);
        w.key("missing_from").begin_array();
        for (const auto& l : u.missing_from) w.value(l);
        w.end_array().end_object();
    }
    w.end_array();
}

void write_excluded(JsonWriter& w, const std::vector<ExcludedValue>& excluded) {
    w.key("excluded").begin_array();
    for (const auto& e : excluded) {
        w.begin_object()
            .field("sequence", e.sequence)
            .field("set", e.label)
            .field("value", e.value)
            .field("reason", e.reason)
            .end_object();
    }
    w.end_array();
}

void write_summary(JsonWriter& w, const char* name, const Summary& s) {
    w.key(name).begin_object();
    w.field("mean", s.mean).field("median", s.median).field("min", s.min).field("max", s.max);
    w.field("sd", s.sd).end_object();
}

void write_tost_fields(JsonWriter& w, const TostResult& r) {
    w.field("n", r.n).field("margin", r.margin).field("mean_effect_pct", r.mean_effect_pct);
    w.key("ci90_pct").begin_array().value(r.ci_lo_pct).value(r.ci_hi_pct).end_array();
    w.field("p", r.p).field("p_lower", r.p_lower).field("p_upper", r.p_upper);
    w.field("equivalent", r.equivalent);
    w.field("t_lower", r.t_lower).field("t_upper", r.t_upper).field("dof", r.dof);
    w.key("bounds_log").begin_array().value(r.bound_lower_log).value(r.bound_upper_log).end_array();
    w.field("mean_log_ratio", r.log_ratio.mean).field("sd_log_ratio", r.log_ratio.sd);
    w.field("median_effect_pct", r.median_effect_pct);
    w.key("range_effect_pct").begin_array().value(r.min_effect_pct).value(r.max_effect_pct);
    w.end_array();
    write_summary(w, "diff", r.diff_m);
}

void write_wilcoxon_fields(JsonWriter& w, const WilcoxonResult& r) {
    w.field("n_total", r.n_total).field("n_zero", r.n_zero).field("n", r.n);
    w.field("method", to_string(r.method)).field("ties", r.ties).field("tie_groups", r.tie_groups);
    w.field("w_plus", r.w_plus).field("w_minus", r.w_minus).field("statistic", r.statistic);
    if (r.method == WilcoxonMethod::kNormal) w.field("z", r.z);
    w.field("p", r.p);
}

void print_wilcoxon(const WilcoxonResult& r) {
    std::printf("  %-22s %zu of %zu (%zu zero differences dropped)\n", "ranked", r.n, r.n_total,
                r.n_zero);
    std::printf(
        "  %-22s %s%s\n", "null distribution", to_string(r.method),
        r.ties ? (r.method == WilcoxonMethod::kExact ? " (ties: exact over the observed midranks)"
                                                     : " (ties: variance corrected)")
               : "");
    if (r.ties) std::printf("  %-22s %zu\n", "tie groups", r.tie_groups);
    std::printf("  %-22s %.1f / %.1f\n", "W+ / W-", r.w_plus, r.w_minus);
    if (r.method == WilcoxonMethod::kNormal) std::printf("  %-22s %.4f\n", "z", r.z);
    std::printf("  %-22s %.4g (two-sided)\n", "p", r.p);
}

// True when r holds a result; else its error is printed.
template <class Result>
bool has_result(const Result& r) {
    if (r) return true;
    std::fprintf(stderr, "plumb stats: %s\n", r.error().c_str());
    return false;
}

bool wants_json(const Args& args) { return args.flags.count("--json") != 0; }

// A test's JSON answer opens with its name and each input file under its option's name.
void begin_test_json(JsonWriter& w, const char* test, const Args& args,
                     const std::vector<std::string>& files) {
    w.begin_object().field("test", test);
    for (const auto& f : files) w.field(f.substr(2), args.values.at(f));
}

// ... and closes with the rows left out and unpaired; printed, it is the command's answer (0).
int end_test_json(JsonWriter& w, const PairedTable& t) {
    write_excluded(w, t.excluded);
    write_unpaired(w, t.unpaired);
    w.end_object();
    std::fputs(w.str().c_str(), stdout);
    return 0;
}

int run_tost(int argc, char** argv) {
    Args args;
    if (int rc = parse_paired(argc, argv, {"--baseline", "--treatment", "--margin"},
                              {"--json", "--intersect"}, {"--baseline", "--treatment"}, kTostUsage,
                              &args);
        rc >= 0) {
        return rc;
    }
    TostOptions options;
    if (int rc = parse_margin(args, kTostUsage, &options.margin); rc != 0) return rc;
    PairedTable t;
    const std::vector<std::string> files = {"--baseline", "--treatment"};
    if (!load_pairs(args, files, ValueRule::kPositiveFinite, &t)) return 1;
    auto r = tost_log_ratio(t.columns[0], t.columns[1], options);
    if (!has_result(r)) return 1;
    if (wants_json(args)) {
        JsonWriter w(2);
        begin_test_json(w, "tost", args, files);
        write_tost_fields(w, *r);
        w.key("pairs").begin_array();
        for (std::size_t i = 0; i < t.rows(); ++i) {
            w.begin_object()
                .field("sequence", t.sequences[i])
                .field("baseline", t.columns[0][i])
                .field("treatment", t.columns[1][i])
                .field("effect_pct", log_ratio_to_pct(std::log(t.columns[1][i] / t.columns[0][i])))
                .end_object();
        }
        w.end_array();
        return end_test_json(w, t);
    }
    std::printf("plumb stats tost\n");
    std::printf("  baseline   %s\n", args.values.at("--baseline").c_str());
    std::printf("  treatment  %s\n", args.values.at("--treatment").c_str());
    std::printf("  margin     %g%% (log-ratio bounds %.6f, %.6f)\n", 100.0 * r->margin,
                r->bound_lower_log, r->bound_upper_log);
    std::printf("  pairs      %zu (%zu left out, %zu unpaired)\n\n", r->n, t.excluded.size(),
                t.unpaired.size());
    std::printf("  %-24s %14s %14s %14s %10s\n", "sequence", "baseline", "treatment", "B-A",
                "effect %");
    for (std::size_t i = 0; i < t.rows(); ++i) {
        const double a = t.columns[0][i];
        const double b = t.columns[1][i];
        std::printf("  %-24s %14.6g %14.6g %+14.6g %+10.2f\n", t.sequences[i].c_str(), a, b, b - a,
                    log_ratio_to_pct(std::log(b / a)));
    }
    std::printf("\n");
    std::printf("  %-22s %+.2f%%  90%% CI [%+.2f, %+.2f]%%\n", "mean effect", r->mean_effect_pct,
                r->ci_lo_pct, r->ci_hi_pct);
    std::printf("  %-22s %+.2f%%  range [%+.2f, %+.2f]%%\n", "median effect", r->median_effect_pct,
                r->min_effect_pct, r->max_effect_pct);
    std::printf("  %-22s mean %+.6g  median %+.6g  range [%+.6g, %+.6g]\n", "B - A (unit of data)",
                r->diff_m.mean, r->diff_m.median, r->diff_m.min, r->diff_m.max);
    std::printf("  %-22s t = %.4f, %.4f (%g dof)\n", "t lower / upper", r->t_lower, r->t_upper,
                r->dof);
    std::printf("  %-22s %.4g / %.4g\n", "p lower / upper", r->p_lower, r->p_upper);
    std::printf("  %-22s %.4g: %s within +-%g%%\n", "TOST p", r->p,
                r->equivalent ? "equivalent" : "not shown equivalent", 100.0 * r->margin);
    return 0;
}

int run_wilcoxon(int argc, char** argv) {
    Args args;
    if (int rc = parse_paired(argc, argv, {"--a", "--b", "--exact-max-n"},
                              {"--json", "--intersect", "--no-correction"}, {"--a", "--b"},
                              kWilcoxonUsage, &args);
        rc >= 0) {
        return rc;
    }
    WilcoxonOptions options;
    if (int rc = parse_wilcoxon_options(args, kWilcoxonUsage, &options); rc != 0) return rc;
    PairedTable t;
    const std::vector<std::string> files = {"--a", "--b"};
    if (!load_pairs(args, files, ValueRule::kFinite, &t)) return 1;
    if (t.rows() < 2) {
        std::fprintf(stderr, "plumb stats: Wilcoxon needs at least 2 pairs, got %zu\n", t.rows());
        return 1;
    }
    std::vector<double> d(t.rows());
    for (std::size_t i = 0; i < t.rows(); ++i) d[i] = t.columns[1][i] - t.columns[0][i];
    auto r = wilcoxon_signed_rank(d, options);
    if (!has_result(r)) return 1;
    if (wants_json(args)) {
        JsonWriter w(2);
        begin_test_json(w, "wilcoxon", args, files);
        write_wilcoxon_fields(w, *r);
        write_summary(w, "diff", r->d);
        return end_test_json(w, t);
    }
    std::printf("plumb stats wilcoxon\n");
    std::printf("  a          %s\n", args.values.at("--a").c_str());
    std::printf("  b          %s\n", args.values.at("--b").c_str());
    std::printf("  exact up to n = %zu, continuity correction %s\n\n", options.exact_max_n,
                options.continuity_correction ? "on" : "off");
    std::printf("  %-22s mean %+.6g  median %+.6g  range [%+.6g, %+.6g]\n", "B - A", r->d.mean,
                r->d.median, r->d.min, r->d.max);
    print_wilcoxon(*r);
    return 0;
}

int run_interaction(int argc, char** argv) {
    const std::vector<std::string> files = {"--online", "--fixg", "--fixba", "--fixgba"};
    Args args;
    if (int rc = parse_paired(
            argc, argv, {"--online", "--fixg", "--fixba", "--fixgba", "--exact-max-n"},
            {"--json", "--intersect", "--no-correction"}, files, kInteractionUsage, &args);
        rc >= 0) {
        return rc;
    }
    WilcoxonOptions options;
    if (int rc = parse_wilcoxon_options(args, kInteractionUsage, &options); rc != 0) return rc;
    PairedTable t;
    if (!load_pairs(args, files, ValueRule::kFinite, &t)) return 1;
    auto r = factorial_interaction(t.sequences, t.columns[0], t.columns[1], t.columns[2],
                                   t.columns[3], options);
    if (!has_result(r)) return 1;
    if (wants_json(args)) {
        JsonWriter w(2);
        begin_test_json(w, "interaction", args, files);
        w.field("n_sequences", r->sequences.size());
        write_summary(w, "interaction", r->interaction_summary);
        write_summary(w, "delta_g", r->delta_g);
        write_summary(w, "delta_ba", r->delta_ba);
        write_summary(w, "delta_gba", r->delta_gba);
        w.key("wilcoxon").begin_object();
        write_wilcoxon_fields(w, r->wilcoxon);
        w.end_object();
        w.key("per_sequence").begin_array();
        for (std::size_t i = 0; i < r->sequences.size(); ++i) {
            w.begin_object()
                .field("sequence", r->sequences[i])
                .field("interaction", r->interaction[i])
                .end_object();
        }
        w.end_array();
        return end_test_json(w, t);
    }
    std::printf("plumb stats interaction\n");
    for (const auto& f : files)
        std::printf("  %-8s %s\n", f.c_str() + 2, args.values.at(f).c_str());
    std::printf("  exact up to n = %zu, continuity correction %s\n\n", options.exact_max_n,
                options.continuity_correction ? "on" : "off");
    std::printf("  %-24s %12s %12s %12s %12s\n", "sequence", "D(g)", "D(ba)", "D(g,ba)", "I");
    for (std::size_t i = 0; i < r->sequences.size(); ++i) {
        const double o = t.columns[0][i];
        std::printf("  %-24s %+12.6g %+12.6g %+12.6g %+12.6g\n", r->sequences[i].c_str(),
                    t.columns[1][i] - o, t.columns[2][i] - o, t.columns[3][i] - o,
                    r->interaction[i]);
    }
    std::printf("\n");
    const Summary& s = r->interaction_summary;
    std::printf("  %-22s mean %+.6g  median %+.6g  range [%+.6g, %+.6g]\n", "I", s.mean, s.median,
                s.min, s.max);
    print_wilcoxon(r->wilcoxon);
    return 0;
}

std::string outcome_counts_text(const LayoutCounts& c) {
    std::string text;
    for (const auto& [outcome, count] : c.other) {
        text += (text.empty() ? "" : ", ") + outcome + " " + std::to_string(count);
    }
    return text.empty() ? "-" : text;
}

// `plumb stats DIR --json`: the campaign statistics as one JSON object.
void print_dir_json(const std::string& dir, const CampaignOptions& options,
                    const CampaignRuns& scanned, const CampaignStats& stats) {
    JsonWriter w(2);
    w.begin_object()
        .field("results_dir", dir)
        .field("baseline_layout", stats.baseline_layout)
        .field("margin", options.tost.margin)
        .field("manifests", scanned.runs.size())
        .field("repeated_cells", stats.repeated_cells);
    w.key("unreadable").begin_array();
    for (const auto& u : scanned.unreadable) {
        w.begin_object().field("path", u.path).field("reason", u.reason).end_object();
    }
    w.end_array();
    w.key("layouts").begin_object();
    for (const auto& [layout, c] : stats.counts) {
        w.key(layout).begin_object();
        w.field("runs", c.runs).field("accuracy_runs", c.accuracy_runs);
        w.field("resets", c.resets).field("arc_flagged", c.arc_flagged);
        w.key("other").begin_object();
        for (const auto& [outcome, count] : c.other) w.field(outcome, count);
        w.end_object().end_object();
    }
    w.end_object();
    w.key("comparisons").begin_array();
    for (const auto& cmp : stats.comparisons) {
        w.begin_object().field("layout", cmp.layout).field("metric", to_string(cmp.metric));
        if (cmp.has_result) {
            write_tost_fields(w, cmp.tost);
        } else {
            w.field("n", cmp.sequences.size()).field("why_not", cmp.why_not);
        }
        w.key("sequences").begin_array();
        for (const auto& s : cmp.sequences) w.value(s);
        w.end_array();
        write_excluded(w, cmp.excluded);
        write_unpaired(w, cmp.unpaired);
        w.end_object();
    }
    w.end_array();
    w.key("interactions").begin_array();
    for (const auto& in : stats.interactions) {
        w.begin_object().field("metric", to_string(in.metric));
        if (in.has_result) {
            w.field("n", in.result.sequences.size());
            write_summary(w, "interaction", in.result.interaction_summary);
            w.key("wilcoxon").begin_object();
            write_wilcoxon_fields(w, in.result.wilcoxon);
            w.end_object();
        } else {
            w.field("why_not", in.why_not);
        }
        write_excluded(w, in.excluded);
        write_unpaired(w, in.unpaired);
        w.end_object();
    }
    w.end_array();
    w.end_object();
    std::fputs(w.str().c_str(), stdout);
}

// The unpaired and excluded values of every comparison, under one heading.
void print_not_paired(const CampaignStats& stats) {
    bool header = false;
    for (const auto& cmp : stats.comparisons) {
        for (const auto& u : cmp.unpaired) {
            if (!header) std::printf("\n  not paired (reset, failed or missing runs):\n");
            header = true;
            std::string missing;
            for (const auto& l : u.missing_from) missing += (missing.empty() ? "" : ", ") + l;
            std::printf("    %-16s %-7s %s: no %s value\n", cmp.layout.c_str(),
                        to_string(cmp.metric), u.sequence.c_str(), missing.c_str());
        }
        for (const auto& e : cmp.excluded) {
            if (!header) std::printf("\n  not paired (reset, failed or missing runs):\n");
            header = true;
            std::printf("    %-16s %-7s %s: %s value %g is %s\n", cmp.layout.c_str(),
                        to_string(cmp.metric), e.sequence.c_str(), e.label.c_str(), e.value,
                        e.reason.c_str());
        }
    }
}

// `plumb stats DIR`: outcome counts, the TOST table and the interactions.
void print_dir_table(const std::string& dir, const CampaignOptions& options,
                     const CampaignRuns& scanned, const CampaignStats& stats) {
    std::printf("plumb stats %s\n", dir.c_str());
    std::printf("  manifests  %zu read, %zu skipped\n", scanned.runs.size(),
                scanned.unreadable.size());
    std::printf("  baseline   %s\n", stats.baseline_layout.c_str());
    std::printf("  margin     +-%g%%\n", 100.0 * options.tost.margin);
    if (stats.repeated_cells > 0) {
        std::printf("  repeats    %zu (sequence, layout) cells have repeats: median used\n",
                    stats.repeated_cells);
    }
    std::printf("\n  %-16s %6s %9s %7s %6s  %s\n", "layout", "runs", "accuracy", "resets (R)", "A",
                "other outcomes (not paired)");
    for (const auto& [layout, c] : stats.counts) {
        std::printf("  %-16s %6zu %9zu %10zu %6zu  %s\n", layout.c_str(), c.runs, c.accuracy_runs,
                    c.resets, c.arc_flagged, outcome_counts_text(c).c_str());
    }
    std::printf("  (R: reset, no accuracy value; A: path length implausible, metrics kept)\n");
    std::printf("\n  %-16s %-7s %4s %9s %21s %10s %-6s %14s\n", "layout", "metric", "n", "mean %",
                "90% CI %", "p", "equiv", "median B-A m");
    for (const auto& cmp : stats.comparisons) {
        if (!cmp.has_result) {
            std::printf("  %-16s %-7s %4zu  (%s)\n", cmp.layout.c_str(), to_string(cmp.metric),
                        cmp.sequences.size(), cmp.why_not.c_str());
            continue;
        }
        const TostResult& r = cmp.tost;
        char ci[64];
        std::snprintf(ci, sizeof(ci), "[%+.2f, %+.2f]", r.ci_lo_pct, r.ci_hi_pct);
        std::printf("  %-16s %-7s %4zu %+9.2f %21s %10.3g %-6s %+14.6g\n", cmp.layout.c_str(),
                    to_string(cmp.metric), r.n, r.mean_effect_pct, ci, r.p,
                    r.equivalent ? "yes" : "no", r.diff_m.median);
    }
    if (!stats.interactions.empty()) {
        std::printf("\n  interaction I = D(g,ba) - D(g) - D(ba), D(x) = x - online, Wilcoxon:\n");
        std::printf("  %-7s %4s %14s %14s %10s %s\n", "metric", "n", "mean I m", "median I m", "p",
                    "method");
    }
    for (const auto& in : stats.interactions) {
        if (!in.has_result) {
            std::printf("  %-7s (%s)\n", to_string(in.metric), in.why_not.c_str());
            continue;
        }
        const InteractionResult& r = in.result;
        std::printf("  %-7s %4zu %+14.6g %+14.6g %10.3g %s\n", to_string(in.metric),
                    r.sequences.size(), r.interaction_summary.mean, r.interaction_summary.median,
                    r.wilcoxon.p, to_string(r.wilcoxon.method));
    }
    print_not_paired(stats);
}

int run_dir(int argc, char** argv) {
    Args args;
    if (int rc = parse_args(argc, argv, 1, {"--margin", "--baseline-layout"}, {"--json"}, kDirUsage,
                            &args);
        rc != 0) {
        return rc;
    }
    if (args.help) {
        std::fputs(kDirUsage, stdout);
        return 0;
    }
    if (args.positional.size() != 1) return usage_error(kDirUsage, "give one results directory");
    CampaignOptions options;
    if (int rc = parse_margin(args, kDirUsage, &options.tost.margin); rc != 0) return rc;
    if (const auto it = args.values.find("--baseline-layout"); it != args.values.end()) {
        options.baseline_layout = it->second;
    }
    const std::string& dir = args.positional[0];
    auto scanned = scan_campaign(dir);
    if (!scanned) {
        std::fprintf(stderr, "plumb stats: %s\n", scanned.error().c_str());
        return 1;
    }
    for (const auto& u : scanned->unreadable) {
        std::fprintf(stderr, "plumb stats: note: %s skipped: %s\n", u.path.c_str(),
                     u.reason.c_str());
    }
    auto stats = campaign_stats(scanned->runs, options);
    if (!stats) {
        std::fprintf(stderr, "plumb stats: %s: %s\n", dir.c_str(), stats.error().c_str());
        return 1;
    }
    if (wants_json(args)) {
        print_dir_json(dir, options, *scanned, *stats);
    } else {
        print_dir_table(dir, options, *scanned, *stats);
    }
    return 0;
}

}  // namespace

int cmd_stats(int argc, char** argv) {
    if (argc < 2) {
        std::fputs(kUsage, stderr);
        return 2;
    }
    const std::string sub = argv[1];
    if (sub == "--help" || sub == "-h") {
        std::fputs(kUsage, stdout);
        return 0;
    }
    if (sub == "tost") return run_tost(argc, argv);
    if (sub == "wilcoxon") return run_wilcoxon(argc, argv);
    if (sub == "interaction") return run_interaction(argc, argv);
    // Anything else is the directory form (its options may come first).
    return run_dir(argc, argv);
}

}  // namespace plumb::bench
