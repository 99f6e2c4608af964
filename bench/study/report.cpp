// `plumb report` (alias `plumb study report`): the study's Markdown tables (nominal factorial,
// correction-regime boundary under dropouts, direction-factor effects, per-modifier cells,
// declared contrasts, runtime audit), outcome counts and admission, the data files the plots
// are drawn from, and the PNG plots through bench/scripts/report.py (DESIGN.md §6).
#include "plumb/bench/study/report.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "plumb/bench/study/admission.hpp"
#include "plumb/bench/study/campaign.hpp"
#include "report_parts.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using report::ReportInputs;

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

struct ReportPaths {
    std::string out_dir;  // the data files and plots
    std::string md_path;  // the Markdown
    fs::path link_dir;    // out_dir as the Markdown links it (relative to md_path)
};

io::Expected<ReportPaths> report_paths(const std::string& results_dir,
                                       const ReportOptions& options) {
    ReportPaths p{options.out_dir, options.markdown_path, {}};
    if (p.out_dir.empty()) {
        if (p.md_path.empty()) {
            p.out_dir = (fs::path(results_dir) / "report").string();
        } else {
            const fs::path md(p.md_path);
            p.out_dir = (md.parent_path() / (md.stem().string() + "_files")).string();
        }
    }
    if (p.md_path.empty()) p.md_path = (fs::path(p.out_dir) / "report.md").string();
    std::error_code ec;
    fs::create_directories(p.out_dir, ec);
    if (ec) return io::Error{"cannot create " + p.out_dir + ": " + ec.message()};
    if (const fs::path parent = fs::path(p.md_path).parent_path(); !parent.empty()) {
        fs::create_directories(parent, ec);
        if (ec) return io::Error{"cannot create " + parent.string() + ": " + ec.message()};
    }
    // Links in the Markdown are relative to the Markdown file.
    const fs::path md_dir = fs::absolute(fs::path(p.md_path)).parent_path();
    p.link_dir = fs::absolute(p.out_dir).lexically_normal().lexically_relative(md_dir);
    if (p.link_dir == ".") p.link_dir.clear();
    return p;
}

// The campaign copy the runner left and the admission; without the copy, layouts and
// modifiers come from jobs.csv.
io::Expected<ReportInputs> report_inputs(const std::string& results_dir) {
    ReportInputs in;
    in.results_dir = results_dir;
    const std::string copy = (fs::path(results_dir) / "campaign.yaml").string();
    bool have_campaign = false;
    std::error_code ec;
    if (fs::is_regular_file(copy, ec)) {
        auto c = load_campaign(copy, /*check_config_keys=*/false);
        if (!c) return io::Error{c.error()};
        in.campaign = *c;
        have_campaign = true;
    }
    auto adm = admit_campaign(in.campaign, results_dir);
    if (!adm) return io::Error{adm.error()};
    in.adm = std::move(*adm);
    auto add_unique = [](std::vector<std::string>* v, const std::string& s) {
        if (std::find(v->begin(), v->end(), s) == v->end()) v->push_back(s);
    };
    if (have_campaign) {
        in.layouts = in.campaign.layouts;
        for (const auto& m : in.campaign.modifiers) in.modifiers.push_back(m.name);
    }
    for (const auto& r : in.adm.runs) {
        add_unique(&in.layouts, r.layout);
        add_unique(&in.modifiers, r.modifier);
    }
    in.baseline = in.campaign.baseline_layout;
    for (const auto& m : in.modifiers) {
        StudyModifier sm{m, {}};
        bool known = false;
        for (const auto& cm : in.campaign.modifiers) {
            if (cm.name == m) {
                sm = cm;
                known = true;
            }
        }
        in.info[m] = report::modifier_info(sm);
        in.info[m].known = known;
    }
    return in;
}

// The title, what the effects mean, and the admission with the runs it left out.
void write_header(const ReportInputs& in, std::ostream& md) {
    using report::join;
    const Admission& adm = in.adm;
    md << "# plumb study report: " << (in.campaign.name.empty() ? in.results_dir : in.campaign.name)
       << "\n\nResults: `" << in.results_dir << "`, " << adm.runs.size() << " jobs, layouts "
       << in.layouts.size() << " (" << join(in.layouts, ", ") << "), modifiers "
       << in.modifiers.size()
       << ". Effects are paired by sequence (median over repeats), log ratios back-transformed "
          "as 100(e^x-1)%, treatment against `"
       << in.baseline
       << "`; TOST at the 5% margin (and 2%), verdict at alpha 0.05 (90% CI inside the "
          "margin). Outcomes R (reset: no accuracy value) and A (arc-length anomaly: metrics "
          "kept) are counted in every table, never dropped.\n\n## Admission: "
       << (adm.admitted ? "admitted" : "NOT admitted")
       << "\n\n| check | status | detail |\n|---|---|---|\n";
    for (const auto& c : adm.checks) {
        md << "| " << c.name << " | " << c.status << " | " << c.detail << " |\n";
    }
    std::size_t not_admitted = 0;
    for (const auto& r : adm.runs) not_admitted += r.admitted ? 0 : 1;
    if (not_admitted > 0) {
        md << "\nRuns not admitted (left out of the statistics):\n\n";
        for (const auto& r : adm.runs) {
            if (r.admitted) continue;
            md << "- " << r.id << ": " << join(r.reasons, "; ") << "\n";
        }
    }
}

// The PNG plots through bench/scripts/report.py, into summary->plots (or a message why not).
void run_plots(const ReportOptions& options, const std::string& out_dir, ReportSummary* summary) {
    const std::string script = find_script(options.script);
    if (script.empty()) {
        summary->plot_message = "bench/scripts/report.py not found (give --script)";
        return;
    }
    std::error_code ec;
    // Old plots of an earlier report would otherwise be listed as this one's.
    for (const auto& entry : fs::directory_iterator(out_dir, ec)) {
        if (entry.path().extension() == ".png") fs::remove(entry.path(), ec);
    }
    const std::string cmd = options.python + " '" + script + "' '" + out_dir + "' 2>&1";
    std::FILE* pipe = ::popen(cmd.c_str(), "r");
    std::string output;
    if (pipe != nullptr) {
        char buf[512];
        while (std::fgets(buf, sizeof(buf), pipe) != nullptr) output += buf;
        const int rc = ::pclose(pipe);
        if (rc != 0) summary->plot_message = "plots skipped: " + output;
    } else {
        summary->plot_message = "plots skipped: cannot run " + options.python;
    }
    for (const auto& entry : fs::directory_iterator(out_dir, ec)) {
        if (entry.path().extension() == ".png") summary->plots.push_back(entry.path());
    }
    std::sort(summary->plots.begin(), summary->plots.end());
}

std::string caption(const std::string& stem) {
    if (stem == "effects") return std::string("paired effects with 90% CIs (5% margin shaded)");
    if (stem == "ate_ratios") return std::string("per-sequence ATE ratio against the baseline");
    if (stem == "runtime_shares") return std::string("shares of per-scan core time");
    if (stem.rfind("ape_", 0) == 0) return "APE over time, modifier " + stem.substr(4);
    if (stem.rfind("gravity_", 0) == 0) {
        return "gravity direction from its initial value, modifier " + stem.substr(8);
    }
    return stem;
}

void write_plots_section(const ReportSummary& summary, const fs::path& link_dir,
                         const std::vector<std::string>& no_ape,
                         const std::vector<std::string>& no_gravity, std::ostream& md) {
    md << "\n## Plots\n\n"
       << "APE over time uses the metrics' own association and alignment (ape/<run>.csv); the "
          "gravity trace is the angle of g from its first value per scan (gravity/<run>.csv); "
          "shaded: the dropout windows the manifests report, or else LiDAR gaps, stretches "
          "without scans (gaps.csv).\n\n";
    for (const auto& p : summary.plots) {
        const std::string stem = fs::path(p).stem().string();
        md << "![" << caption(stem) << "](" << (link_dir / fs::path(p).filename()).string()
           << ")\n\n";
    }
    if (!summary.plot_message.empty()) md << summary.plot_message << "\n";
    auto list_missing = [&md](const char* what, const std::vector<std::string>& v) {
        if (v.empty()) return;
        md << "\nRuns without " << what << " (" << v.size() << "):\n\n";
        for (const auto& s : v) md << "- " << s << "\n";
    };
    list_missing("an APE trace", no_ape);
    list_missing("a gravity trace", no_gravity);
}

}  // namespace

namespace report {

std::vector<const AdmittedRun*> ReportInputs::cell(const std::string& modifier,
                                                   const std::string& layout) const {
    std::vector<const AdmittedRun*> v;
    for (const auto& r : adm.runs) {
        if (r.modifier == modifier && r.layout == layout) v.push_back(&r);
    }
    return v;
}

std::vector<const AdmittedRun*> of_class(const std::vector<const AdmittedRun*>& runs,
                                         const std::string& cls) {
    if (cls.empty()) return runs;
    std::vector<const AdmittedRun*> v;
    for (const auto* r : runs) {
        if (sequence_class(r->sequence) == cls) v.push_back(r);
    }
    return v;
}

}  // namespace report

io::Expected<ReportSummary> write_report(const std::string& results_dir,
                                         const ReportOptions& options) {
    auto paths = report_paths(results_dir, options);
    if (!paths) return io::Error{paths.error()};
    const std::string& out_dir = paths->out_dir;
    auto inputs = report_inputs(results_dir);
    if (!inputs) return io::Error{inputs.error()};
    const ReportInputs& in = *inputs;

    report::EffectsCsv effects;
    effects.out.open(out_dir + "/effects.csv");
    effects.out << "section,label,metric,n,mean_pct,ci_lo_pct,ci_hi_pct,p,equivalent\n";
    std::ostringstream md;
    write_header(in, md);
    report::write_modifier_sections(in, out_dir, &effects, md);
    report::write_boundary_section(in, md);
    report::write_direction_factor_section(in, &effects, md);
    report::write_contrast_sections(in, &effects, md);
    effects.out.close();
    report::write_runtime_section(results_dir, out_dir, md);
    std::vector<std::string> no_ape, no_gravity;
    report::write_run_traces(in, out_dir, &no_ape, &no_gravity);

    ReportSummary summary;
    if (options.plots) run_plots(options, out_dir, &summary);
    write_plots_section(summary, paths->link_dir, no_ape, no_gravity, md);
    summary.markdown_path = paths->md_path;
    std::ofstream out(paths->md_path);
    out << md.str();
    out.close();
    if (!out) return io::Error{"cannot write " + paths->md_path};
    return summary;
}

}  // namespace plumb::bench
