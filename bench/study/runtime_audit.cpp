// The runtime audit over each run's scans.csv timing columns (DESIGN.md §6): medians per run,
// shares of the core time, and serial A/B pairs of two layouts.
#include "plumb/bench/study/runtime_audit.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "job_keys.hpp"
#include "plumb/bench/csv.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/stats.hpp"
#include "plumb/bench/study/run.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

double median(std::vector<double> v) {
    if (v.empty()) return std::nan("");
    return summarize(v).median;
}

}  // namespace

io::Expected<RuntimeAudit> runtime_audit(const std::string& results_dir,
                                         const std::string& layout_a, const std::string& layout_b) {
    auto rows = read_jobs_csv((fs::path(results_dir) / "jobs.csv").string());
    if (!rows) return io::Error{rows.error()};
    RuntimeAudit audit;
    audit.layout_a = layout_a;
    audit.layout_b = layout_b;
    for (const auto& row : *rows) {
        if (audit.layout_a.empty()) {
            audit.layout_a = row.layout;
        } else if (audit.layout_b.empty() && row.layout != audit.layout_a) {
            audit.layout_b = row.layout;
        }
    }
    for (const auto& row : *rows) {
        RunTiming rt;
        copy_job_keys(row, &rt);
        std::string job_text;
        if (read_text((fs::path(results_dir) / row.dir / "job.json").string(), &job_text)) {
            if (auto job = parse_json(job_text); job && job->is_object()) {
                const JsonValue* host = job->find("host");
                if (host != nullptr && host->is_string()) rt.host = host->string;
            }
        }
        // Every job's node, timed or not: the audit says where the campaign ran.
        if (std::find(audit.hosts.begin(), audit.hosts.end(), rt.host) == audit.hosts.end()) {
            audit.hosts.push_back(rt.host);
        }
        CsvTable t;
        const std::string path = (fs::path(results_dir) / row.dir / "scans.csv").string();
        if (!read_csv_table(path, &t)) {
            audit.skipped.push_back(row.id + ": no scans.csv");
            continue;
        }
        const int c_status = t.col("status"), c_core = t.col("core_ms"),
                  c_match = t.col("match_ms"), c_jac = t.col("jacobian_ms"),
                  c_alg = t.col("algebra_ms");
        if (c_status < 0 || c_core < 0 || c_match < 0 || c_jac < 0 || c_alg < 0) {
            audit.skipped.push_back(row.id + ": scans.csv lacks timing columns");
            continue;
        }
        std::vector<double> core, match, jac, alg;
        double sum_core = 0.0, sum_match = 0.0, sum_alg = 0.0;
        // The first scans build the map and warm caches: excluded (DESIGN.md §6).
        for (std::size_t k = kRuntimeSkipScans; k < t.rows.size(); ++k) {
            const auto& r = t.rows[k];
            if (r[static_cast<std::size_t>(c_status)] != "corrected") continue;
            const double c = to_double(r[static_cast<std::size_t>(c_core)]);
            const double m = to_double(r[static_cast<std::size_t>(c_match)]);
            const double jc = to_double(r[static_cast<std::size_t>(c_jac)]);
            const double a = to_double(r[static_cast<std::size_t>(c_alg)]);
            if (!std::isfinite(c) || !std::isfinite(m) || !std::isfinite(a)) continue;
            core.push_back(c);
            match.push_back(m);
            jac.push_back(jc);
            alg.push_back(a);
            sum_core += c;
            sum_match += m;
            sum_alg += a;
        }
        if (core.empty()) {
            audit.skipped.push_back(row.id + ": no corrected scans after the first " +
                                    std::to_string(kRuntimeSkipScans));
            continue;
        }
        if (!(sum_core > 0.0)) {
            audit.skipped.push_back(row.id + ": timing columns are zero (run without --no-timing)");
            continue;
        }
        rt.scans = core.size();
        rt.core_ms_median = median(core);
        rt.match_ms_median = median(match);
        rt.jacobian_ms_median = median(jac);
        rt.algebra_ms_median = median(alg);
        rt.match_share = sum_match / sum_core;
        rt.algebra_share = sum_alg / sum_core;
        audit.runs.push_back(rt);
    }
    // audit.runs follow jobs.csv, which is the order the serial runner ran them in.
    std::map<std::string, std::pair<const RunTiming*, const RunTiming*>> cells;
    std::map<std::string, std::string> first_layout;
    for (const auto& r : audit.runs) {
        const std::string key = r.sequence + "/" + r.modifier + "/" + std::to_string(r.repeat);
        auto& cell = cells[key];
        if (r.layout == audit.layout_a) cell.first = &r;
        if (r.layout == audit.layout_b) cell.second = &r;
        if ((r.layout == audit.layout_a || r.layout == audit.layout_b) &&
            first_layout.count(key) == 0) {
            first_layout[key] = r.layout;
        }
    }
    std::vector<double> dcore, dalg, acore, aalg;
    for (const auto& [k, cell] : cells) {
        if (cell.first == nullptr || cell.second == nullptr) continue;
        RuntimePair p;
        p.sequence = cell.first->sequence;
        p.modifier = cell.first->modifier;
        p.repeat = cell.first->repeat;
        p.first_layout = first_layout[k];
        p.same_host = cell.first->host == cell.second->host;
        audit.pairs_across_hosts += p.same_host ? 0 : 1;
        p.a_core_ms = cell.first->core_ms_median;
        p.b_core_ms = cell.second->core_ms_median;
        p.a_algebra_ms = cell.first->algebra_ms_median;
        p.b_algebra_ms = cell.second->algebra_ms_median;
        ++(p.first_layout == audit.layout_a ? audit.pairs_a_first : audit.pairs_b_first);
        p.core_diff_ms = cell.second->core_ms_median - cell.first->core_ms_median;
        p.algebra_diff_ms = cell.second->algebra_ms_median - cell.first->algebra_ms_median;
        audit.pairs.push_back(p);
        dcore.push_back(p.core_diff_ms);
        dalg.push_back(p.algebra_diff_ms);
        acore.push_back(cell.first->core_ms_median);
        aalg.push_back(cell.first->algebra_ms_median);
    }
    if (!audit.pairs.empty()) {
        audit.core_diff_median_ms = median(dcore);
        audit.algebra_diff_median_ms = median(dalg);
        audit.core_diff_median_pct = 100.0 * audit.core_diff_median_ms / median(acore);
        audit.algebra_diff_median_pct = 100.0 * audit.algebra_diff_median_ms / median(aalg);
    }
    return audit;
}

}  // namespace plumb::bench
