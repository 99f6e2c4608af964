// Campaign files: parsing with file:line errors, expansion into the job list, command lines and
// the Slurm job array script (DESIGN.md §6).
#include "plumb/bench/study/campaign.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "plumb/bench/csv.hpp"
#include "plumb/core/layout.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/modifiers.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

struct ParseError {
    int line = -1;
    std::string key;
    std::string message;
};

int line_of(const YAML::Node& node) {
    const YAML::Mark mark = node.Mark();
    return mark.is_null() ? -1 : mark.line + 1;  // yaml-cpp counts from 0
}

std::string render(const ParseError& e, const std::string& origin) {
    std::string s = origin;
    if (e.line > 0) s += ":" + std::to_string(e.line);
    s += ": error: ";
    if (!e.key.empty()) s += e.key + ": ";
    return s + e.message;
}

// Thrown inside the parser only, caught in parse_campaign: keeps each rule one line.
struct Fail {
    ParseError error;
};

[[noreturn]] void fail(const YAML::Node& at, const std::string& key, const std::string& message) {
    throw Fail{{line_of(at), key, message}};
}

// Job ids and file names are built from these, so keep them to a portable alphabet.
bool plain_name(const std::string& s) {
    if (s.empty() || s.size() > 80) return false;
    for (const char c : s) {
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) {
            return false;
        }
    }
    return s != "." && s != ".." && s.find("__") == std::string::npos;
}

std::string scalar(const YAML::Node& node, const std::string& key) {
    if (!node.IsScalar()) fail(node, key, "expected a string");
    return node.Scalar();
}

double number(const YAML::Node& node, const std::string& key, double lo, double hi) {
    const std::string text = scalar(node, key);
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) {
        fail(node, key, "expected a number, got '" + text + "'");
    }
    if (v < lo || v > hi) {
        std::ostringstream m;
        m << "must be in [" << lo << ", " << hi << "], got " << text;
        fail(node, key, m.str());
    }
    return v;
}

int integer(const YAML::Node& node, const std::string& key, int lo, int hi) {
    const double v = number(node, key, lo, hi);
    if (v != std::floor(v)) fail(node, key, "expected an integer, got " + scalar(node, key));
    return static_cast<int>(v);
}

std::vector<std::string> string_list(const YAML::Node& node, const std::string& key) {
    std::vector<std::string> out;
    if (node.IsScalar()) {
        out.push_back(node.Scalar());
        return out;
    }
    if (!node.IsSequence()) fail(node, key, "expected a list of strings");
    for (const auto& item : node) out.push_back(scalar(item, key));
    return out;
}

bool is_number_above_zero(const std::string& text) {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    return !text.empty() && end == text.c_str() + text.size() && std::isfinite(v) && v > 0.0;
}

// The replay flags a campaign may set. The runner owns --config, --layout, --out and --gt.
void check_replay_args(const std::vector<std::string>& args, const YAML::Node& at,
                       const std::string& key, bool check_config_keys) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        if (a == "--dropout-legacy" || a == "--no-reset" || a == "--no-timing") continue;
        const bool takes_value = a == "--dropout" || a == "--range-cap" || a == "--fov-deg" ||
                                 a == "--switch" || a == "--conditioning" || a == "--set" ||
                                 a == "--start-offset-s" || a == "--align-prefix-time-s" ||
                                 a == "--align-prefix-length-m";
        if (!takes_value) {
            fail(
                at, key,
                "'" + a +
                    "' is not a campaign replay flag (--dropout G/P[@O], --dropout-legacy, "
                    "--range-cap R, --fov-deg D, --switch SPEC, --conditioning M, --set KEY=VALUE, "
                    "--start-offset-s T, --align-prefix-time-s T, --align-prefix-length-m L, "
                    "--no-reset, --no-timing)");
        }
        if (i + 1 >= args.size()) fail(at, key, a + " needs a value");
        const std::string& v = args[++i];
        if (a == "--dropout") {
            auto d = io::parse_dropout(v);
            if (!d) fail(at, key, "--dropout " + d.error());
        } else if (a == "--range-cap" || a == "--fov-deg") {
            if (!is_number_above_zero(v)) fail(at, key, a + " needs a number > 0, got '" + v + "'");
        } else if (a == "--start-offset-s" || a == "--align-prefix-time-s" ||
                   a == "--align-prefix-length-m") {
            // A dynamic start (the replay begins T s into the bag), or the scoring's prefix.
            char* end = nullptr;
            const double t = std::strtod(v.c_str(), &end);
            if (v.empty() || *end != '\0' || !std::isfinite(t) || t < 0.0) {
                fail(at, key, a + " needs a number >= 0, got '" + v + "'");
            }
        } else if (a == "--set") {
            // The key must be in the config schema; its value is checked when the job loads it.
            if (v.find('=') == std::string::npos || v.front() == '=') {
                fail(at, key, "--set needs KEY=VALUE, got '" + v + "'");
            }
            const std::string set_key = v.substr(0, v.find('='));
            bool known_key = !check_config_keys;
            for (const auto& info : io::config_keys()) known_key |= info.path == set_key;
            if (!known_key) fail(at, key, "--set " + set_key + ": not a config key");
        } else if (a == "--conditioning") {
            if (v != "conditioned" && v != "marginal") {
                fail(at, key, "--conditioning is conditioned or marginal, got '" + v + "'");
            }
        } else if (a == "--switch") {
            const std::string name = v.substr(0, v.find('='));
            const bool known =
                v == "never" || (v.find('=') != std::string::npos &&
                                 (name == "at_time_s" || name == "first_correction_gap_s" ||
                                  name == "gravity_converged"));
            if (!known) {
                fail(at, key,
                     "--switch '" + v +
                         "': expected never, at_time_s=T, first_correction_gap_s=G or "
                         "gravity_converged=SIGMA_DEG[/DURATION_S]");
            }
        }
    }
}

std::vector<std::string> split_words(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    std::string w;
    while (in >> w) out.push_back(w);
    return out;
}

void parse_sequences(const YAML::Node& node, Campaign* c) {
    if (!node.IsSequence()) fail(node, "sequences", "expected a list of {name, bag, gt, config}");
    std::set<std::string> names;
    for (const auto& item : node) {
        if (!item.IsMap())
            fail(item, "sequences", "each entry is a mapping {name, bag, gt, config}");
        StudySequence s;
        for (const auto& kv : item) {
            const std::string k = kv.first.Scalar();
            const std::string key = "sequences." + k;
            if (k == "name") {
                s.name = scalar(kv.second, key);
            } else if (k == "bag") {
                s.bag = scalar(kv.second, key);
            } else if (k == "gt") {
                s.gt = scalar(kv.second, key);
            } else if (k == "config") {
                s.config = scalar(kv.second, key);
            } else {
                fail(kv.first, key, "unknown key; known keys: name bag gt config");
            }
        }
        if (s.bag.empty()) fail(item, "sequences", "an entry needs a bag");
        if (s.config.empty()) fail(item, "sequences", "an entry needs a config");
        if (s.name.empty()) s.name = fs::path(s.bag).stem().string();
        if (!plain_name(s.name)) {
            fail(item, "sequences.name",
                 "'" + s.name + "' must be letters, digits, '_', '-', '.' (no '__')");
        }
        if (!names.insert(s.name).second)
            fail(item, "sequences.name", "duplicate '" + s.name + "'");
        c->sequences.push_back(s);
    }
}

void parse_contrasts(const YAML::Node& node, Campaign* c) {
    if (!node.IsSequence()) fail(node, "contrasts", "expected a list of contrasts");
    for (const auto& item : node) {
        if (!item.IsMap()) fail(item, "contrasts", "each entry is a mapping");
        StudyContrast s;
        s.line = line_of(item);
        for (const auto& kv : item) {
            const std::string k = kv.first.Scalar();
            const std::string key = "contrasts." + k;
            std::string* dst = k == "name"                ? &s.name
                               : k == "baseline"          ? &s.baseline
                               : k == "treatment"         ? &s.treatment
                               : k == "control_baseline"  ? &s.control_baseline
                               : k == "control_treatment" ? &s.control_treatment
                                                          : nullptr;
            if (dst == nullptr) {
                fail(kv.first, key,
                     "unknown key; known keys: name baseline treatment control_baseline "
                     "control_treatment");
            }
            *dst = scalar(kv.second, key);
        }
        if (s.name.empty() || s.baseline.empty() || s.treatment.empty()) {
            fail(item, "contrasts", "an entry needs name, baseline and treatment");
        }
        if (s.control_baseline.empty() != s.control_treatment.empty()) {
            fail(item, "contrasts", "control_baseline and control_treatment go together");
        }
        c->contrasts.push_back(s);
    }
}

Campaign parse_root(const YAML::Node& root, const std::string& origin, bool check_config_keys) {
    Campaign c;
    c.path = origin;
    if (!root.IsMap()) fail(root, "", "a campaign is a mapping (name, output, layouts, ...)");
    std::set<std::string> seen;
    YAML::Node modifiers_node, contrasts_node, layouts_node;
    for (const auto& kv : root) {
        if (!kv.first.IsScalar()) fail(kv.first, "", "keys must be plain names");
        const std::string k = kv.first.Scalar();
        const YAML::Node& v = kv.second;
        if (!seen.insert(k).second) fail(kv.first, k, "duplicate key");
        if (k == "name") {
            c.name = scalar(v, k);
            if (!plain_name(c.name)) fail(v, k, "letters, digits, '_', '-', '.' only");
        } else if (k == "output") {
            c.output = scalar(v, k);
        } else if (k == "suite") {
            c.suite = scalar(v, k);
        } else if (k == "suite_sequences") {
            c.suite_filter = string_list(v, k);
        } else if (k == "sequences") {
            parse_sequences(v, &c);
        } else if (k == "layouts") {
            layouts_node = v;
            c.layouts = string_list(v, k);
        } else if (k == "modifiers") {
            modifiers_node = v;
            if (!v.IsMap()) fail(v, k, "expected a mapping name: \"replay flags\"");
            for (const auto& m : v) {
                StudyModifier mod;
                mod.name = m.first.Scalar();
                if (!plain_name(mod.name)) {
                    fail(m.first, "modifiers." + mod.name,
                         "names are letters, digits, '_', '-', '.' (no '__')");
                }
                const std::string key = "modifiers." + mod.name;
                mod.args = m.second.IsNull() ? std::vector<std::string>{}
                                             : split_words(scalar(m.second, key));
                check_replay_args(mod.args, m.second, key, check_config_keys);
                for (const auto& other : c.modifiers) {
                    if (other.name == mod.name) fail(m.first, key, "duplicate modifier");
                }
                c.modifiers.push_back(mod);
            }
        } else if (k == "replay_args") {
            c.replay_args = split_words(scalar(v, k));
            check_replay_args(c.replay_args, v, k, check_config_keys);
        } else if (k == "contrasts") {
            contrasts_node = v;
            parse_contrasts(v, &c);
        } else if (k == "baseline_layout") {
            c.baseline_layout = scalar(v, k);
        } else if (k == "repeats") {
            c.repeats = integer(v, k, 1, 1000);
        } else if (k == "workers") {
            c.workers = integer(v, k, 1, 256);
        } else if (k == "mode") {
            const std::string m = scalar(v, k);
            if (m != "parallel" && m != "serial") fail(v, k, "parallel or serial, got '" + m + "'");
            c.mode = m == "serial" ? StudyMode::kSerial : StudyMode::kParallel;
        } else if (k == "order") {
            const std::string o = scalar(v, k);
            if (o != "grouped" && o != "alternating") {
                fail(v, k, "grouped or alternating, got '" + o + "'");
            }
            c.order = o == "alternating" ? StudyOrder::kAlternating : StudyOrder::kGrouped;
        } else if (k == "lock") {
            c.lock_path = scalar(v, k);
        } else if (k == "sleep_limit_s") {
            c.sleep_limit_s = number(v, k, 0.0, 3600.0);
        } else if (k == "gravity_tolerance_mps2") {
            c.gravity_tolerance_mps2 = number(v, k, 0.0, 1.0);
        } else if (k == "gravity_direction_tolerance_deg") {
            c.gravity_direction_tolerance_deg = number(v, k, 0.0, 90.0);
        } else {
            fail(kv.first, k,
                 "unknown key; known keys: name output suite suite_sequences sequences layouts "
                 "modifiers replay_args contrasts baseline_layout repeats workers mode order lock "
                 "sleep_limit_s gravity_tolerance_mps2 gravity_direction_tolerance_deg");
        }
    }
    if (c.name.empty()) fail(root, "name", "a campaign needs a name");
    if (c.output.empty()) fail(root, "output", "a campaign needs an output directory");
    if (c.suite.empty() && c.sequences.empty()) {
        fail(root, "sequences", "a campaign needs a suite or sequences");
    }
    if (c.layouts.empty()) fail(root, "layouts", "a campaign needs at least one layout");
    std::set<std::string> layouts;
    for (const auto& l : c.layouts) {
        core::LayoutId id{};
        if (!core::parse_layout(l, &id)) {
            fail(layouts_node, "layouts",
                 "unknown layout '" + l +
                     "' (online fix_g fix_ba fix_g_ba online_noext fix_g_noext fix_ba_noext "
                     "fix_g_ba_noext)");
        }
        if (!layouts.insert(l).second)
            fail(layouts_node, "layouts", "duplicate layout '" + l + "'");
    }
    if (c.modifiers.empty()) c.modifiers.push_back({"clean", {}});
    for (const auto& s : c.contrasts) {
        for (const std::string* m :
             {&s.baseline, &s.treatment, &s.control_baseline, &s.control_treatment}) {
            if (m->empty()) continue;
            bool found = false;
            for (const auto& mod : c.modifiers) found = found || mod.name == *m;
            if (!found) {
                throw Fail{{s.line, "contrasts." + s.name, "no modifier named '" + *m + "'"}};
            }
        }
    }
    if (c.mode == StudyMode::kSerial) c.workers = 1;
    return c;
}

std::string join_path(const std::string& dir, const std::string& file) {
    if (file.empty() || fs::path(file).is_absolute() || dir.empty()) return file;
    return (fs::path(dir) / file).lexically_normal().string();
}

io::Expected<std::vector<StudySequence>> read_suite(const std::string& dir) {
    const std::string path = (fs::path(dir) / "suite.csv").string();
    std::ifstream in(path);
    if (!in) return io::Error{"cannot open " + path + " (write it with plumb sim --suite core)"};
    std::string line;
    if (!std::getline(in, line)) return io::Error{path + ": empty"};
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto header = split_csv(line);
    auto col = [&](const char* name) -> int {
        for (std::size_t i = 0; i < header.size(); ++i) {
            if (header[i] == name) return static_cast<int>(i);
        }
        return -1;
    };
    const int c_name = col("name"), c_bag = col("bag"), c_gt = col("gt"), c_cfg = col("config");
    if (c_name < 0 || c_bag < 0 || c_cfg < 0) {
        return io::Error{path + ":1: header needs name, bag and config columns"};
    }
    std::vector<StudySequence> out;
    int n = 1;
    while (std::getline(in, line)) {
        ++n;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty() || line[0] == '#') continue;
        const auto cells = split_csv(line);
        const int need = std::max({c_name, c_bag, c_gt, c_cfg});
        if (static_cast<int>(cells.size()) <= need) {
            return io::Error{path + ":" + std::to_string(n) + ": too few columns"};
        }
        StudySequence s;
        s.name = cells[static_cast<std::size_t>(c_name)];
        s.bag = join_path(dir, cells[static_cast<std::size_t>(c_bag)]);
        if (c_gt >= 0) s.gt = join_path(dir, cells[static_cast<std::size_t>(c_gt)]);
        s.config = cells[static_cast<std::size_t>(c_cfg)];
        out.push_back(s);
    }
    return out;
}

}  // namespace

io::Expected<Campaign> parse_campaign(const std::string& yaml_text, const std::string& origin,
                                      bool check_config_keys) {
    YAML::Node root;
    try {
        root = YAML::Load(yaml_text);
    } catch (const YAML::Exception& e) {
        return io::Error{render(
            {e.mark.is_null() ? -1 : e.mark.line + 1, "", "YAML syntax error: " + e.msg}, origin)};
    }
    try {
        return parse_root(root, origin, check_config_keys);
    } catch (const Fail& f) {
        return io::Error{render(f.error, origin)};
    } catch (const YAML::Exception& e) {
        return io::Error{render({e.mark.is_null() ? -1 : e.mark.line + 1, "", e.msg}, origin)};
    }
}

io::Expected<Campaign> load_campaign(const std::string& path, bool check_config_keys) {
    std::ifstream in(path);
    if (!in) return io::Error{"cannot open campaign " + path};
    std::ostringstream text;
    text << in.rdbuf();
    return parse_campaign(text.str(), path, check_config_keys);
}

io::Expected<std::vector<StudyJob>> expand_campaign(const Campaign& campaign) {
    std::vector<StudySequence> sequences = campaign.sequences;
    if (!campaign.suite.empty()) {
        auto suite = read_suite(campaign.suite);
        if (!suite) return io::Error{suite.error()};
        std::set<std::string> wanted(campaign.suite_filter.begin(), campaign.suite_filter.end());
        std::set<std::string> found;
        for (const auto& s : *suite) {
            if (!wanted.empty() && wanted.count(s.name) == 0) continue;
            found.insert(s.name);
            sequences.push_back(s);
        }
        for (const auto& w : wanted) {
            if (found.count(w) == 0) {
                return io::Error{campaign.path + ": suite_sequences: '" + w + "' is not in " +
                                 campaign.suite + "/suite.csv"};
            }
        }
    }
    std::set<std::string> names;
    for (const auto& s : sequences) {
        if (!plain_name(s.name)) return io::Error{"sequence name '" + s.name + "' is not plain"};
        if (!names.insert(s.name).second) {
            return io::Error{"sequence '" + s.name + "' appears twice (suite and sequences?)"};
        }
        std::error_code ec;
        if (!fs::is_regular_file(s.bag, ec)) {
            return io::Error{"sequence " + s.name + ": bag " + s.bag + " not found"};
        }
        if (!fs::is_regular_file(s.config, ec)) {
            return io::Error{"sequence " + s.name + ": config " + s.config +
                             " not found (relative paths are from the working directory)"};
        }
        if (!s.gt.empty() && !fs::is_regular_file(s.gt, ec)) {
            return io::Error{"sequence " + s.name + ": ground truth " + s.gt + " not found"};
        }
    }

    std::vector<StudyJob> jobs;
    auto add = [&](const StudySequence& seq, const StudyModifier& mod, const std::string& layout,
                   int repeat) {
        StudyJob j;
        j.id = seq.name + "__" + mod.name + "__" + layout + "__r" + std::to_string(repeat);
        j.index = jobs.size();
        j.sequence = seq;
        j.modifier = mod.name;
        j.layout = layout;
        j.repeat = repeat;
        j.out_dir = (fs::path(campaign.output) / j.id).string();
        j.args = {"replay", seq.bag, "--config", seq.config,     "--layout",
                  layout,   "--out", j.out_dir,  "--no-progress"};
        if (!seq.gt.empty()) {
            j.args.push_back("--gt");
            j.args.push_back(seq.gt);
        }
        for (const auto& a : campaign.replay_args) j.args.push_back(a);
        for (const auto& a : mod.args) j.args.push_back(a);
        jobs.push_back(std::move(j));
    };
    if (campaign.order == StudyOrder::kAlternating) {
        for (const auto& seq : sequences) {
            for (const auto& mod : campaign.modifiers) {
                for (int r = 0; r < campaign.repeats; ++r) {
                    const auto& ls = campaign.layouts;
                    for (std::size_t i = 0; i < ls.size(); ++i) {
                        add(seq, mod, r % 2 == 0 ? ls[i] : ls[ls.size() - 1 - i], r);
                    }
                }
            }
        }
    } else {
        for (const auto& layout : campaign.layouts) {
            for (const auto& seq : sequences) {
                for (const auto& mod : campaign.modifiers) {
                    for (int r = 0; r < campaign.repeats; ++r) add(seq, mod, layout, r);
                }
            }
        }
    }
    return jobs;
}

std::string shell_quote(const std::string& s) {
    bool plain = !s.empty();
    for (const char c : s) {
        plain = plain && (std::isalnum(static_cast<unsigned char>(c)) ||
                          std::string("/._-=@%+:,").find(c) != std::string::npos);
    }
    if (plain) return s;
    std::string out = "'";
    for (const char c : s) {
        if (c == '\'') {
            out += "'\\''";
        } else {
            out += c;
        }
    }
    return out + "'";
}

std::string job_command_line(const std::string& binary, const StudyJob& job) {
    std::string s = shell_quote(binary);
    for (const auto& a : job.args) s += " " + shell_quote(a);
    return s;
}

}  // namespace plumb::bench
