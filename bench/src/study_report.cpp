// `plumb study report`: Markdown tables per experiment cell (TOST of each layout against the
// baseline at 5% and 2% margins, the factorial interaction, declared contrasts), outcome
// counts, admission, the runtime audit, and PNG plots through bench/scripts/report.py.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "plumb/bench/stats.hpp"
#include "plumb/bench/study.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

std::string fmt(const char* f, double x) {
    char b[64];
    std::snprintf(b, sizeof(b), f, x);
    return b;
}

std::string pct(double x) { return fmt("%+.2f%%", x); }

std::string p_text(double p) { return p < 1e-4 ? "<1e-4" : fmt("%.4f", p); }

// The report script: --script, $PLUMB_SOURCE_DIR, the working directory, or the source tree
// above the binary's build directory (build-*/bench/plumb).
std::string find_script(const std::string& given) {
    if (!given.empty()) return given;
    std::vector<fs::path> tries;
    if (const char* src = std::getenv("PLUMB_SOURCE_DIR")) tries.push_back(fs::path(src));
    tries.push_back(fs::current_path());
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) tries.push_back(exe.parent_path().parent_path().parent_path());
    for (const auto& root : tries) {
        const fs::path p = root / "bench/scripts/report.py";
        if (fs::is_regular_file(p, ec)) return p.string();
    }
    return "";
}

std::string outcome_table(const std::vector<const AdmittedRun*>& runs,
                          const std::vector<std::string>& layouts) {
    std::ostringstream s;
    s << "| layout | runs | ok | R (reset) | A (arc) | other | not admitted |\n"
      << "|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& l : layouts) {
        std::size_t n = 0, ok = 0, r = 0, a = 0, other = 0, rejected = 0;
        for (const AdmittedRun* run : runs) {
            if (run->layout != l) continue;
            ++n;
            if (!run->admitted) ++rejected;
            if (run->outcome == "ok") {
                ++ok;
            } else if (run->outcome == "R") {
                ++r;
            } else if (run->outcome == "A") {
                ++a;
            } else {
                ++other;
            }
        }
        if (n == 0) continue;
        s << "| " << l << " | " << n << " | " << ok << " | " << r << " | " << a << " | " << other
          << " | " << rejected << " |\n";
    }
    return s.str();
}

std::string tost_rows(const CampaignStats& st, double margin) {
    std::ostringstream s;
    for (const auto& c : st.comparisons) {
        s << "| " << c.layout << " | " << to_string(c.metric) << " | "
          << fmt("%.0f%%", margin * 100) << " | ";
        if (!c.has_result) {
            s << c.sequences.size() << " | - | - | - | " << c.why_not << " |\n";
            continue;
        }
        const TostResult& t = c.tost;
        s << t.n << " | " << pct(t.mean_effect_pct) << " | [" << pct(t.ci_lo_pct) << ", "
          << pct(t.ci_hi_pct) << "] | " << p_text(t.p) << " | "
          << (t.equivalent ? "equivalent" : "not shown equivalent") << "; median "
          << pct(t.median_effect_pct) << ", mean diff " << fmt("%+.4f m", t.diff_m.mean) << " |\n";
    }
    return s.str();
}

const char* kTostHeader =
    "| treatment | metric | margin | n | mean effect | 90% CI | p (TOST) | verdict |\n"
    "|---|---|---:|---:|---:|---|---:|---|\n";

std::string interaction_rows(const std::vector<CampaignInteraction>& ins, const char* what) {
    std::ostringstream s;
    for (const auto& in : ins) {
        s << "| " << what << " | " << to_string(in.metric) << " | ";
        if (!in.has_result) {
            s << "- | - | - | " << in.why_not << " |\n";
            continue;
        }
        const auto& r = in.result;
        s << r.sequences.size() << " | " << fmt("%+.4f m", r.interaction_summary.median) << " | "
          << fmt("%+.4f m", r.interaction_summary.mean) << " | Wilcoxon "
          << to_string(r.wilcoxon.method) << " W=" << fmt("%.1f", r.wilcoxon.statistic)
          << ", p=" << fmt("%.4f", r.wilcoxon.p) << " |\n";
    }
    return s.str();
}

const char* kInteractionHeader =
    "| interaction | metric | n | median I | mean I | test |\n|---|---|---:|---:|---:|---|\n";

RunRecord record_of(const AdmittedRun& r, const std::string& as_layout) {
    RunRecord rec;
    rec.path = r.id;
    rec.sequence = r.sequence;
    rec.layout = as_layout;
    rec.outcome = r.outcome;
    rec.has_eval = r.has_eval;
    rec.ate_rmse_m = r.ate_rmse_m;
    rec.rmse_z_m = r.rmse_z_m;
    return rec;
}

}  // namespace

io::Expected<ReportSummary> write_report(const std::string& results_dir,
                                         const ReportOptions& options) {
    const std::string out_dir =
        options.out_dir.empty() ? (fs::path(results_dir) / "report").string() : options.out_dir;
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) return io::Error{"cannot create " + out_dir + ": " + ec.message()};

    // The campaign copy the runner left; without it, layouts and modifiers come from jobs.csv.
    Campaign campaign;
    const std::string copy = (fs::path(results_dir) / "campaign.yaml").string();
    bool have_campaign = false;
    if (fs::is_regular_file(copy, ec)) {
        auto c = load_campaign(copy);
        if (!c) return io::Error{c.error()};
        campaign = *c;
        have_campaign = true;
    }
    auto adm = admit_campaign(campaign, results_dir);
    if (!adm) return io::Error{adm.error()};
    std::vector<std::string> layouts, modifiers;
    auto add_unique = [](std::vector<std::string>* v, const std::string& s) {
        if (std::find(v->begin(), v->end(), s) == v->end()) v->push_back(s);
    };
    if (have_campaign) {
        layouts = campaign.layouts;
        for (const auto& m : campaign.modifiers) modifiers.push_back(m.name);
    }
    for (const auto& r : adm->runs) {
        add_unique(&layouts, r.layout);
        add_unique(&modifiers, r.modifier);
    }
    const std::string baseline = campaign.baseline_layout;

    std::ostringstream md;
    md << "# plumb study report: " << (campaign.name.empty() ? results_dir : campaign.name)
       << "\n\nResults: `" << results_dir << "`, " << adm->runs.size() << " jobs, layouts "
       << layouts.size() << ", modifiers " << modifiers.size() << ". Effects are paired by "
       << "sequence (median over repeats), log ratios back-transformed as 100(e^x-1)%, treatment "
          "against `"
       << baseline << "`.\n\n## Admission: " << (adm->admitted ? "admitted" : "NOT admitted")
       << "\n\n| check | status | detail |\n|---|---|---|\n";
    for (const auto& c : adm->checks) {
        md << "| " << c.name << " | " << c.status << " | " << c.detail << " |\n";
    }
    std::size_t not_admitted = 0;
    for (const auto& r : adm->runs) not_admitted += r.admitted ? 0 : 1;
    if (not_admitted > 0) {
        md << "\nRuns not admitted (left out of the statistics):\n\n";
        for (const auto& r : adm->runs) {
            if (r.admitted) continue;
            md << "- " << r.id << ": ";
            for (std::size_t k = 0; k < r.reasons.size(); ++k)
                md << (k ? "; " : "") << r.reasons[k];
            md << "\n";
        }
    }

    // Per-sequence ATE ratios against the baseline, for the plot.
    std::ofstream ratios(out_dir + "/ate_ratios.csv");
    ratios << "modifier,layout,sequence,ate_ratio,rmse_z_ratio\n";

    for (const auto& mod : modifiers) {
        std::vector<const AdmittedRun*> cell;
        std::vector<RunRecord> records;
        for (const auto& r : adm->runs) {
            if (r.modifier != mod) continue;
            cell.push_back(&r);
            if (r.admitted) records.push_back(record_of(r, r.layout));
        }
        md << "\n## Modifier `" << mod << "`";
        for (const auto& m : campaign.modifiers) {
            if (m.name != mod) continue;
            std::string args;
            for (const auto& a : m.args) args += (args.empty() ? "" : " ") + a;
            md << (args.empty() ? " (no stream modifier)" : " (`" + args + "`)");
        }
        md << "\n\nOutcomes (R and A are shown and kept; R has no accuracy value, A keeps its "
              "metrics):\n\n"
           << outcome_table(cell, layouts);
        if (layouts.size() < 2) continue;
        std::ostringstream tables;
        bool any = false;
        for (const double margin : {0.05, 0.02}) {
            CampaignOptions opt;
            opt.baseline_layout = baseline;
            opt.tost.margin = margin;
            auto st = campaign_stats(records, opt);
            if (!st) {
                md << "\nNo statistics: " << st.error() << "\n";
                break;
            }
            if (!any) tables << "\n" << kTostHeader;
            any = true;
            tables << tost_rows(*st, margin);
            if (margin == 0.05) {
                if (!st->interactions.empty()) {
                    md << "\n2x2 factorial interaction I = FixG+Ba - FixG - FixBa + Online "
                          "(metres):\n\n"
                       << kInteractionHeader
                       << interaction_rows(st->interactions, "layouts g x b_a");
                }
            }
        }
        md << tables.str();
        // Ratios per sequence (medians over repeats), baseline present.
        std::map<std::string, std::map<std::string, std::vector<std::pair<double, double>>>> v;
        for (const auto* r : cell) {
            if (r->admitted && r->has_eval && (r->outcome == "ok" || r->outcome == "A")) {
                v[r->layout][r->sequence].push_back({r->ate_rmse_m, r->rmse_z_m});
            }
        }
        auto med = [](std::vector<std::pair<double, double>> x, bool first) {
            std::vector<double> y;
            for (const auto& p : x) y.push_back(first ? p.first : p.second);
            return summarize(y).median;
        };
        for (const auto& l : layouts) {
            if (l == baseline) continue;
            for (const auto& [seq, reps] : v[l]) {
                const auto b = v[baseline].find(seq);
                if (b == v[baseline].end()) continue;
                ratios << mod << "," << l << "," << seq << ","
                       << fmt("%.6f", med(reps, true) / med(b->second, true)) << ","
                       << fmt("%.6f", med(reps, false) / med(b->second, false)) << "\n";
            }
        }
    }
    ratios.close();

    if (!campaign.contrasts.empty()) {
        md << "\n## Contrasts (within each layout)\n";
        for (const auto& con : campaign.contrasts) {
            md << "\n### " << con.name << ": `" << con.treatment << "` against `" << con.baseline
               << "`\n\n"
               << kTostHeader;
            std::ostringstream inter;
            for (const auto& l : layouts) {
                std::vector<RunRecord> recs;
                for (const auto& r : adm->runs) {
                    if (r.layout != l || !r.admitted) continue;
                    if (r.modifier == con.baseline || r.modifier == con.treatment) {
                        recs.push_back(record_of(
                            r, r.modifier == con.baseline ? "0_baseline" : "1_treatment"));
                    }
                }
                CampaignOptions opt;
                opt.baseline_layout = "0_baseline";
                auto st = campaign_stats(recs, opt);
                if (!st) {
                    md << "| " << l << " | - | - | - | - | - | - | " << st.error() << " |\n";
                    continue;
                }
                for (auto& c : st->comparisons) c.layout = l;
                md << tost_rows(*st, opt.tost.margin);
                if (con.control_baseline.empty()) continue;
                // I = (T - B) - (CT - CB): the treatment effect beyond the control's.
                std::vector<RunRecord> four;
                for (const auto& r : adm->runs) {
                    if (r.layout != l || !r.admitted) continue;
                    const char* as = r.modifier == con.control_baseline    ? "online"
                                     : r.modifier == con.control_treatment ? "fix_g"
                                     : r.modifier == con.baseline          ? "fix_ba"
                                     : r.modifier == con.treatment         ? "fix_g_ba"
                                                                           : nullptr;
                    if (as != nullptr) four.push_back(record_of(r, as));
                }
                auto st4 = campaign_stats(four, {});
                if (st4 && !st4->interactions.empty()) {
                    inter << interaction_rows(st4->interactions, l.c_str());
                } else {
                    inter << "| " << l << " | - | - | - | - | "
                          << (st4 ? "a cell has no runs" : st4.error()) << " |\n";
                }
            }
            if (!con.control_baseline.empty()) {
                md << "\nInteraction I = (" << con.treatment << " - " << con.baseline << ") - ("
                   << con.control_treatment << " - " << con.control_baseline << "), metres:\n\n"
                   << kInteractionHeader << inter.str();
            }
        }
    }

    // Runtime audit, when the runs kept their timing columns.
    auto rt = runtime_audit(results_dir);
    std::ofstream rcsv(out_dir + "/runtime.csv");
    rcsv << "id,layout,scans,core_ms_median,match_ms_median,algebra_ms_median,match_share,"
            "algebra_share\n";
    if (rt && !rt->runs.empty()) {
        md << "\n## Runtime (first " << kRuntimeSkipScans
           << " scans excluded, corrected scans only)\n\n"
           << "| run | scans | core ms | match ms | jacobian ms | algebra ms | match share | "
              "algebra share |\n|---|---:|---:|---:|---:|---:|---:|---:|\n";
        for (const auto& r : rt->runs) {
            md << "| " << r.id << " | " << r.scans << " | " << fmt("%.3f", r.core_ms_median)
               << " | " << fmt("%.3f", r.match_ms_median) << " | "
               << fmt("%.3f", r.jacobian_ms_median) << " | " << fmt("%.3f", r.algebra_ms_median)
               << " | " << fmt("%.1f%%", 100 * r.match_share) << " | "
               << fmt("%.1f%%", 100 * r.algebra_share) << " |\n";
            rcsv << r.id << "," << r.layout << "," << r.scans << ","
                 << fmt("%.4f", r.core_ms_median) << "," << fmt("%.4f", r.match_ms_median) << ","
                 << fmt("%.4f", r.algebra_ms_median) << "," << fmt("%.5f", r.match_share) << ","
                 << fmt("%.5f", r.algebra_share) << "\n";
        }
        if (!rt->pairs.empty()) {
            md << "\nPaired " << rt->layout_b << " - " << rt->layout_a << " over "
               << rt->pairs.size() << " pair(s): median core difference "
               << fmt("%+.3f ms", rt->core_diff_median_ms) << " (" << pct(rt->core_diff_median_pct)
               << "), median algebra difference " << fmt("%+.3f ms", rt->algebra_diff_median_ms)
               << " (" << pct(rt->algebra_diff_median_pct) << ").\n";
        }
    } else {
        md << "\n## Runtime\n\nNo run gave timing";
        if (!rt) {
            md << ": " << rt.error() << "\n";
        } else {
            md << ":\n\n";
            for (const auto& s : rt->skipped) md << "- " << s << "\n";
        }
    }
    rcsv.close();

    ReportSummary summary;
    if (options.plots) {
        const std::string script = find_script(options.script);
        if (script.empty()) {
            summary.plot_message = "bench/scripts/report.py not found (give --script)";
        } else {
            const std::string cmd = options.python + " '" + script + "' '" + out_dir + "' 2>&1";
            std::FILE* pipe = ::popen(cmd.c_str(), "r");
            std::string output;
            if (pipe != nullptr) {
                char buf[512];
                while (std::fgets(buf, sizeof(buf), pipe) != nullptr) output += buf;
                const int rc = ::pclose(pipe);
                if (rc != 0) summary.plot_message = "plots skipped: " + output;
            } else {
                summary.plot_message = "plots skipped: cannot run " + options.python;
            }
            for (const char* png : {"ate_ratios.png", "runtime_shares.png"}) {
                if (fs::is_regular_file(fs::path(out_dir) / png, ec)) {
                    summary.plots.push_back((fs::path(out_dir) / png).string());
                }
            }
        }
    }
    md << "\n## Plots\n\n";
    for (const auto& p : summary.plots) {
        md << "![" << fs::path(p).stem().string() << "](" << fs::path(p).filename().string()
           << ")\n\n";
    }
    if (!summary.plot_message.empty()) md << summary.plot_message << "\n";
    summary.markdown_path = out_dir + "/report.md";
    std::ofstream(summary.markdown_path) << md.str();
    return summary;
}

}  // namespace plumb::bench
