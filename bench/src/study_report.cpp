// `plumb report` (alias `plumb study report`): the study's Markdown tables (nominal factorial,
// correction-regime boundary under dropouts, direction-factor effects, per-modifier cells,
// declared contrasts, runtime audit), outcome counts and admission, the data files the plots
// are drawn from, and the PNG plots through bench/scripts/report.py (DESIGN.md §6).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "plumb/bench/eval.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/stats.hpp"
#include "plumb/bench/study.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/trajectory_io.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

std::string fmt(const char* f, double x) {
    char b[64];
    std::snprintf(b, sizeof(b), f, x);
    return b;
}

std::string pct(double x) { return fmt("%+.2f%%", x); }

std::string p_text(double p) { return p < 1e-4 ? "<1e-4" : fmt("%.4f", p); }

std::string join(const std::vector<std::string>& v, const char* sep) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
    return s;
}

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

bool read_text(const std::string& path, std::string* out) {
    std::ifstream in(path);
    if (!in) return false;
    std::ostringstream text;
    text << in.rdbuf();
    *out = text.str();
    return true;
}

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream in(line);
    while (std::getline(in, cell, ',')) out.push_back(cell);
    if (!line.empty() && line.back() == ',') out.emplace_back();
    return out;
}

double to_double(const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    return end == s.c_str() ? kNaN : v;
}

// ---- What each modifier does, read from its replay flags ----

constexpr const char* kFactorEnabled = "estimator.direction_factor.enabled=true";
constexpr const char* kFactorSigma = "estimator.direction_factor.sigma_deg=";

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

ModifierInfo modifier_info(const StudyModifier& m) {
    ModifierInfo info;
    info.name = m.name;
    info.args_text = join(m.args, " ");
    std::vector<std::string> no_dropout, no_factor;
    for (std::size_t i = 0; i < m.args.size(); ++i) {
        const std::string& a = m.args[i];
        const std::string v = i + 1 < m.args.size() ? m.args[i + 1] : "";
        if (a == "--dropout") {
            if (auto d = io::parse_dropout(v); d) {
                info.has_dropout = true;
                info.gap_s = d->gap_s;
                info.period_s = d->period_s;
            }
            no_factor.insert(no_factor.end(), {a, v});
            ++i;
            continue;
        }
        if (a == "--set" && (v == kFactorEnabled || v.rfind(kFactorSigma, 0) == 0 ||
                             v.rfind("estimator.direction_factor.", 0) == 0)) {
            if (v == kFactorEnabled) info.factor_on = true;
            if (v.rfind(kFactorSigma, 0) == 0) info.sigma_deg = v.substr(std::strlen(kFactorSigma));
            no_dropout.insert(no_dropout.end(), {a, v});
            ++i;
            continue;
        }
        no_dropout.push_back(a);
        no_factor.push_back(a);
    }
    info.rest_no_dropout = join(no_dropout, " ");
    info.rest_no_factor = join(no_factor, " ");
    return info;
}

// ---- Paired effects of a treatment cell against a baseline cell ----

// A run whose metrics enter the pairs: admitted, scored, outcome ok or A (kept, counted).
bool accuracy_run(const AdmittedRun& r) {
    return r.admitted && r.has_eval && (r.outcome == "ok" || r.outcome == "A") &&
           std::isfinite(r.ate_rmse_m) && r.ate_rmse_m > 0.0 && std::isfinite(r.rmse_z_m) &&
           r.rmse_z_m > 0.0;
}

double metric_of(const AdmittedRun& r, CampaignMetric m) {
    return m == CampaignMetric::kAte ? r.ate_rmse_m : r.rmse_z_m;
}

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
                     double margin) {
    std::map<std::string, std::vector<double>> a, b;
    for (const auto* r : baseline) {
        if (accuracy_run(*r)) a[r->sequence].push_back(metric_of(*r, metric));
    }
    for (const auto* r : treatment) {
        if (accuracy_run(*r)) b[r->sequence].push_back(metric_of(*r, metric));
    }
    std::vector<double> va, vb;
    for (const auto& [seq, reps] : a) {
        const auto it = b.find(seq);
        if (it == b.end()) continue;
        va.push_back(summarize(reps).median);
        vb.push_back(summarize(it->second).median);
    }
    Effect e;
    e.n = va.size();
    if (e.n == 0) {
        e.why = "no sequence with accuracy values in both cells";
    } else if (e.n == 1) {
        e.single_pct = 100.0 * (vb[0] / va[0] - 1.0);
        e.single_diff_m = vb[0] - va[0];
    } else {
        TostOptions opt;
        opt.margin = margin;
        auto t = tost_log_ratio(va, vb, opt);
        if (t) {
            e.has_tost = true;
            e.tost = *t;
        } else {
            e.why = t.error();
        }
    }
    return e;
}

// "mean | 90% CI | p | verdict": four table cells.
std::string effect_cells(const Effect& e) {
    if (e.has_tost) {
        const TostResult& t = e.tost;
        return pct(t.mean_effect_pct) + " | [" + pct(t.ci_lo_pct) + ", " + pct(t.ci_hi_pct) +
               "] | " + p_text(t.p) + " | " + (t.equivalent ? "equivalent" : "not equivalent");
    }
    if (e.n == 1) return pct(e.single_pct) + " | - | - | n=1, no test";
    return "- | - | - | " + e.why;
}

// Whether the effect lies inside the margin: TOST when n >= 2, the one ratio when n == 1.
enum class Within { kYes, kNo, kUnknown };
Within within_margin(const Effect& e, double margin) {
    if (e.has_tost) return e.tost.equivalent ? Within::kYes : Within::kNo;
    if (e.n == 1) {
        const double lr = std::log1p(e.single_pct / 100.0);
        return std::fabs(lr) < std::log1p(margin) ? Within::kYes : Within::kNo;
    }
    return Within::kUnknown;
}

std::string outcome_counts(const std::vector<const AdmittedRun*>& runs) {
    std::map<std::string, std::size_t> n;
    std::size_t rejected = 0;
    for (const auto* r : runs) {
        ++n[r->outcome];
        if (!r->admitted) ++rejected;
    }
    std::string s;
    for (const auto& [k, v] : n) s += (s.empty() ? "" : ", ") + k + " " + std::to_string(v);
    if (rejected > 0) s += "; " + std::to_string(rejected) + " not admitted";
    return s.empty() ? "no runs" : s;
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

const char* kTostHeader =
    "| treatment | metric | margin | n | mean effect | 90% CI | p (TOST) | verdict | median | "
    "range | mean diff | diff range |\n"
    "|---|---|---:|---:|---:|---|---:|---|---:|---|---:|---|\n";

std::string tost_row(const std::string& label, CampaignMetric metric, double margin, std::size_t n,
                     const TostResult* t, const std::string& why) {
    std::ostringstream s;
    s << "| " << label << " | " << to_string(metric) << " | " << fmt("%.0f%%", margin * 100)
      << " | ";
    if (t == nullptr) {
        s << n << " | - | - | - | " << why << " | - | - | - | - |\n";
        return s.str();
    }
    s << t->n << " | " << pct(t->mean_effect_pct) << " | [" << pct(t->ci_lo_pct) << ", "
      << pct(t->ci_hi_pct) << "] | " << p_text(t->p) << " | "
      << (t->equivalent ? "equivalent" : "not equivalent") << " | " << pct(t->median_effect_pct)
      << " | [" << pct(t->min_effect_pct) << ", " << pct(t->max_effect_pct) << "] | "
      << fmt("%+.4f m", t->diff_m.mean) << " | [" << fmt("%+.4f", t->diff_m.min) << ", "
      << fmt("%+.4f", t->diff_m.max) << "] m |\n";
    return s.str();
}

std::string tost_rows(const CampaignStats& st, double margin) {
    std::string s;
    for (const auto& c : st.comparisons) {
        s += tost_row(c.layout, c.metric, margin, c.sequences.size(),
                      c.has_result ? &c.tost : nullptr, c.why_not);
    }
    return s;
}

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

// effects.csv: the 5% rows of every table, for the paired-effects plot.
struct EffectsCsv {
    std::ofstream out;
    void add(const std::string& section, const std::string& label, CampaignMetric metric,
             const Effect& e) {
        if (e.n == 0) return;
        out << section << "," << label << "," << to_string(metric) << "," << e.n << ",";
        if (e.has_tost) {
            const TostResult& t = e.tost;
            out << fmt("%.4f", t.mean_effect_pct) << "," << fmt("%.4f", t.ci_lo_pct) << ","
                << fmt("%.4f", t.ci_hi_pct) << "," << fmt("%.6g", t.p) << ","
                << (t.equivalent ? 1 : 0) << "\n";
        } else if (e.n == 1) {
            out << fmt("%.4f", e.single_pct) << ",,,,\n";
        } else {
            out << ",,,,\n";
        }
    }
};

// Sequence class for the boundary table: the motion in front of the suite's names
// ("vehicle_urban_vlp16_static" -> "vehicle").
std::string sequence_class(const std::string& sequence) {
    return sequence.substr(0, sequence.find('_'));
}

// ---- Per-run traces for the plots ----

struct RunFiles {
    std::string ape;      // relative to out_dir, or empty
    std::string gravity;  // relative to out_dir, or empty
    std::string note;     // why a trace is missing
};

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

io::Expected<ReportSummary> write_report(const std::string& results_dir,
                                         const ReportOptions& options) {
    std::string out_dir = options.out_dir;
    std::string md_path = options.markdown_path;
    if (out_dir.empty()) {
        if (md_path.empty()) {
            out_dir = (fs::path(results_dir) / "report").string();
        } else {
            const fs::path p(md_path);
            out_dir = (p.parent_path() / (p.stem().string() + "_files")).string();
        }
    }
    if (md_path.empty()) md_path = (fs::path(out_dir) / "report.md").string();
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) return io::Error{"cannot create " + out_dir + ": " + ec.message()};
    if (const fs::path parent = fs::path(md_path).parent_path(); !parent.empty()) {
        fs::create_directories(parent, ec);
        if (ec) return io::Error{"cannot create " + parent.string() + ": " + ec.message()};
    }
    // Links in the Markdown are relative to the Markdown file.
    const fs::path md_dir = fs::absolute(fs::path(md_path)).parent_path();
    fs::path link_dir = fs::absolute(out_dir).lexically_normal().lexically_relative(md_dir);
    if (link_dir == ".") link_dir.clear();

    // The campaign copy the runner left; without it, layouts and modifiers come from jobs.csv.
    Campaign campaign;
    const std::string copy = (fs::path(results_dir) / "campaign.yaml").string();
    bool have_campaign = false;
    if (fs::is_regular_file(copy, ec)) {
        auto c = load_campaign(copy, /*check_config_keys=*/false);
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
    std::map<std::string, ModifierInfo> info;
    for (const auto& m : modifiers) {
        StudyModifier sm{m, {}};
        bool known = false;
        for (const auto& cm : campaign.modifiers) {
            if (cm.name == m) {
                sm = cm;
                known = true;
            }
        }
        info[m] = modifier_info(sm);
        info[m].known = known;
    }
    // Runs of one (modifier, layout) cell.
    auto cell = [&](const std::string& mod, const std::string& layout) {
        std::vector<const AdmittedRun*> v;
        for (const auto& r : adm->runs) {
            if (r.modifier == mod && r.layout == layout) v.push_back(&r);
        }
        return v;
    };
    auto of_class = [](const std::vector<const AdmittedRun*>& runs, const std::string& cls) {
        if (cls.empty()) return runs;
        std::vector<const AdmittedRun*> v;
        for (const auto* r : runs) {
            if (sequence_class(r->sequence) == cls) v.push_back(r);
        }
        return v;
    };

    EffectsCsv effects;
    effects.out.open(out_dir + "/effects.csv");
    effects.out << "section,label,metric,n,mean_pct,ci_lo_pct,ci_hi_pct,p,equivalent\n";

    std::ostringstream md;
    md << "# plumb study report: " << (campaign.name.empty() ? results_dir : campaign.name)
       << "\n\nResults: `" << results_dir << "`, " << adm->runs.size() << " jobs, layouts "
       << layouts.size() << " (" << join(layouts, ", ") << "), modifiers " << modifiers.size()
       << ". Effects are paired by sequence (median over repeats), log ratios back-transformed "
          "as 100(e^x-1)%, treatment against `"
       << baseline
       << "`; TOST at the 5% margin (and 2%), verdict at alpha 0.05 (90% CI inside the "
          "margin). Outcomes R (reset: no accuracy value) and A (arc-length anomaly: metrics "
          "kept) are counted in every table, never dropped.\n\n## Admission: "
       << (adm->admitted ? "admitted" : "NOT admitted")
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
            md << "- " << r.id << ": " << join(r.reasons, "; ") << "\n";
        }
    }

    // ---- (a) nominal factorial and every modifier's cell ----
    // The nominal cell: `clean`, else the first modifier known to have no flags.
    std::string nominal;
    for (const auto& m : modifiers) {
        const bool flagless = info[m].known && info[m].args_text.empty();
        if (m == "clean" || (nominal.empty() && flagless)) nominal = m;
    }
    if (nominal.empty()) {
        md << "\n## Nominal factorial\n\nNo cell without stream modifiers in this campaign "
              "(no `clean` modifier): no nominal table.\n";
    }
    std::ofstream ratios(out_dir + "/ate_ratios.csv");
    ratios << "modifier,layout,sequence,ate_ratio,rmse_z_ratio\n";
    // The nominal cell first, then the others in campaign order.
    std::vector<std::string> ordered;
    if (!nominal.empty()) ordered.push_back(nominal);
    for (const auto& m : modifiers) {
        if (m != nominal) ordered.push_back(m);
    }
    for (const auto& mod : ordered) {
        std::vector<const AdmittedRun*> runs;
        std::vector<RunRecord> records;
        for (const auto& r : adm->runs) {
            if (r.modifier != mod) continue;
            runs.push_back(&r);
            if (r.admitted) records.push_back(record_of(r, r.layout));
        }
        const std::string& args = info[mod].args_text;
        if (mod == nominal) {
            md << "\n## Nominal factorial: continuous correction, modifier `" << mod << "`";
        } else {
            md << "\n## Modifier `" << mod << "`";
        }
        md << (!info[mod].known ? " (flags unknown: no campaign.yaml in the results)"
               : args.empty()   ? " (no stream modifier)"
                                : " (`" + args + "`)")
           << "\n\nOutcomes:\n\n"
           << outcome_table(runs, layouts);
        if (layouts.size() < 2) {
            md << "\nOne layout only: no layout comparison.\n";
            continue;
        }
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
                for (const auto& c : st->comparisons) {
                    Effect e;
                    e.n = c.sequences.size();
                    e.has_tost = c.has_result;
                    e.tost = c.tost;
                    if (!c.has_result && e.n == 1) continue;  // no value to plot
                    effects.add(mod, c.layout + " vs " + baseline, c.metric, e);
                }
                if (!st->interactions.empty()) {
                    md << "\n2x2 factorial interaction I = FixG+Ba - FixG - FixBa + Online "
                          "(metres, Wilcoxon signed-rank against 0):\n\n"
                       << kInteractionHeader
                       << interaction_rows(st->interactions, "layouts g x b_a");
                }
            }
        }
        md << tables.str();
        // Ratios per sequence (medians over repeats), baseline present.
        std::map<std::string, std::map<std::string, std::vector<const AdmittedRun*>>> v;
        for (const auto* r : runs) {
            if (accuracy_run(*r)) v[r->layout][r->sequence].push_back(r);
        }
        auto med = [](const std::vector<const AdmittedRun*>& x, CampaignMetric m) {
            std::vector<double> y;
            for (const auto* r : x) y.push_back(metric_of(*r, m));
            return summarize(y).median;
        };
        for (const auto& l : layouts) {
            if (l == baseline) continue;
            for (const auto& [seq, reps] : v[l]) {
                const auto b = v[baseline].find(seq);
                if (b == v[baseline].end()) continue;
                ratios << mod << "," << l << "," << seq << ","
                       << fmt("%.6f", med(reps, CampaignMetric::kAte) /
                                          med(b->second, CampaignMetric::kAte))
                       << ","
                       << fmt("%.6f", med(reps, CampaignMetric::kRmseZ) /
                                          med(b->second, CampaignMetric::kRmseZ))
                       << "\n";
            }
        }
    }
    ratios.close();

    // ---- (b) correction-regime boundary: each layout against the baseline per gap length ----
    md << "\n## Correction-regime boundary (periodic LiDAR dropouts)\n\n";
    {
        // Gap length -> modifier, over the dropout modifiers without the direction factor and
        // the cell they share their other flags with (G = 0).
        std::map<std::string, std::map<double, std::string>> families;
        for (const auto& m : modifiers) {
            const ModifierInfo& mi = info[m];
            if (mi.factor_on || !mi.has_dropout) continue;
            families[mi.rest_no_dropout][mi.gap_s] = m;
        }
        for (auto& [rest, by_gap] : families) {
            for (const auto& m : modifiers) {
                const ModifierInfo& mi = info[m];
                if (!mi.factor_on && !mi.has_dropout && mi.rest_no_dropout == rest &&
                    by_gap.count(0.0) == 0) {
                    by_gap[0.0] = m;
                }
            }
        }
        std::vector<std::string> classes = {""};
        std::set<std::string> seen;
        for (const auto& r : adm->runs) seen.insert(sequence_class(r.sequence));
        if (seen.size() > 1) classes.insert(classes.end(), seen.begin(), seen.end());
        if (families.empty()) {
            md << "No dropout modifiers (`--dropout G/P`) in this campaign: no boundary table.\n";
        } else if (layouts.size() < 2) {
            md << "One layout only: no layout comparison under dropouts.\n";
        }
        std::ostringstream breaks;
        for (const auto& [rest, by_gap] : families) {
            if (layouts.size() < 2) break;
            if (!rest.empty()) md << "Other flags: `" << rest << "`\n\n";
            md << "| layout | sequences | G (s) | modifier | n | ATE effect | 90% CI | p | "
                  "verdict (5%) | RMSE_z effect | 90% CI | p | verdict (5%) | outcomes |\n"
                  "|---|---|---:|---|---:|---:|---|---:|---|---:|---|---:|---|---|\n";
            for (const auto& l : layouts) {
                if (l == baseline) continue;
                for (const auto& cls : classes) {
                    std::string last_inside, first_outside, failing;
                    bool tested = false;
                    for (const auto& [gap, mod] : by_gap) {
                        const auto base = of_class(cell(mod, baseline), cls);
                        const auto treat = of_class(cell(mod, l), cls);
                        const Effect ate = paired_effect(base, treat, CampaignMetric::kAte, 0.05);
                        const Effect rz = paired_effect(base, treat, CampaignMetric::kRmseZ, 0.05);
                        const std::string gap_text = fmt("%g", gap);
                        md << "| " << l << " | " << (cls.empty() ? "all" : cls) << " | " << gap_text
                           << " | " << mod << " | " << std::max(ate.n, rz.n) << " | "
                           << effect_cells(ate) << " | " << effect_cells(rz) << " | " << l << ": "
                           << outcome_counts(treat) << "; " << baseline << ": "
                           << outcome_counts(base) << " |\n";
                        const Within wa = within_margin(ate, 0.05);
                        const Within wz = within_margin(rz, 0.05);
                        if (wa == Within::kUnknown || wz == Within::kUnknown) continue;
                        if (!first_outside.empty()) continue;
                        tested = tested || ate.has_tost;
                        if (wa == Within::kYes && wz == Within::kYes) {
                            last_inside = gap_text;
                        } else {
                            first_outside = gap_text;
                            failing = wa == Within::kNo && wz == Within::kNo ? "ATE and RMSE_z"
                                      : wa == Within::kNo                    ? "ATE"
                                                                             : "RMSE_z";
                        }
                    }
                    breaks << "- " << l << " vs " << baseline << ", "
                           << (cls.empty() ? "all sequences" : cls + " sequences") << ": ";
                    const std::string how = tested ? "equivalent (TOST 5%) on ATE and RMSE_z"
                                                   : "within +-5% on ATE and RMSE_z (n=1, no test)";
                    const std::string where = first_outside == "0" ? "G = 0 s (no dropouts)"
                                                                   : "G = " + first_outside + " s";
                    if (first_outside.empty() && last_inside.empty()) {
                        breaks << "no gap length with accuracy values in both layouts\n";
                    } else if (first_outside.empty()) {
                        breaks << how << " at every gap length up to G = " << last_inside << " s\n";
                    } else if (last_inside.empty()) {
                        breaks << "not " << (tested ? "equivalent (TOST 5%)" : "within +-5% (n=1)")
                               << " on " << failing << " already at " << where << "\n";
                    } else {
                        breaks << how << " up to G = " << last_inside << " s; breaks at " << where
                               << " (" << failing << ")\n";
                    }
                }
            }
            md << "\n";
        }
        if (!breaks.str().empty()) md << "Where equivalence breaks:\n\n" << breaks.str();
    }

    // ---- (c) direction factor: each sigma against the same cell without the factor ----
    md << "\n## Direction-factor effects (against the same flags without the factor)\n\n";
    {
        std::vector<std::pair<double, std::string>> with_factor;
        for (const auto& m : modifiers) {
            if (info[m].factor_on) with_factor.push_back({to_double(info[m].sigma_deg), m});
        }
        std::sort(with_factor.begin(), with_factor.end(), [](const auto& a, const auto& b) {
            if (std::isnan(a.first) != std::isnan(b.first)) return std::isnan(b.first);
            return a.first < b.first || (a.first == b.first && a.second < b.second);
        });
        if (with_factor.empty()) {
            md << "No modifier enables the direction factor (`--set " << kFactorEnabled
               << "`): no direction-factor table.\n";
        } else {
            std::ostringstream missing;
            md << "| sigma (deg) | layout | modifier | reference | n | ATE effect | 90% CI | p | "
                  "verdict (5%) | RMSE_z effect | 90% CI | p | verdict (5%) | outcomes |\n"
                  "|---:|---|---|---|---:|---:|---|---:|---|---:|---|---:|---|---|\n";
            for (const auto& [sigma, mod] : with_factor) {
                std::string ref;
                for (const auto& m : modifiers) {
                    if (!info[m].factor_on && info[m].rest_no_factor == info[mod].rest_no_factor) {
                        ref = m;
                    }
                }
                if (ref.empty()) {
                    missing << "- `" << mod << "`: no modifier with the same flags without the "
                            << "factor (`" << info[mod].rest_no_factor << "`)\n";
                    continue;
                }
                for (const auto& l : layouts) {
                    const auto base = cell(ref, l);
                    const auto treat = cell(mod, l);
                    const Effect ate = paired_effect(base, treat, CampaignMetric::kAte, 0.05);
                    const Effect rz = paired_effect(base, treat, CampaignMetric::kRmseZ, 0.05);
                    md << "| " << info[mod].sigma_deg << " | " << l << " | " << mod << " | " << ref
                       << " | " << std::max(ate.n, rz.n) << " | " << effect_cells(ate) << " | "
                       << effect_cells(rz) << " | factor: " << outcome_counts(treat)
                       << "; reference: " << outcome_counts(base) << " |\n";
                    const std::string label = "sigma " + info[mod].sigma_deg + " deg / " + l;
                    effects.add("direction factor vs none", label, CampaignMetric::kAte, ate);
                    effects.add("direction factor vs none", label, CampaignMetric::kRmseZ, rz);
                }
            }
            if (!missing.str().empty()) md << "\nNot compared:\n\n" << missing.str();
        }
    }

    // ---- declared contrasts ----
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
                    md << tost_row(l, CampaignMetric::kAte, opt.tost.margin, 0, nullptr,
                                   st.error());
                    continue;
                }
                for (auto& c : st->comparisons) {
                    c.layout = l;
                    Effect e;
                    e.n = c.sequences.size();
                    e.has_tost = c.has_result;
                    e.tost = c.tost;
                    if (c.has_result) effects.add(con.name, l, c.metric, e);
                }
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
    effects.out.close();

    // ---- runtime audit, when the runs kept their timing columns ----
    auto rt = runtime_audit(results_dir);
    std::ofstream rcsv(out_dir + "/runtime.csv");
    rcsv << "id,layout,scans,core_ms_median,match_ms_median,algebra_ms_median,match_share,"
            "algebra_share\n";
    if (rt && !rt->runs.empty()) {
        md << "\n## Runtime (first " << kRuntimeSkipScans
           << " scans excluded, corrected scans only; medians per run, shares of summed core "
              "time)\n\n"
           << "| run | scans | core ms | match ms | jacobian ms | algebra ms | match share | "
              "algebra share |\n|---|---:|---:|---:|---:|---:|---:|---:|\n";
        std::map<std::string, std::vector<const RunTiming*>> by_layout;
        for (const auto& r : rt->runs) {
            by_layout[r.layout].push_back(&r);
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
        if (!rt->pairs.empty()) {
            md << "\nSerial A/B pairs, A = " << rt->layout_a << ", B = " << rt->layout_b
               << " (order as run: A first in " << rt->pairs_a_first << ", B first in "
               << rt->pairs_b_first << "):\n\n"
               << "| sequence | modifier | repeat | first | A core ms | B core ms | B - A core | "
                  "A algebra ms | B algebra ms | B - A algebra |\n"
                  "|---|---|---:|---|---:|---:|---:|---:|---:|---:|\n";
            for (const auto& p : rt->pairs) {
                md << "| " << p.sequence << " | " << p.modifier << " | " << p.repeat << " | "
                   << p.first_layout << " | " << fmt("%.3f", p.a_core_ms) << " | "
                   << fmt("%.3f", p.b_core_ms) << " | " << fmt("%+.3f", p.core_diff_ms) << " | "
                   << fmt("%.3f", p.a_algebra_ms) << " | " << fmt("%.3f", p.b_algebra_ms) << " | "
                   << fmt("%+.3f", p.algebra_diff_ms) << " |\n";
            }
            md << "\nPaired " << rt->layout_b << " - " << rt->layout_a << " over "
               << rt->pairs.size() << " pair(s): median core difference "
               << fmt("%+.3f ms", rt->core_diff_median_ms) << " (" << pct(rt->core_diff_median_pct)
               << "), median algebra difference " << fmt("%+.3f ms", rt->algebra_diff_median_ms)
               << " (" << pct(rt->algebra_diff_median_pct) << ").\n";
        }
        if (!rt->skipped.empty()) {
            md << "\nWithout timing:\n\n";
            for (const auto& s : rt->skipped) md << "- " << s << "\n";
        }
    } else {
        md << "\n## Runtime\n\nNo run gave timing";
        if (!rt) {
            md << ": " << rt.error() << "\n";
        } else {
            md << " (accuracy campaigns replay with --no-timing):\n\n";
            constexpr std::size_t kShown = 6;
            for (std::size_t k = 0; k < rt->skipped.size() && k < kShown; ++k) {
                md << "- " << rt->skipped[k] << "\n";
            }
            if (rt->skipped.size() > kShown) {
                md << "- and " << rt->skipped.size() - kShown << " more\n";
            }
        }
    }
    rcsv.close();

    // ---- per-run traces: APE over time, gravity angle, LiDAR gaps ----
    std::vector<std::string> no_ape, no_gravity;
    {
        fs::create_directories(fs::path(out_dir) / "ape", ec);
        fs::create_directories(fs::path(out_dir) / "gravity", ec);
        std::ofstream runs_csv(out_dir + "/runs.csv");
        std::ofstream gaps_csv(out_dir + "/gaps.csv");
        runs_csv << "id,sequence,modifier,layout,repeat,outcome,admitted,ape,gravity,t0_s\n";
        gaps_csv << "id,start_s,end_s,kind\n";
        auto rows = read_jobs_csv((fs::path(results_dir) / "jobs.csv").string());
        std::map<std::string, std::string> dir_of;
        if (rows) {
            for (const auto& row : *rows) dir_of[row.id] = row.dir;
        }
        for (const auto& r : adm->runs) {
            const std::string run_dir =
                (fs::path(results_dir) / (dir_of.count(r.id) ? dir_of[r.id] : r.id)).string();
            std::string why;
            std::string ape = "ape/" + r.id + ".csv";
            double t0_s = kNaN;
            if (!ape_trace(run_dir, r, out_dir + "/" + ape, &t0_s, &why)) {
                no_ape.push_back(r.id + " (" + r.outcome + "): " + why);
                ape.clear();
            }
            std::vector<std::pair<double, double>> gaps;
            double last_stamp_s = kNaN;
            std::string gravity = "gravity/" + r.id + ".csv";
            if (!gravity_trace(run_dir + "/scans.csv", out_dir + "/" + gravity, &gaps,
                               &last_stamp_s, &why)) {
                no_gravity.push_back(r.id + " (" + r.outcome + "): " + why);
                gravity.clear();
            }
            // The dropout's own windows where the manifest reports them (a window at the
            // start has no scan before it to show as a gap); else the stretches without scans.
            const auto windows = dropout_windows(run_dir, t0_s, last_stamp_s);
            for (const auto& [a, b] : windows.empty() ? gaps : windows) {
                gaps_csv << r.id << "," << fmt("%.6f", a) << "," << fmt("%.6f", b) << ","
                         << (windows.empty() ? "gap" : "dropout") << "\n";
            }
            runs_csv << r.id << "," << r.sequence << "," << r.modifier << "," << r.layout << ","
                     << r.repeat << "," << r.outcome << "," << (r.admitted ? 1 : 0) << "," << ape
                     << "," << gravity << "," << (std::isfinite(t0_s) ? fmt("%.6f", t0_s) : "")
                     << "\n";
        }
    }

    ReportSummary summary;
    if (options.plots) {
        const std::string script = find_script(options.script);
        if (script.empty()) {
            summary.plot_message = "bench/scripts/report.py not found (give --script)";
        } else {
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
                if (rc != 0) summary.plot_message = "plots skipped: " + output;
            } else {
                summary.plot_message = "plots skipped: cannot run " + options.python;
            }
            for (const auto& entry : fs::directory_iterator(out_dir, ec)) {
                if (entry.path().extension() == ".png") summary.plots.push_back(entry.path());
            }
            std::sort(summary.plots.begin(), summary.plots.end());
        }
    }
    md << "\n## Plots\n\n"
       << "APE over time uses the metrics' own association and alignment (ape/<run>.csv); the "
          "gravity trace is the angle of g from its first value per scan (gravity/<run>.csv); "
          "shaded: the dropout windows the manifests report, or else LiDAR gaps, stretches "
          "without scans (gaps.csv).\n\n";
    auto caption = [](const std::string& stem) {
        if (stem == "effects") return std::string("paired effects with 90% CIs (5% margin shaded)");
        if (stem == "ate_ratios") return std::string("per-sequence ATE ratio against the baseline");
        if (stem == "runtime_shares") return std::string("shares of per-scan core time");
        if (stem.rfind("ape_", 0) == 0) return "APE over time, modifier " + stem.substr(4);
        if (stem.rfind("gravity_", 0) == 0) {
            return "gravity direction from its initial value, modifier " + stem.substr(8);
        }
        return stem;
    };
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
    summary.markdown_path = md_path;
    std::ofstream out(md_path);
    out << md.str();
    out.close();
    if (!out) return io::Error{"cannot write " + md_path};
    return summary;
}

}  // namespace plumb::bench
