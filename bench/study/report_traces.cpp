// Per-run traces for the report's plots: APE over time with the metrics' own association and
// alignment, the angle of g from its first value, and the LiDAR gaps or dropout windows.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "plumb/bench/csv.hpp"
#include "plumb/bench/eval.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/study/run.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/trajectory_io.hpp"
#include "report_parts.hpp"

namespace plumb::bench::report {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

// scans.csv: stamps (for the LiDAR gaps) and the angle of g from its first row.
bool gravity_trace(const std::string& scans_path, const std::string& out_path,
                   std::vector<std::pair<double, double>>* gaps, double* last_stamp_s,
                   std::string* why) {
    std::ifstream in(scans_path);
    std::string line;
    if (!in || !std::getline(in, line)) {
        *why = "no scans.csv";
        return false;
    }
    const auto header = split_csv(line);
    int c_t = -1, c_g = -1;
    for (std::size_t i = 0; i < header.size(); ++i) {
        if (header[i] == "stamp_s") c_t = static_cast<int>(i);
        if (header[i] == "g_x_mps2") c_g = static_cast<int>(i);
    }
    if (c_t < 0) {
        *why = "scans.csv has no stamp_s column";
        return false;
    }
    std::vector<double> t;
    std::vector<double> angle;
    double g0[3] = {kNaN, kNaN, kNaN};
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const auto c = split_csv(line);
        if (c.size() != header.size()) continue;  // a torn last line of a killed run
        t.push_back(to_double(c[static_cast<std::size_t>(c_t)]));
        if (c_g < 0 || static_cast<std::size_t>(c_g + 2) >= c.size()) continue;
        double g[3];
        for (int k = 0; k < 3; ++k) g[k] = to_double(c[static_cast<std::size_t>(c_g + k)]);
        if (!std::isfinite(g0[0])) std::copy(g, g + 3, g0);
        const double dot = g[0] * g0[0] + g[1] * g0[1] + g[2] * g0[2];
        const double n = std::sqrt((g[0] * g[0] + g[1] * g[1] + g[2] * g[2]) *
                                   (g0[0] * g0[0] + g0[1] * g0[1] + g0[2] * g0[2]));
        angle.push_back(n > 0.0 ? std::acos(std::clamp(dot / n, -1.0, 1.0)) * 180.0 / kPi : kNaN);
    }
    // A gap is a stretch without scans clearly longer than the scan period: dropped scans
    // (a dropout modifier) or a recording gap.
    std::vector<double> dt;
    for (std::size_t k = 1; k < t.size(); ++k) dt.push_back(t[k] - t[k - 1]);
    if (!dt.empty()) {
        const double limit = std::max(0.5, 3.0 * summarize(dt).median);
        for (std::size_t k = 1; k < t.size(); ++k) {
            if (t[k] - t[k - 1] > limit) gaps->push_back({t[k - 1], t[k]});
        }
    }
    if (!t.empty()) *last_stamp_s = t.back();
    if (c_g < 0 || angle.size() != t.size()) {
        *why = "scans.csv has no g_x_mps2..g_z_mps2 columns";
        return false;
    }
    std::ofstream out(out_path);
    out << "t_s,angle_deg\n";
    for (std::size_t k = 0; k < t.size(); ++k) {
        out << fmt("%.6f", t[k]) << "," << fmt("%.6f", angle[k]) << "\n";
    }
    return static_cast<bool>(out);
}

// The dropout windows the manifest's modifiers report ("G/P@O", "... (last G s of each
// period)"), counted from start_s (the ground truth's first pose: the stream's start within an
// IMU period) up to end_s. Empty when the run had no dropout.
std::vector<std::pair<double, double>> dropout_windows(const std::string& run_dir, double start_s,
                                                       double end_s) {
    std::vector<std::pair<double, double>> out;
    std::string text;
    if (!std::isfinite(start_s) || !std::isfinite(end_s) ||
        !read_text(run_dir + "/manifest.json", &text)) {
        return out;
    }
    auto json = parse_json(text);
    const JsonValue* mods = json && json->is_object() ? json->find("modifiers") : nullptr;
    if (mods == nullptr || !mods->is_array()) return out;
    for (const auto& m : mods->array) {
        const JsonValue* name = m.find("name");
        const JsonValue* params = m.find("params");
        if (name == nullptr || !name->is_string() || name->string != "dropout" ||
            params == nullptr || !params->is_string()) {
            continue;
        }
        const std::string& p = params->string;
        auto spec = io::parse_dropout(p.substr(0, p.find(' ')));
        if (!spec) continue;
        const bool last = p.find("last G s") != std::string::npos;
        for (double t = start_s + spec->offset_s; t < end_s; t += spec->period_s) {
            const double a = last ? t + spec->period_s - spec->gap_s : t;
            if (a < end_s) out.push_back({a, a + spec->gap_s});
        }
    }
    return out;
}

// Per-pose errors with the replay's own evaluation options (the metrics' association and
// alignment), against the ground truth the manifest names.
bool ape_trace(const std::string& run_dir, const AdmittedRun& run, const std::string& out_path,
               double* gt_start_s, std::string* why) {
    if (run.outcome == "R") {
        *why = "outcome R (reset): no accuracy value";
        return false;
    }
    std::string text;
    if (!read_text(run_dir + "/manifest.json", &text)) {
        *why = "no manifest";
        return false;
    }
    auto json = parse_json(text);
    const JsonValue* eval = json && json->is_object() ? json->find("eval") : nullptr;
    const JsonValue* gt = eval != nullptr && eval->is_object() ? eval->find("gt") : nullptr;
    if (gt == nullptr || !gt->is_string() || gt->string.empty()) {
        *why = "manifest names no ground truth";
        return false;
    }
    auto g = io::read_trajectory(gt->string, io::TrajectoryFormat::kTum);
    if (!g) {
        *why = "ground truth " + gt->string + ": " + g.error();
        return false;
    }
    // The stream's start for the plots' time axis: a dropout may remove the first scans.
    if (!g->empty()) *gt_start_s = g->front().stamp_s;
    auto e = io::read_trajectory(run_dir + "/trajectory.tum", io::TrajectoryFormat::kTum);
    if (!e) {
        *why = "trajectory.tum: " + e.error();
        return false;
    }
    const EvalResult r = evaluate(*g, *e, EvalOptions{});
    if (!r.ok()) {
        *why = r.message;
        return false;
    }
    const io::Status w = write_ape_csv(out_path, r);
    if (!w) *why = w.error();
    return w.ok();
}

}  // namespace

void write_run_traces(const ReportInputs& in, const std::string& out_dir,
                      std::vector<std::string>* no_ape, std::vector<std::string>* no_gravity) {
    std::error_code ec;
    fs::create_directories(fs::path(out_dir) / "ape", ec);
    fs::create_directories(fs::path(out_dir) / "gravity", ec);
    std::ofstream runs_csv(out_dir + "/runs.csv");
    std::ofstream gaps_csv(out_dir + "/gaps.csv");
    runs_csv << "id,sequence,modifier,layout,repeat,outcome,admitted,ape,gravity,t0_s\n";
    gaps_csv << "id,start_s,end_s,kind\n";
    auto rows = read_jobs_csv((fs::path(in.results_dir) / "jobs.csv").string());
    std::map<std::string, std::string> dir_of;
    if (rows) {
        for (const auto& row : *rows) dir_of[row.id] = row.dir;
    }
    for (const auto& r : in.adm.runs) {
        const std::string run_dir =
            (fs::path(in.results_dir) / (dir_of.count(r.id) ? dir_of[r.id] : r.id)).string();
        std::string why;
        std::string ape = "ape/" + r.id + ".csv";
        double t0_s = kNaN;
        if (!ape_trace(run_dir, r, out_dir + "/" + ape, &t0_s, &why)) {
            no_ape->push_back(r.id + " (" + r.outcome + "): " + why);
            ape.clear();
        }
        std::vector<std::pair<double, double>> gaps;
        double last_stamp_s = kNaN;
        std::string gravity = "gravity/" + r.id + ".csv";
        if (!gravity_trace(run_dir + "/scans.csv", out_dir + "/" + gravity, &gaps, &last_stamp_s,
                           &why)) {
            no_gravity->push_back(r.id + " (" + r.outcome + "): " + why);
            gravity.clear();
        }
        // The dropout's own windows where the manifest reports them (a window at the start has
        // no scan before it to show as a gap); else the stretches without scans.
        const auto windows = dropout_windows(run_dir, t0_s, last_stamp_s);
        for (const auto& [a, b] : windows.empty() ? gaps : windows) {
            gaps_csv << r.id << "," << fmt("%.6f", a) << "," << fmt("%.6f", b) << ","
                     << (windows.empty() ? "gap" : "dropout") << "\n";
        }
        runs_csv << r.id << "," << r.sequence << "," << r.modifier << "," << r.layout << ","
                 << r.repeat << "," << r.outcome << "," << (r.admitted ? 1 : 0) << "," << ape << ","
                 << gravity << "," << (std::isfinite(t0_s) ? fmt("%.6f", t0_s) : "") << "\n";
    }
}

}  // namespace plumb::bench::report
