// The report's runtime section: per-run medians of the timing columns, medians per layout, the
// serial A/B pairs, and runtime.csv for the shares plot.
#include <map>
#include <ostream>
#include <vector>

#include "plumb/bench/study/runtime_audit.hpp"
#include "report_parts.hpp"

namespace plumb::bench::report {
namespace {

// One row per run in the table and in runtime.csv; the runs grouped by layout for the next.
std::map<std::string, std::vector<const RunTiming*>> write_run_rows(const RuntimeAudit& rt,
                                                                    std::ostream& md,
                                                                    std::ostream& rcsv) {
    md << "\n## Runtime (first " << kRuntimeSkipScans
       << " scans excluded, corrected scans only; medians per run, shares of summed core "
          "time)\n\n"
       << "| run | scans | core ms | match ms | jacobian ms | algebra ms | match share | "
          "algebra share |\n|---|---:|---:|---:|---:|---:|---:|---:|\n";
    std::map<std::string, std::vector<const RunTiming*>> by_layout;
    for (const auto& r : rt.runs) {
        by_layout[r.layout].push_back(&r);
        md << "| " << r.id << " | " << r.scans << " | " << fmt("%.3f", r.core_ms_median) << " | "
           << fmt("%.3f", r.match_ms_median) << " | " << fmt("%.3f", r.jacobian_ms_median) << " | "
           << fmt("%.3f", r.algebra_ms_median) << " | " << fmt("%.1f%%", 100 * r.match_share)
           << " | " << fmt("%.1f%%", 100 * r.algebra_share) << " |\n";
        rcsv << r.id << "," << r.layout << "," << r.scans << "," << fmt("%.4f", r.core_ms_median)
             << "," << fmt("%.4f", r.match_ms_median) << "," << fmt("%.4f", r.algebra_ms_median)
             << "," << fmt("%.5f", r.match_share) << "," << fmt("%.5f", r.algebra_share) << "\n";
    }
    return by_layout;
}

void write_layout_rows(const std::map<std::string, std::vector<const RunTiming*>>& by_layout,
                       std::ostream& md) {
    md << "\nPer layout (median over runs):\n\n| layout | runs | core ms | algebra ms | "
          "match share | algebra share |\n|---|---:|---:|---:|---:|---:|\n";
    for (const auto& [l, rs] : by_layout) {
        std::vector<double> core, alg, ms, as;
        for (const auto* r : rs) {
            core.push_back(r->core_ms_median);
            alg.push_back(r->algebra_ms_median);
            ms.push_back(r->match_share);
            as.push_back(r->algebra_share);
        }
        md << "| " << l << " | " << rs.size() << " | " << fmt("%.3f", summarize(core).median)
           << " | " << fmt("%.3f", summarize(alg).median) << " | "
           << fmt("%.1f%%", 100 * summarize(ms).median) << " | "
           << fmt("%.1f%%", 100 * summarize(as).median) << " |\n";
    }
}

void write_pair_rows(const RuntimeAudit& rt, std::ostream& md) {
    md << "\nSerial A/B pairs, A = " << rt.layout_a << ", B = " << rt.layout_b
       << " (order as run: A first in " << rt.pairs_a_first << ", B first in " << rt.pairs_b_first
       << "):\n\n"
       << "| sequence | modifier | repeat | first | A core ms | B core ms | B - A core | "
          "A algebra ms | B algebra ms | B - A algebra |\n"
          "|---|---|---:|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& p : rt.pairs) {
        md << "| " << p.sequence << " | " << p.modifier << " | " << p.repeat << " | "
           << p.first_layout << " | " << fmt("%.3f", p.a_core_ms) << " | "
           << fmt("%.3f", p.b_core_ms) << " | " << fmt("%+.3f", p.core_diff_ms) << " | "
           << fmt("%.3f", p.a_algebra_ms) << " | " << fmt("%.3f", p.b_algebra_ms) << " | "
           << fmt("%+.3f", p.algebra_diff_ms) << " |\n";
    }
    md << "\nPaired " << rt.layout_b << " - " << rt.layout_a << " over " << rt.pairs.size()
       << " pair(s): median core difference " << fmt("%+.3f ms", rt.core_diff_median_ms) << " ("
       << pct(rt.core_diff_median_pct) << "), median algebra difference "
       << fmt("%+.3f ms", rt.algebra_diff_median_ms) << " (" << pct(rt.algebra_diff_median_pct)
       << ").\n";
}

void write_no_timing(const io::Expected<RuntimeAudit>& rt, std::ostream& md) {
    md << "\n## Runtime\n\nNo run gave timing";
    if (!rt) {
        md << ": " << rt.error() << "\n";
        return;
    }
    md << " (accuracy campaigns replay with --no-timing):\n\n";
    constexpr std::size_t kShown = 6;
    for (std::size_t k = 0; k < rt->skipped.size() && k < kShown; ++k) {
        md << "- " << rt->skipped[k] << "\n";
    }
    if (rt->skipped.size() > kShown) md << "- and " << rt->skipped.size() - kShown << " more\n";
}

}  // namespace

void write_runtime_section(const std::string& results_dir, const std::string& out_dir,
                           std::ostream& md) {
    auto rt = runtime_audit(results_dir);
    std::ofstream rcsv(out_dir + "/runtime.csv");
    rcsv << "id,layout,scans,core_ms_median,match_ms_median,algebra_ms_median,match_share,"
            "algebra_share\n";
    if (!rt || rt->runs.empty()) {
        write_no_timing(rt, md);
        return;
    }
    write_layout_rows(write_run_rows(*rt, md, rcsv), md);
    std::string nodes;
    for (const auto& h : rt->hosts) nodes += (nodes.empty() ? "" : ", ") + (h.empty() ? "?" : h);
    md << "\nTimed on node(s): " << nodes << "."
       << (rt->pairs_across_hosts > 0 ? " " + std::to_string(rt->pairs_across_hosts) +
                                            " A/B pair(s) ran on different nodes: not comparable."
                                      : std::string())
       << "\n";
    if (!rt->pairs.empty()) write_pair_rows(*rt, md);
    if (!rt->skipped.empty()) {
        md << "\nWithout timing:\n\n";
        for (const auto& s : rt->skipped) md << "- " << s << "\n";
    }
}

}  // namespace plumb::bench::report
