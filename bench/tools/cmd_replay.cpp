// `plumb replay BAG --config FILE [--layout NAME] --out DIR ...`
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>

#include "plumb/bench/cli.hpp"
#include "plumb/bench/commands.hpp"
#include "plumb/bench/replay.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/core/layout.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/modifier_flags.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/prefetch_source.hpp"
#include "plumb/io/preprocess.hpp"
#include "plumb/io/rosbag2.hpp"
#include "plumb/service/any_estimator.hpp"

namespace plumb::bench {
namespace {

// The stages that run on the prefetch thread, owned together: bag -> modifiers -> preprocessing.
struct ReadStages final : io::Source {
    ReadStages(std::unique_ptr<io::BagSource> bag_in, const io::ModifierSpec& mods,
               const io::PlumbConfig& config)
        : bag(std::move(bag_in)),
          chain(*bag, mods),
          pre(chain, config.preprocess, config.estimator.max_scan_points) {}
    bool next(io::SourceEvent* event) override { return pre.next(event); }
    const io::Diagnostics& diagnostics() const override { return pre.diagnostics(); }
    std::string describe() const override { return pre.describe(); }

    std::unique_ptr<io::BagSource> bag;
    io::ModifierChain chain;
    io::PreprocessSource pre;
};

constexpr const char* kUsage =
    "usage: plumb replay BAG --config FILE --out DIR [options]\n"
    "\n"
    "Runs the estimator on a recording through the same Source as live input and writes\n"
    "DIR/trajectory.tum, DIR/scans.csv and DIR/manifest.json. BAG: a ROS1 .bag, a rosbag2\n"
    "folder (sqlite3 or MCAP, with metadata.yaml), a .db3 or an .mcap.\n"
    "\n"
    "options:\n"
    "  --config FILE      plumb YAML config (config/vlp16.yaml, ...); required\n"
    "  --out DIR          run directory (created); required\n"
    "  --layout NAME      override estimator.layout: online fix_g fix_ba fix_g_ba and *_noext,\n"
    "                     or lidar_only (no IMU: the IMU topic is not read)\n"
    "  --set KEY=VALUE    override one config key (repeatable), e.g. --set mapping.acc_cov=0.2\n"
    "  --rate R           replay at R x real time (default: as fast as possible)\n"
    "  --gt FILE          TUM ground truth to score against (default: BAG's X.gt.tum if present)\n"
    "  --save-map FILE    write the final map as a binary PCD\n"
    "  --no-progress      no progress output\n"
    "  --no-timing        write timing columns as 0 (byte-identical CSV across runs)\n"
    "  --align-prefix-time-s T    the scoring's alignment prefix ends after T s (10) ...\n"
    "  --align-prefix-length-m L  ... or L m of ground-truth path, whichever is later (30;\n"
    "                     0: by time only, as the LIO-SAM transfer campaign)\n"
    "\n"
    "health monitor (override the config's health section):\n"
    "  --switch SPEC      matched 23D->21D switch: never | at_time_s=T | first_correction_gap_s=G\n"
    "                     | gravity_converged=SIGMA_DEG[/DURATION_S]\n"
    "  --conditioning M   conditioned (default) | marginal (labelled control)\n"
    "  --no-reset         report divergences, never reset\n"
    "\n"
    "stream modifiers (IMU and ground truth untouched; counts in the manifest):\n"
    "  --start-offset-s T start T s into the bag (IMU and scans before are removed; a dynamic\n"
    "                     start where the platform moves by then)\n"
    "  --dropout G/P[@O]  remove whole scans G s every P s from O s after the stream start\n"
    "  --dropout-legacy   the dropout window is the last G s of each period\n"
    "  --range-cap R      keep points with |p| < R m (sensor frame)\n"
    "  --fov-deg D        keep points with |atan2(y, x)| < D deg\n";

bool parse_number(const std::string& text, double* out) {
    char* end = nullptr;
    *out = std::strtod(text.c_str(), &end);
    return !text.empty() && end == text.c_str() + text.size() && std::isfinite(*out);
}

// "never" | "at_time_s=T" | "first_correction_gap_s=G" | "gravity_converged=S[/D]".
bool parse_switch(const std::string& spec, core::HealthConfig* h) {
    if (spec == "never") {
        h->switch_trigger = "never";
        return true;
    }
    const std::size_t eq = spec.find('=');
    if (eq == std::string::npos) return false;
    const std::string name = spec.substr(0, eq);
    const std::string value = spec.substr(eq + 1);
    double v = 0.0;
    if (name == "at_time_s" && parse_number(value, &v) && v >= 0.0) {
        h->switch_at_time_s = v;
    } else if (name == "first_correction_gap_s" && parse_number(value, &v) && v > 0.0) {
        h->switch_gap_s = v;
    } else if (name == "gravity_converged") {
        const std::size_t slash = value.find('/');
        double d = h->switch_gravity_duration_s;
        if (!parse_number(value.substr(0, slash), &v) || !(v > 0.0)) return false;
        if (slash != std::string::npos && (!parse_number(value.substr(slash + 1), &d) || d < 0.0)) {
            return false;
        }
        h->switch_gravity_sigma_deg = v;
        h->switch_gravity_duration_s = d;
    } else {
        return false;
    }
    h->switch_trigger = name;
    return true;
}

// What the command line asked for.
struct ReplayArgs {
    ReplayOptions opt;
    std::string layout_override;
    std::vector<std::string> overrides;  // --set KEY=VALUE, applied in order
    std::string switch_spec;
    std::string conditioning;
    bool no_reset = false;
    io::ModifierSpec mods;
};

// -1: parsed; otherwise the exit code (0 after --help).
int parse_replay_args(int argc, char** argv, ReplayArgs* args) {
    ReplayOptions& opt = args->opt;
    std::string& layout_override = args->layout_override;
    std::vector<std::string>& overrides = args->overrides;
    std::string& switch_spec = args->switch_spec;
    std::string& conditioning = args->conditioning;
    bool& no_reset = args->no_reset;
    io::ModifierSpec& mods = args->mods;
    // Options that store their value / set a switch, by name.
    const std::pair<const char*, std::string*> text_options[] = {
        {"--config", &opt.config_path},    {"--out", &opt.out_dir},
        {"--layout", &layout_override},    {"--gt", &opt.gt_path},
        {"--save-map", &opt.save_map_pcd}, {"--switch", &switch_spec}};
    const std::pair<const char*, bool*> switches[] = {{"--no-reset", &no_reset}};
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) { return option_value(argc, argv, &i, "replay", name); };
        const auto text = std::find_if(std::begin(text_options), std::end(text_options),
                                       [&](const auto& o) { return a == o.first; });
        const auto flag = std::find_if(std::begin(switches), std::end(switches),
                                       [&](const auto& o) { return a == o.first; });
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        } else if (text != std::end(text_options)) {
            *text->second = value(text->first);
        } else if (flag != std::end(switches)) {
            *flag->second = true;
        } else if (a == "--set") {
            overrides.emplace_back(value("--set"));
        } else if (a == "--rate") {
            char* end = nullptr;
            const char* v = value("--rate");
            opt.rate = std::strtod(v, &end);
            if (end == v || *end != '\0' || !(opt.rate >= 0.0)) {
                std::fprintf(stderr, "plumb replay: --rate needs a number >= 0, got '%s'\n", v);
                return 2;
            }
        } else if (a == "--align-prefix-time-s" || a == "--align-prefix-length-m") {
            const char* v = value(a.c_str());
            double x = 0.0;
            if (!parse_number(v, &x) || x < 0.0) {
                std::fprintf(stderr, "plumb replay: %s needs a number >= 0, got '%s'\n", a.c_str(),
                             v);
                return 2;
            }
            (a == "--align-prefix-time-s" ? opt.eval.prefix_time_s : opt.eval.prefix_length_m) = x;
        } else if (a == "--no-progress") {
            opt.progress = false;
        } else if (a == "--no-timing") {
            opt.timing = false;
        } else if (a == "--conditioning") {
            conditioning = value("--conditioning");
            if (conditioning != "conditioned" && conditioning != "marginal") {
                std::fprintf(stderr, "plumb replay: --conditioning is conditioned or marginal\n");
                return 2;
            }
        } else if (const io::ModifierFlag f = io::modifier_flag(a); f != io::ModifierFlag::kNone) {
            const std::string v = f == io::ModifierFlag::kTakesValue ? value(a.c_str()) : "";
            if (const io::Status st = io::apply_modifier_flag(a, v, &mods); !st) {
                std::fprintf(stderr, "plumb replay: %s\n", st.error().c_str());
                return 2;
            }
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "plumb replay: unknown option '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        } else if (opt.input_path.empty()) {
            opt.input_path = a;
        } else {
            std::fprintf(stderr, "plumb replay: one input bag only ('%s')\n", a.c_str());
            return 2;
        }
    }
    if (opt.input_path.empty() || opt.config_path.empty() || opt.out_dir.empty()) {
        std::fprintf(stderr, "plumb replay: BAG, --config and --out are required\n\n%s", kUsage);
        return 2;
    }
    return -1;
}

// The config file with the overrides and the health options of the command line applied.
// 0, or the exit code after saying why (1: the file, 2: an option).
int replay_config(const ReplayArgs& args, io::PlumbConfig* out) {
    auto config = io::load_config(args.opt.config_path, args.overrides);
    if (!config) {
        std::fprintf(stderr, "plumb replay: %s\n", config.error().c_str());
        return 1;
    }
    if (!args.layout_override.empty() &&
        !core::parse_layout(args.layout_override, &config->estimator.layout)) {
        std::fprintf(stderr, "plumb replay: unknown layout '%s'\n", args.layout_override.c_str());
        return 2;
    }
    if (!core::layout_uses_imu(config->estimator.layout) && !config->common.imu_topic.empty()) {
        // The layout reads no IMU: the bag's IMU topic stays unread (common.imu_topic: "").
        std::printf("plumb replay: layout lidar_only: IMU topic %s not read\n",
                    config->common.imu_topic.c_str());
        config->common.imu_topic.clear();
    }
    if (!args.switch_spec.empty() && !parse_switch(args.switch_spec, &config->health)) {
        std::fprintf(stderr,
                     "plumb replay: --switch '%s': expected never, at_time_s=T, "
                     "first_correction_gap_s=G or gravity_converged=SIGMA_DEG[/DURATION_S]\n",
                     args.switch_spec.c_str());
        return 2;
    }
    if (!args.conditioning.empty()) config->health.switch_conditioning = args.conditioning;
    if (args.no_reset) config->health.reset_enabled = false;
    // The flags above come after the loader's checks: the smoother's are repeated here.
    if (const std::string e = service::estimator_kind_error(*config); !e.empty()) {
        std::fprintf(stderr, "plumb replay: %s\n", e.c_str());
        return 2;
    }
    if (config->uses_smoother()) {
        if (!core::layout_uses_imu(config->estimator.layout)) {
            std::fprintf(stderr,
                         "plumb replay: estimator.kind smoother needs an IMU layout (online, "
                         "fix_g, fix_ba, fix_g_ba); got lidar_only\n");
            return 2;
        }
        if (config->health.switch_trigger != "never") {
            std::fprintf(stderr,
                         "plumb replay: --switch: the matched switch is the filter's; the "
                         "smoother (estimator.kind smoother) has none\n");
            return 2;
        }
    }
    *out = std::move(*config);
    return 0;
}

// The run's result table on stdout.
void print_summary(const ReplaySummary& s, const ReplayOptions& opt, const io::PlumbConfig& cfg) {
    std::printf("\n%-22s %s\n", "outcome", s.outcome.c_str());
    if (s.imu_g_units) {
        std::printf("%-22s accelerometer in g units detected: every sample scaled by %.4f\n", "imu",
                    s.acc_scale);
    } else if (s.acc_scale != 1.0) {
        std::printf("%-22s accelerometer rescaled by %.6f (init.rescale_acc)\n", "imu",
                    s.acc_scale);
    }
    if (s.init_gave_up) {
        std::printf("%-22s never static: initialised anyway after %d moving windows\n", "init",
                    s.init_moving_windows);
    } else if (s.init_moving_windows > 0) {
        std::printf("%-22s waited %d moving windows for a static one\n", "init",
                    s.init_moving_windows);
    }
    if (s.init_ready) {
        std::printf(
            "%-22s %d samples: |a| %.4f m/s^2, tilt %.3f deg, mean gyro (bias) "
            "(%.7f, %.7f, %.7f) rad/s\n",
            "init (IMU)", s.init_samples, s.init_acc_norm_mps2, s.init_tilt_deg,
            s.init_mean_gyr_radps[0], s.init_mean_gyr_radps[1], s.init_mean_gyr_radps[2]);
    } else {
        std::printf("%-22s no static window completed\n", "init (IMU)");
    }
    std::printf("%-22s %llu imu, %llu scans\n", "events",
                static_cast<unsigned long long>(s.imu_events),
                static_cast<unsigned long long>(s.scan_events));
    std::printf("%-22s %llu processed, %llu corrected\n", "scans",
                static_cast<unsigned long long>(s.scans_processed),
                static_cast<unsigned long long>(s.corrected));
    for (const auto& [k, v] : s.rejections) {
        std::printf("%-22s %s: %llu\n", "rejected", k.c_str(), static_cast<unsigned long long>(v));
        const auto first = s.rejection_first_message.find(k);
        if (first != s.rejection_first_message.end()) {
            std::printf("%-22s   first: %s\n", "", first->second.c_str());
        }
    }
    std::printf("%-22s %.1f s sensor in %.2f s wall (x%.1f real time)\n", "throughput",
                s.sensor_duration_s, s.wall_s, s.realtime_factor);
    std::printf("%-22s p50 %.2f ms, p99 %.2f ms\n", "per-scan core time", s.core_ms_p50,
                s.core_ms_p99);
    if (s.estimator_kind == "smoother") {
        std::printf("%-22s %llu solves: p50 %.2f ms, p99 %.2f ms, max %.2f ms\n",
                    "keyframe solve time", static_cast<unsigned long long>(s.keyframe_solves),
                    s.solve_ms_p50, s.solve_ms_p99, s.solve_ms_max);
    }
    std::printf("%-22s %.2f s\n", "longest gap", s.longest_gap_s);
    if (s.switch_events > 0) {
        if (s.switched) {
            std::printf("%-22s at %.3f s (%s -> 21D family, g fixed)\n", "matched switch",
                        s.switch_stamp_s, cfg.health.switch_conditioning.c_str());
        } else {
            std::printf("%-22s refused (see manifest.json health.switch_events)\n",
                        "matched switch");
        }
    }
    if (s.resets > 0) {
        std::printf("%-22s %llu (outcome R: no accuracy value)\n", "resets",
                    static_cast<unsigned long long>(s.resets));
    }
    if (s.arc_warning) {
        std::printf("%-22s path length ratio %.3f outside [0.6, 1.6] (outcome A)\n", "warning",
                    s.est_path_length_m / s.gt_path_length_m);
    }
    if (s.has_eval) {
        std::printf("%-22s ATE %.4f m, RMSE_z %.4f m, path %.1f m (est %.1f m)\n", "accuracy",
                    s.ate_rmse_m, s.rmse_z_m, s.gt_path_length_m, s.est_path_length_m);
    }
    std::printf("%-22s %s/{trajectory.tum,scans.csv,manifest.json}\n", "written",
                opt.out_dir.c_str());
}

}  // namespace

int cmd_replay(int argc, char** argv) {
    ReplayArgs args;
    if (const int rc = parse_replay_args(argc, argv, &args); rc >= 0) return rc;
    ReplayOptions& opt = args.opt;
    const io::ModifierSpec& mods = args.mods;
    io::PlumbConfig cfg;
    if (const int rc = replay_config(args, &cfg); rc != 0) return rc;
    const io::PlumbConfig* config = &cfg;
    if (opt.gt_path.empty()) {
        // X.bag, X.mcap, X.db3 and the rosbag2 folder X/ all have X.gt.tum beside them.
        const std::string gt = ground_truth_path(opt.input_path);
        if (std::filesystem::exists(gt)) opt.gt_path = gt;
    }
    auto source = io::BagSource::open(opt.input_path, *config);
    if (!source) {
        std::fprintf(stderr, "plumb replay: %s\n", source.error().c_str());
        return 1;
    }
    opt.expected_events = (*source)->total_messages();
    // Bag reading, decoding, the modifiers and preprocessing run a few scans ahead on their
    // own thread (same order, same outputs); the estimator keeps the replay thread to itself.
    auto staged = std::make_unique<ReadStages>(std::move(*source), mods, *config);
    const io::ModifierChain& chain = staged->chain;
    if (!mods.empty()) opt.modifiers = &chain;
    // Up to 8 scans ahead (and 1024 events: a scan period at 10 Hz holds 20 IMU and 20
    // ground-truth events at 200 Hz), so the next scans are decoded while the estimator runs
    // this one, also across an MCAP chunk (4 MiB, about 7 VLP-16 clouds) decompressed at once;
    // 16 events, less than a period, made the estimator wait for each scan's decoding.
    io::PrefetchSource prefetched(std::move(staged), 1024, 8, config->estimator.max_scan_points);

    std::printf(
        "plumb replay\n  input   %s\n  source  %s\n  config  %s\n  estimator %s\n"
        "  layout  %s (%dD)\n  out     %s\n  rate    %s\n  gt      %s\n",
        opt.input_path.c_str(), chain.describe().c_str(), opt.config_path.c_str(),
        config->estimator_kind.c_str(),
        std::string(core::layout_name(config->estimator.layout)).c_str(),
        core::layout_dim(config->estimator.layout), opt.out_dir.c_str(),
        opt.rate > 0.0 ? (std::to_string(opt.rate) + "x real time").c_str() : "as fast as possible",
        opt.gt_path.empty() ? "(none)" : opt.gt_path.c_str());
    std::printf("--- effective configuration ---\n%s-------------------------------\n",
                io::dump_config(*config).c_str());
    std::fflush(stdout);

    auto result = run_replay(prefetched, *config, opt);
    if (!result) {
        std::fprintf(stderr, "plumb replay: %s\n", result.error().c_str());
        return 1;
    }
    const ReplaySummary& s = *result;
    print_summary(s, opt, *config);
    // R and A are outcomes of a completed run, not failures of the tool.
    return s.outcome == "ok" || s.outcome == "R" || s.outcome == "A" ? 0 : 1;
}

}  // namespace plumb::bench
