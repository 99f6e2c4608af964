// Admission of a campaign's runs (DESIGN.md §6): every job has a manifest, hashes agree,
// paired runs saw the same frames, the host did not sleep, |g| kept its magnitude, removed
// states stayed put and paired runs started from the same gravity direction. Each check is
// one function over the facts read once from the results directory.
#include "plumb/bench/study/admission.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "job_keys.hpp"
#include "plumb/bench/csv.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/stats.hpp"
#include "plumb/bench/study/run.hpp"
#include "plumb/io/config.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

bool vec3(const JsonValue* v, double out[3]) {
    if (v == nullptr || !v->is_array() || v->array.size() != 3) return false;
    for (int i = 0; i < 3; ++i) {
        if (!v->array[static_cast<std::size_t>(i)].is_number()) return false;
        out[i] = v->array[static_cast<std::size_t>(i)].number;
    }
    return true;
}

const JsonValue* path_find(const JsonValue& root, std::initializer_list<const char*> keys) {
    const JsonValue* v = &root;
    for (const char* k : keys) {
        if (v == nullptr || !v->is_object()) return nullptr;
        v = v->find(k);
    }
    return v;
}

std::string str_of(const JsonValue* v) { return v != nullptr && v->is_string() ? v->string : ""; }
double num_of(const JsonValue* v) {
    return v != nullptr && v->is_number() ? v->number : std::nan("");
}

std::string fmt(const char* f, double x) {
    char b[64];
    std::snprintf(b, sizeof(b), f, x);
    return b;
}

bool removes_gravity(const std::string& layout) { return layout.rfind("fix_g", 0) == 0; }
bool removes_bias_acc(const std::string& layout) {
    return layout.rfind("fix_ba", 0) == 0 || layout.rfind("fix_g_ba", 0) == 0;
}

// Largest change of the named columns within stretches where they must stay put: the whole run
// for a removed state, from the accepted switch on for gravity, restarting at each reset (a
// reset re-initialises the state). Compared as printed text: a changed digit is a change.
struct FrozenAudit {
    std::size_t rows_checked = 0;
    std::size_t changes = 0;
    double max_change = 0.0;
};

FrozenAudit frozen_columns(const CsvTable& t, const std::vector<int>& cols, bool from_switch) {
    FrozenAudit a;
    const int c_resets = t.col("resets");
    const int c_switched = t.col("switched");
    const std::vector<std::string>* ref = nullptr;
    std::string ref_resets;
    for (const auto& row : t.rows) {
        if (from_switch && (c_switched < 0 || row[static_cast<std::size_t>(c_switched)] != "1")) {
            continue;
        }
        const std::string resets = c_resets >= 0 ? row[static_cast<std::size_t>(c_resets)] : "";
        if (ref == nullptr || resets != ref_resets) {
            ref = &row;
            ref_resets = resets;
            continue;
        }
        ++a.rows_checked;
        for (const int c : cols) {
            const auto ci = static_cast<std::size_t>(c);
            if (row[ci] != (*ref)[ci]) {
                ++a.changes;
                a.max_change =
                    std::max(a.max_change, std::fabs(to_double(row[ci]) - to_double((*ref)[ci])));
            }
        }
    }
    return a;
}

struct RunFacts {
    bool has_manifest = false;
    std::string binary_hash, config, config_hash, input_hash;
    double scan_events = std::nan(""), imu_events = std::nan("");
    std::string removed_by_modifiers;  // "name:scans_removed;..." for the pairing
    bool has_g0 = false;
    double g0[3] = {0, 0, 0};
    bool has_g_final = false;
    double g_final[3] = {0, 0, 0};
    // The initial-state perturbation the job asked for (--set estimator.init.gravity_error_*,
    // coupled_bias_acc), "none" when it asked for none: paired runs must share it.
    std::string init_perturbation = "none";
};

// The --set overrides of a job's command line (job.json "command", shell-quoted by
// job_command_line) that perturb the initial state on purpose.
std::string init_perturbation_of(const std::string& command) {
    std::vector<std::string> words;
    std::string w;
    bool quoted = false, any = false;
    for (const char c : command) {
        if (c == '\'') {
            quoted = !quoted;
            any = true;
        } else if (c == ' ' && !quoted) {
            if (any) words.push_back(w);
            w.clear();
            any = false;
        } else {
            w += c;
            any = true;
        }
    }
    if (any) words.push_back(w);
    std::string out;
    for (std::size_t i = 0; i + 1 < words.size(); ++i) {
        if (words[i] != "--set") continue;
        const std::string& kv = words[i + 1];
        for (const char* prefix : {"estimator.init.gravity_error_", "estimator.init.coupled_"}) {
            if (kv.rfind(prefix, 0) == 0) {
                out += (out.empty() ? "" : " ") + kv.substr(std::string("estimator.init.").size());
            }
        }
    }
    return out.empty() ? "none" : out;
}

void add_reason(AdmittedRun* r, const std::string& reason) {
    if (std::find(r->reasons.begin(), r->reasons.end(), reason) == r->reasons.end()) {
        r->reasons.push_back(reason);
    }
}

// What the checks read and write: the runs being admitted and the facts of each.
struct AdmissionWork {
    const Campaign& campaign;
    const std::string& results_dir;
    const std::vector<JobsCsvRow>& rows;
    Admission adm;
    std::vector<RunFacts> facts;  // per row of jobs.csv
    std::vector<CsvTable> scans;  // per row: its scans.csv
    std::vector<bool> has_scans;  // per row: scans.csv was read
    // Paired sets: the same sequence, modifier and repeat under different layouts.
    std::map<std::string, std::vector<std::size_t>> paired;

    void check(const std::string& name, const std::string& status, const std::string& detail) {
        adm.checks.push_back({name, status, detail});
    }
};

// One AdmittedRun per jobs.csv row with the facts its manifest, job.json and scans.csv give.
void read_runs(AdmissionWork& w) {
    const std::string& results_dir = w.results_dir;
    Admission& adm = w.adm;
    std::vector<RunFacts>& facts = w.facts;
    const std::vector<JobsCsvRow>* rows = &w.rows;
    std::vector<bool>& has_scans = w.has_scans;
    std::vector<CsvTable>& scans = w.scans;
    for (std::size_t i = 0; i < rows->size(); ++i) {
        const JobsCsvRow& row = (*rows)[i];
        AdmittedRun run;
        copy_job_keys(row, &run);
        const std::string dir = (fs::path(results_dir) / row.dir).string();
        std::string text;
        RunFacts& f = facts[i];
        if (!read_text(dir + "/manifest.json", &text)) {
            run.outcome = row.status == "failed" ? "failed" : "missing";
            std::string why;  // the first error line the runner or the Slurm task recorded
            if (read_text(dir + "/job.json", &text)) {
                if (auto job = parse_json(text); job && job->is_object()) {
                    why = str_of(job->find("first_error"));
                }
            }
            add_reason(&run,
                       "no manifest (job " + row.status + (why.empty() ? "" : ": " + why) + ")");
            ++adm.missing;
            adm.runs.push_back(run);
            continue;
        }
        auto json = parse_json(text);
        auto rec = parse_run_manifest(text, dir + "/manifest.json");
        if (!json || !rec) {
            run.outcome = "unreadable";
            add_reason(&run, "manifest unreadable: " + (json ? rec.error() : json.error()));
            ++adm.missing;
            adm.runs.push_back(run);
            continue;
        }
        f.has_manifest = true;
        run.outcome = rec->outcome;
        run.has_eval = rec->has_eval;
        run.ate_rmse_m = rec->ate_rmse_m;
        run.rmse_z_m = rec->rmse_z_m;
        ++adm.outcomes[run.outcome];
        f.binary_hash = str_of(json->find("binary_hash"));
        f.config = str_of(json->find("config"));
        f.config_hash = str_of(json->find("config_hash"));
        f.input_hash = str_of(json->find("input_hash"));
        f.scan_events = num_of(path_find(*json, {"counts", "scan_events"}));
        f.imu_events = num_of(path_find(*json, {"counts", "imu_events"}));
        if (const JsonValue* mods = json->find("modifiers"); mods != nullptr && mods->is_array()) {
            for (const auto& m : mods->array) {
                f.removed_by_modifiers += str_of(m.find("name")) + ":" +
                                          fmt("%.0f", num_of(m.find("scans_removed"))) + ";";
            }
        }
        f.has_g0 = vec3(path_find(*json, {"init", "gravity0_imu_mps2"}), f.g0);
        f.has_g_final = vec3(path_find(*json, {"final_state", "gravity_mps2"}), f.g_final);
        if (read_text(dir + "/job.json", &text)) {
            if (auto job = parse_json(text); job && job->is_object()) {
                f.init_perturbation = init_perturbation_of(str_of(job->find("command")));
            }
        }
        has_scans[i] = read_csv_table(dir + "/scans.csv", &scans[i]);
        adm.runs.push_back(run);
    }
}

// Every job produced a manifest.
void check_jobs_complete(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<JobsCsvRow>* rows = &w.rows;
    w.check("jobs_complete", adm.missing == 0 ? "pass" : "fail",
            std::to_string(rows->size() - adm.missing) + " of " + std::to_string(rows->size()) +
                " jobs have a manifest");
}

// Identical binary across the campaign, identical config bytes per config file, identical
// input bytes per sequence.
void check_hashes(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    auto identity = [&](const std::string& name, auto key_of, auto value_of) {
        std::map<std::string, std::set<std::string>> values;
        for (std::size_t i = 0; i < facts.size(); ++i) {
            if (facts[i].has_manifest) values[key_of(i)].insert(value_of(i));
        }
        std::string bad;
        for (const auto& [k, v] : values) {
            if (v.size() > 1)
                bad += (bad.empty() ? "" : "; ") + (k.empty() ? name : k) + " has " +
                       std::to_string(v.size()) + " hashes";
        }
        if (!bad.empty()) {
            for (std::size_t i = 0; i < facts.size(); ++i) {
                if (facts[i].has_manifest && values[key_of(i)].size() > 1) {
                    add_reason(&adm.runs[i], name + " differs within the campaign");
                }
            }
        }
        w.check(name, bad.empty() ? "pass" : "fail",
                bad.empty() ? std::to_string(values.size()) + " group(s), one hash each" : bad);
    };
    identity(
        "binary_hash", [&](std::size_t) { return std::string(); },
        [&](std::size_t i) { return facts[i].binary_hash; });
    identity(
        "config_hash", [&](std::size_t i) { return facts[i].config; },
        [&](std::size_t i) { return facts[i].config_hash; });
    identity(
        "input_hash", [&](std::size_t i) { return adm.runs[i].sequence; },
        [&](std::size_t i) { return facts[i].input_hash; });
}

// Paired sets: the same sequence, modifier and repeat under different layouts.
void group_paired_sets(AdmissionWork& w) {
    Admission& adm = w.adm;
    std::vector<RunFacts>& facts = w.facts;
    auto& paired = w.paired;
    for (std::size_t i = 0; i < adm.runs.size(); ++i) {
        if (!facts[i].has_manifest) continue;
        const auto& r = adm.runs[i];
        paired[r.sequence + "/" + r.modifier + "/r" + std::to_string(r.repeat)].push_back(i);
    }
}

// Paired runs saw the same frames: scan, IMU and removed-scan counts.
void check_frame_counts(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    const auto& paired = w.paired;
    std::string bad;
    for (const auto& [set, members] : paired) {
        std::set<std::string> counts;
        for (const std::size_t i : members) {
            counts.insert(fmt("%.0f", facts[i].scan_events) + " scans " +
                          fmt("%.0f", facts[i].imu_events) + " imu " +
                          facts[i].removed_by_modifiers);
        }
        if (counts.size() > 1) {
            bad += (bad.empty() ? "" : "; ") + set + ": " + std::to_string(counts.size()) +
                   " different frame counts";
            for (const std::size_t i : members) add_reason(&adm.runs[i], "frame counts differ");
        }
    }
    w.check("frame_counts", bad.empty() ? "pass" : "fail",
            bad.empty() ? std::to_string(paired.size()) +
                              " paired set(s): identical scan, IMU and removed-scan counts"
                        : bad);
}

// Host sleep over each job (measured by the runner around the child process).
void check_host_sleep(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    const Campaign& campaign = w.campaign;
    const std::vector<JobsCsvRow>* rows = &w.rows;
    std::string bad;
    std::size_t unknown = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < rows->size(); ++i) {
        const JobsCsvRow& row = (*rows)[i];
        if (!facts[i].has_manifest) continue;
        if (!row.sleep_known) {
            ++unknown;
            continue;
        }
        worst = std::max(worst, row.sleep_growth_s);
        if (row.sleep_growth_s > campaign.sleep_limit_s) {
            bad += (bad.empty() ? "" : "; ") + row.id + " " + fmt("%.3f s", row.sleep_growth_s);
            add_reason(&adm.runs[i], "host slept " + fmt("%.3f s", row.sleep_growth_s));
        }
    }
    std::string detail = bad.empty() ? "CLOCK_BOOTTIME - CLOCK_MONOTONIC grew at most " +
                                           fmt("%.3f s", worst) + " per job (limit " +
                                           fmt("%.3f s", campaign.sleep_limit_s) + ")"
                                     : "slept: " + bad;
    if (unknown > 0) detail += "; " + std::to_string(unknown) + " run(s) not timed by the runner";
    w.check("host_sleep", !bad.empty() ? "fail" : unknown > 0 ? "not audited" : "pass", detail);
}

// |g| within tolerance of the configured magnitude: the final state, and every scan row.
void check_gravity_norm(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    const Campaign& campaign = w.campaign;
    const std::vector<bool>& has_scans = w.has_scans;
    const std::vector<CsvTable>& scans = w.scans;
    std::map<std::string, double> magnitude;  // by config path; NaN when unreadable
    std::string bad, unaudited;
    double worst = 0.0;
    for (std::size_t i = 0; i < facts.size(); ++i) {
        const RunFacts& f = facts[i];
        if (!f.has_manifest) continue;
        if (magnitude.count(f.config) == 0) {
            auto cfg = io::load_config(f.config);
            magnitude[f.config] = cfg ? cfg->estimator.init.gravity_magnitude_mps2 : std::nan("");
        }
        const double g = magnitude[f.config];
        if (!std::isfinite(g) || !f.has_g_final) {
            unaudited += (unaudited.empty() ? "" : ", ") + adm.runs[i].id;
            continue;
        }
        double dev = std::fabs(std::sqrt(f.g_final[0] * f.g_final[0] + f.g_final[1] * f.g_final[1] +
                                         f.g_final[2] * f.g_final[2]) -
                               g);
        const CsvTable& t = scans[i];
        const int gx = t.col("g_x_mps2");
        if (has_scans[i] && gx >= 0) {
            for (const auto& row : t.rows) {
                const double x = to_double(row[static_cast<std::size_t>(gx)]);
                const double y = to_double(row[static_cast<std::size_t>(gx + 1)]);
                const double z = to_double(row[static_cast<std::size_t>(gx + 2)]);
                dev = std::max(dev, std::fabs(std::sqrt(x * x + y * y + z * z) - g));
            }
        }
        worst = std::max(worst, dev);
        if (!(dev <= campaign.gravity_tolerance_mps2)) {
            bad += (bad.empty() ? "" : "; ") + adm.runs[i].id + " " + fmt("%.3g", dev);
            add_reason(&adm.runs[i], "|g| off by " + fmt("%.3g m/s^2", dev));
        }
    }
    std::string detail = bad.empty() ? "max | |g| - configured | = " + fmt("%.3g", worst) +
                                           " m/s^2 over final states and scans.csv rows (limit " +
                                           fmt("%.3g", campaign.gravity_tolerance_mps2) + ")"
                                     : bad;
    if (!unaudited.empty()) detail += "; config or final gravity unreadable: " + unaudited;
    w.check("gravity_norm",
            !bad.empty()        ? "fail"
            : unaudited.empty() ? "pass"
                                : "not audited",
            detail);
}

// Removed states stay put. The manifest does not report them bit-exactly, so this reads
// the scans.csv traces at their printed precision (9 significant digits).
void check_removed_states(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    const std::vector<bool>& has_scans = w.has_scans;
    const std::vector<CsvTable>& scans = w.scans;
    std::string bad;
    std::size_t audited = 0;
    for (std::size_t i = 0; i < facts.size(); ++i) {
        if (!facts[i].has_manifest || !has_scans[i]) continue;
        const CsvTable& t = scans[i];
        const std::string& layout = adm.runs[i].layout;
        const int g = t.col("g_x_mps2"), ba = t.col("ba_x_mps2");
        if (g < 0 || ba < 0) continue;
        std::vector<std::pair<std::string, FrozenAudit>> parts;
        if (removes_gravity(layout))
            parts.push_back({"g", frozen_columns(t, {g, g + 1, g + 2}, false)});
        if (removes_bias_acc(layout)) {
            parts.push_back({"b_a", frozen_columns(t, {ba, ba + 1, ba + 2}, false)});
        }
        if (!removes_gravity(layout)) {
            // After an accepted matched switch gravity is fixed too.
            parts.push_back({"g after switch", frozen_columns(t, {g, g + 1, g + 2}, true)});
        }
        for (const auto& [what, a] : parts) {
            if (a.rows_checked > 0) ++audited;
            if (a.changes > 0) {
                bad += (bad.empty() ? "" : "; ") + adm.runs[i].id + " " + what + " moved " +
                       std::to_string(a.changes) + "x (max " + fmt("%.3g", a.max_change) + ")";
                add_reason(&adm.runs[i], "removed state " + what + " moved");
            }
        }
    }
    w.check("removed_states",
            !bad.empty()  ? "fail"
            : audited > 0 ? "pass"
                          : "not audited",
            (bad.empty() ? std::to_string(audited) + " removed-state trace(s) constant" : bad) +
                " (scans.csv at 9 significant digits; the manifest has no bit-exact record)");
}

// Initial gravity direction of paired runs within the tolerance. A pair shares the intended
// init perturbation (a deliberate gravity_error_deg is the same in all its runs), so only
// what the layouts themselves change is measured; runs with different perturbations are
// never compared. The detail names the sets compared.
void check_gravity0_direction(AdmissionWork& w) {
    Admission& adm = w.adm;
    const std::vector<RunFacts>& facts = w.facts;
    const Campaign& campaign = w.campaign;
    const auto& paired = w.paired;
    std::map<std::string, std::vector<std::size_t>> g0_sets;
    for (const auto& [set, members] : paired) {
        for (const std::size_t i : members) {
            if (facts[i].has_g0) {
                g0_sets[set + " [init " + facts[i].init_perturbation + "]"].push_back(i);
            }
        }
    }
    std::string bad, compared;
    double worst = 0.0;
    std::size_t sets = 0, listed = 0;
    constexpr std::size_t kListed = 8;
    for (const auto& [set, with] : g0_sets) {
        if (with.size() < 2) continue;
        ++sets;
        const double* a = facts[with[0]].g0;
        double set_worst = 0.0;
        std::string layouts = adm.runs[with[0]].layout;
        for (std::size_t k = 1; k < with.size(); ++k) {
            const double* b = facts[with[k]].g0;
            layouts += "~" + adm.runs[with[k]].layout;
            const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
            const double deg = std::acos(std::clamp(dot / (na * nb), -1.0, 1.0)) * 180.0 / kPi;
            set_worst = std::max(set_worst, deg);
            if (!(deg <= campaign.gravity_direction_tolerance_deg)) {
                bad += (bad.empty() ? "" : "; ") + set + " " + fmt("%.3f deg", deg);
                add_reason(&adm.runs[with[k]],
                           "initial gravity direction differs by " + fmt("%.3f deg", deg));
            }
        }
        worst = std::max(worst, set_worst);
        if (listed++ < kListed) {
            compared += (compared.empty() ? "" : "; ") + set + " " + layouts + " " +
                        fmt("%.4f deg", set_worst);
        }
    }
    if (listed > kListed) compared += "; and " + std::to_string(listed - kListed) + " more";
    const std::string limit =
        " (limit " + fmt("%.3f", campaign.gravity_direction_tolerance_deg) +
        " deg; a set is one sequence, modifier, repeat and intended init perturbation)";
    w.check(
        "gravity0_direction",
        !bad.empty() ? "fail"
        : sets > 0   ? "pass"
                     : "not audited",
        (bad.empty() ? std::to_string(sets) + " paired set(s), max " + fmt("%.4f", worst) + " deg"
                     : bad) +
            limit + (compared.empty() ? "" : "; compared: " + compared));
}

}  // namespace

io::Expected<Admission> admit_campaign(const Campaign& campaign, const std::string& results_dir) {
    auto rows = read_jobs_csv((fs::path(results_dir) / "jobs.csv").string());
    if (!rows) return io::Error{rows.error()};
    AdmissionWork w{campaign, results_dir, *rows, {}, {}, {}, {}, {}};
    w.facts.resize(rows->size());
    w.scans.resize(rows->size());
    w.has_scans.assign(rows->size(), false);
    read_runs(w);
    check_jobs_complete(w);
    check_hashes(w);
    group_paired_sets(w);
    check_frame_counts(w);
    check_host_sleep(w);
    check_gravity_norm(w);
    check_removed_states(w);
    check_gravity0_direction(w);
    Admission& adm = w.adm;
    for (auto& r : adm.runs) r.admitted = r.reasons.empty();
    adm.admitted = std::none_of(adm.checks.begin(), adm.checks.end(),
                                [](const AdmissionCheck& c) { return c.status == "fail"; });
    return std::move(w.adm);
}

std::string admission_json(const Admission& a) {
    JsonWriter j(2);
    j.begin_object();
    j.field("admitted", a.admitted);
    j.key("checks").begin_array();
    for (const auto& c : a.checks) {
        j.begin_object();
        j.field("name", c.name);
        j.field("status", c.status);
        j.field("detail", c.detail);
        j.end_object();
    }
    j.end_array();
    // Outcomes R and A are results, shown and kept; only invalid runs are not admitted.
    j.key("outcomes").begin_object();
    for (const auto& [k, v] : a.outcomes) j.field(k, v);
    j.end_object();
    j.field("missing", a.missing);
    j.key("runs").begin_array();
    for (const auto& r : a.runs) {
        j.begin_object();
        j.field("id", r.id);
        j.field("sequence", r.sequence);
        j.field("modifier", r.modifier);
        j.field("layout", r.layout);
        j.field("repeat", r.repeat);
        j.field("outcome", r.outcome);
        j.field("admitted", r.admitted);
        j.key("reasons").begin_array();
        for (const auto& s : r.reasons) j.value(s);
        j.end_array();
        if (r.has_eval) {
            j.field("ate_rmse_m", r.ate_rmse_m);
            j.field("rmse_z_m", r.rmse_z_m);
        }
        j.end_object();
    }
    j.end_array();
    j.end_object();
    return j.str();
}

}  // namespace plumb::bench
