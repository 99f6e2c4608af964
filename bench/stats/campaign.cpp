// `plumb stats DIR`: run manifests of a campaign results directory, grouped by sequence and
// layout, compared layout by layout against the baseline with TOST (DESIGN.md §6).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "plumb/bench/json.hpp"
#include "plumb/bench/stats.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

// A metric member of "eval": a number, or null (NaN written by the replay), read as NaN so the
// pairing reports it instead of it vanishing.
io::Expected<double> eval_number(const JsonValue& eval, const char* name) {
    const JsonValue* v = eval.find(name);
    if (v == nullptr) return io::Error{std::string("eval.") + name + " is missing"};
    if (v->is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v->is_number()) return io::Error{std::string("eval.") + name + " is not a number"};
    return v->number;
}

// Median of a cell's repeats; NaN when any repeat is not finite, so it is reported.
double cell_value(const std::vector<double>& repeats) {
    for (double v : repeats) {
        if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    }
    return summarize(repeats).median;
}

}  // namespace

io::Expected<RunRecord> parse_run_manifest(const std::string& text, const std::string& path) {
    auto json = parse_json(text);
    if (!json) return io::Error{json.error()};
    if (!json->is_object()) return io::Error{"not a JSON object"};
    RunRecord run;
    run.path = path;
    const JsonValue* layout = json->find("layout");
    if (layout == nullptr || !layout->is_string() || layout->string.empty()) {
        return io::Error{"no \"layout\" string"};
    }
    run.layout = layout->string;
    const JsonValue* outcome = json->find("outcome");
    if (outcome == nullptr || !outcome->is_string() || outcome->string.empty()) {
        return io::Error{"no \"outcome\" string"};
    }
    run.outcome = outcome->string;
    if (const JsonValue* seq = json->find("sequence");
        seq != nullptr && seq->is_string() && !seq->string.empty()) {
        run.sequence = seq->string;
    } else if (const JsonValue* input = json->find("input");
               input != nullptr && input->is_string() && !input->string.empty()) {
        run.sequence = fs::path(input->string).stem().string();
    }
    if (run.sequence.empty()) return io::Error{R"(neither a "sequence" nor an "input" string)"};
    if (const JsonValue* eval = json->find("eval"); eval != nullptr) {
        if (!eval->is_object()) return io::Error{"\"eval\" is not an object"};
        auto ate = eval_number(*eval, "ate_rmse_m");
        if (!ate) return io::Error{ate.error()};
        auto rmse_z = eval_number(*eval, "rmse_z_m");
        if (!rmse_z) return io::Error{rmse_z.error()};
        run.has_eval = true;
        run.ate_rmse_m = *ate;
        run.rmse_z_m = *rmse_z;
    }
    return run;
}

io::Expected<CampaignRuns> scan_campaign(const std::string& dir) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return io::Error{dir + " is not a directory"};
    CampaignRuns out;
    std::vector<std::string> paths;
    fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
    if (ec) return io::Error{"cannot list " + dir + ": " + ec.message()};
    for (const fs::recursive_directory_iterator end; it != end; it.increment(ec)) {
        if (ec) {
            out.unreadable.push_back({dir, "listing stopped: " + ec.message()});
            break;
        }
        if (it->path().filename() == "manifest.json" && it->is_regular_file(ec)) {
            paths.push_back(it->path().string());
        }
    }
    std::sort(paths.begin(), paths.end());
    for (const std::string& path : paths) {
        std::ifstream file(path, std::ios::binary);
        std::ostringstream text;
        text << file.rdbuf();
        if (!file) {
            out.unreadable.push_back({path, "cannot read"});
            continue;
        }
        auto run = parse_run_manifest(text.str(), path);
        if (!run) {
            out.unreadable.push_back({path, run.error()});
            continue;
        }
        out.runs.push_back(std::move(*run));
    }
    return out;
}

const char* to_string(CampaignMetric metric) {
    return metric == CampaignMetric::kAte ? "ATE" : "RMSE_z";
}

io::Expected<CampaignStats> campaign_stats(const std::vector<RunRecord>& runs,
                                           const CampaignOptions& options) {
    CampaignStats stats;
    stats.baseline_layout = options.baseline_layout;
    // layout -> sequence -> repeats, per metric.
    using Cells = std::map<std::string, std::map<std::string, std::vector<double>>>;
    Cells ate;
    Cells rmse_z;
    for (const RunRecord& run : runs) {
        LayoutCounts& c = stats.counts[run.layout];
        ++c.runs;
        if (run.outcome == "R") {
            ++c.resets;
        } else if (run.outcome != "ok" && run.outcome != "A") {
            ++c.other[run.outcome];
        } else if (!run.has_eval) {
            ++c.other["no_eval"];
        } else {
            if (run.outcome == "A") ++c.arc_flagged;
            ++c.accuracy_runs;
            ate[run.layout][run.sequence].push_back(run.ate_rmse_m);
            rmse_z[run.layout][run.sequence].push_back(run.rmse_z_m);
        }
    }
    if (stats.counts.count(options.baseline_layout) == 0) {
        std::string found;
        for (const auto& [layout, c] : stats.counts) found += (found.empty() ? "" : ", ") + layout;
        return io::Error{"no runs of the baseline layout '" + options.baseline_layout +
                         "' (layouts found: " + (found.empty() ? "none" : found) + ")"};
    }
    for (const auto& [layout, cells] : ate) {
        for (const auto& [sequence, repeats] : cells) {
            if (repeats.size() > 1) ++stats.repeated_cells;
        }
    }

    const auto sample_set = [](const Cells& cells, const std::string& layout) {
        SampleSet set{layout, {}};
        if (const auto it = cells.find(layout); it != cells.end()) {
            for (const auto& [sequence, repeats] : it->second) {
                set.values.push_back({sequence, cell_value(repeats), 0});
            }
        }
        return set;
    };
    for (const auto& [layout, counts] : stats.counts) {
        if (layout == options.baseline_layout) continue;
        for (const CampaignMetric metric : {CampaignMetric::kAte, CampaignMetric::kRmseZ}) {
            const Cells& cells = metric == CampaignMetric::kAte ? ate : rmse_z;
            CampaignComparison cmp;
            cmp.layout = layout;
            cmp.metric = metric;
            auto table = pair_by_sequence(
                {sample_set(cells, options.baseline_layout), sample_set(cells, layout)},
                ValueRule::kPositiveFinite);
            if (!table) return io::Error{table.error()};  // cannot happen: cells are unique
            cmp.sequences = table->sequences;
            cmp.unpaired = table->unpaired;
            cmp.excluded = table->excluded;
            if (table->rows() < 2) {
                cmp.why_not = std::to_string(table->rows()) + " paired sequence" +
                              (table->rows() == 1 ? "" : "s") + ", TOST needs 2";
            } else {
                auto tost = tost_log_ratio(table->columns[0], table->columns[1], options.tost);
                if (tost) {
                    cmp.has_result = true;
                    cmp.tost = *tost;
                } else {
                    cmp.why_not = tost.error();
                }
            }
            stats.comparisons.push_back(std::move(cmp));
        }
    }

    const char* const factorial[] = {"online", "fix_g", "fix_ba", "fix_g_ba"};
    for (const char* layout : factorial) {
        if (stats.counts.count(layout) == 0) return stats;
    }
    for (const CampaignMetric metric : {CampaignMetric::kAte, CampaignMetric::kRmseZ}) {
        const Cells& cells = metric == CampaignMetric::kAte ? ate : rmse_z;
        std::vector<SampleSet> sets;
        for (const char* layout : factorial) sets.push_back(sample_set(cells, layout));
        auto table = pair_by_sequence(sets, ValueRule::kFinite);
        if (!table) return io::Error{table.error()};
        CampaignInteraction in;
        in.metric = metric;
        in.unpaired = table->unpaired;
        in.excluded = table->excluded;
        auto r = factorial_interaction(table->sequences, table->columns[0], table->columns[1],
                                       table->columns[2], table->columns[3]);
        if (r) {
            in.has_result = true;
            in.result = std::move(*r);
        } else {
            in.why_not = r.error();
        }
        stats.interactions.push_back(std::move(in));
    }
    return stats;
}

}  // namespace plumb::bench
