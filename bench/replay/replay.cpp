#include "plumb/bench/replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <thread>

#include "plumb/bench/eval.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/io/preprocess.hpp"
#include "plumb/io/trajectory_io.hpp"

namespace plumb::bench {

namespace {

using Clock = std::chrono::steady_clock;

// Per-phase wall time of one scan, read at the core's phase boundaries.
class PhaseTimer final : public core::PhaseObserver {
  public:
    void reset() { total_ms_.fill(0.0); }
    void on_phase(core::Phase phase, bool begin) noexcept override {
        const auto i = static_cast<std::size_t>(phase);
        if (begin) {
            start_[i] = Clock::now();
        } else {
            total_ms_[i] +=
                std::chrono::duration<double, std::milli>(Clock::now() - start_[i]).count();
        }
    }
    double ms(core::Phase p) const { return total_ms_[static_cast<std::size_t>(p)]; }
    double total_ms() const {
        double sum = 0.0;
        for (double v : total_ms_) sum += v;
        return sum;
    }

  private:
    std::array<Clock::time_point, core::kNumPhases> start_{};
    std::array<double, core::kNumPhases> total_ms_{};
};

double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// Binary little-endian PCD (x y z float32) that PCL tools and CloudCompare open.
bool write_pcd(const std::string& path, const core::VoxelMap& map) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return false;
    const std::size_t n = map.num_points();
    std::fprintf(f,
                 "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n"
                 "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %zu\nHEIGHT 1\n"
                 "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %zu\nDATA binary\n",
                 n, n);
    bool ok = true;
    std::size_t written = 0;
    map.for_each_point([&](const Eigen::Vector3f& p) {
        if (written < n) ok = ok && std::fwrite(p.data(), sizeof(float), 3, f) == 3;
        ++written;
    });
    return std::fclose(f) == 0 && ok && written == n;
}

class Progress {
  public:
    Progress(bool enabled, std::uint64_t total) : enabled_(enabled), total_(total) {
        tty_ = isatty(fileno(stderr)) != 0;
    }
    void update(std::uint64_t done, double sensor_s, double wall_s, bool force = false) {
        if (!enabled_ || total_ == 0) return;
        const double frac = std::min(1.0, static_cast<double>(done) / static_cast<double>(total_));
        const double rt = wall_s > 0.0 ? sensor_s / wall_s : 0.0;
        const double eta = frac > 0.0 ? wall_s * (1.0 - frac) / frac : 0.0;
        if (tty_) {
            if (!force && wall_s - last_s_ < 0.1) return;
            last_s_ = wall_s;
            constexpr int kWidth = 30;
            const int fill = static_cast<int>(frac * kWidth);
            std::fprintf(stderr, "\r[%-*s] %5.1f%%  %7.1f s sensor  x%6.1f real time  ETA %5.0f s",
                         kWidth, std::string(static_cast<std::size_t>(fill), '=').c_str(),
                         100.0 * frac, sensor_s, rt, eta);
            if (force) std::fputc('\n', stderr);
        } else {
            const int decile = static_cast<int>(frac * 10.0);
            if (decile <= last_decile_ && !force) return;
            last_decile_ = decile;
            std::fprintf(stderr, "replay: %3.0f%% sensor %.1f s, x%.1f real time, ETA %.0f s\n",
                         100.0 * frac, sensor_s, rt, eta);
        }
    }

  private:
    bool enabled_;
    std::uint64_t total_;
    bool tty_ = false;
    double last_s_ = -1.0;
    int last_decile_ = -1;
};

std::string self_exe() {
    std::error_code ec;
    const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::string() : p.string();
}

void write_vec(JsonWriter* j, const char* key, const Eigen::Vector3d& v) {
    j->key(key).begin_array();
    for (int i = 0; i < 3; ++i) j->value(v(i));
    j->end_array();
}

// The health monitor's accounting and events (DESIGN.md §3) for the manifest.
void write_health(JsonWriter* j, const core::Estimator& est, const core::HealthConfig& cfg) {
    const core::HealthStatus h = est.health();
    const core::CorrectionStats& c = est.corrections();
    j->key("health").begin_object();
    j->field("switch_trigger", cfg.switch_trigger);
    j->field("conditioning", cfg.switch_conditioning);
    j->field("level", std::string(core::to_string(h.level)));
    j->field("bits", static_cast<std::uint64_t>(h.bits));
    j->field("resets", h.resets);
    j->key("resets_by_reason").begin_object();
    for (int i = 0; i < core::kNumDivergenceReasons; ++i) {
        const auto reason = static_cast<core::DivergenceReason>(i);
        j->field(core::to_string(reason), est.resets_by_reason()[static_cast<std::size_t>(i)]);
    }
    j->end_object();
    j->key("reset_events").begin_array();
    for (const core::ResetEvent& e : est.reset_events()) {
        j->begin_object();
        j->field("stamp_s", e.stamp_s);
        j->field("reason", std::string(core::to_string(e.reason)));
        j->field("value", e.value);
        j->field("limit", e.limit);
        j->field("map_cleared", e.map_cleared);
        j->field("healthy_stamp_s", e.healthy_stamp_s);
        write_vec(j, "pos_world_m", e.pos_world_m);
        j->field("layout", std::string(core::layout_name(e.layout)));
        j->end_object();
    }
    j->end_array();
    j->key("switch_events").begin_array();
    for (const core::SwitchEvent& e : est.switch_events()) {
        j->begin_object();
        j->field("stamp_s", e.stamp_s);
        j->field("since_start_s", e.since_start_s);
        j->field("cause", std::string(core::to_string(e.cause)));
        j->field("accepted", e.accepted);
        j->field("refusal", std::string(e.refusal != nullptr ? e.refusal : ""));
        j->field("conditioning", std::string(core::conditioning_name(e.mode)));
        write_vec(j, "gravity_mps2", e.gravity_mps2);
        j->key("p_gg_rad2").begin_array();
        for (int i = 0; i < 4; ++i) j->value(e.p_gg(i / 2, i % 2));
        j->end_array();
        j->field("cross_norm_f", e.cross_norm_f);
        j->field("min_eigenvalue", e.min_eigenvalue);
        j->field("gap_s", e.gap_s);
        j->field("layout_before", std::string(core::layout_name(e.layout_before)));
        j->field("layout_after", std::string(core::layout_name(e.layout_after)));
        j->end_object();
    }
    j->end_array();
    j->key("corrections").begin_object();
    j->field("accepted", c.corrections);
    j->field("not_converged", c.corrections_not_converged);
    j->field("rejected", c.rejections_total);
    j->key("rejections").begin_object();
    for (int i = 0; i < core::kNumRejectReasons; ++i) {
        j->field(core::to_string(static_cast<core::RejectReason>(i)),
                 c.rejections[static_cast<std::size_t>(i)]);
    }
    j->end_object();
    j->field("current_gap_s", h.current_gap_s);
    j->field("longest_gap_s", c.longest_gap_s);
    j->key("gap_histogram_edges_s").begin_array();
    for (double e : core::kGapBinEdges) j->value(e);
    j->end_array();
    j->key("gap_histogram").begin_array();
    for (std::uint64_t n : c.gap_histogram) j->value(n);
    j->end_array();
    j->end_object();
    j->end_object();
}

}  // namespace

bool arc_ratio_ok(double est_path_length_m, double gt_path_length_m) {
    if (!(gt_path_length_m > 0.0)) return true;  // nothing to compare with
    const double ratio = est_path_length_m / gt_path_length_m;
    return ratio >= 0.6 && ratio <= 1.6;
}

std::string file_hash(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "";
    std::uint64_t h = 1469598103934665603ULL;
    std::array<char, 1 << 16> buf{};
    while (in) {
        in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
        const std::streamsize n = in.gcount();
        for (std::streamsize i = 0; i < n; ++i) {
            h ^= static_cast<unsigned char>(buf[static_cast<std::size_t>(i)]);
            h *= 1099511628211ULL;
        }
    }
    char hex[17];
    std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
    return hex;
}

io::Expected<ReplaySummary> run_replay(io::Source& source, const io::PlumbConfig& config,
                                       const ReplayOptions& options) {
    std::error_code ec;
    std::filesystem::create_directories(options.out_dir, ec);
    if (ec) return io::Error{"cannot create " + options.out_dir + ": " + ec.message()};
    const std::string traj_path = options.out_dir + "/trajectory.tum";
    const std::string csv_path = options.out_dir + "/scans.csv";
    std::FILE* traj = std::fopen(traj_path.c_str(), "w");
    std::FILE* csv = std::fopen(csv_path.c_str(), "w");
    if (traj == nullptr || csv == nullptr) {
        if (traj != nullptr) std::fclose(traj);
        if (csv != nullptr) std::fclose(csv);
        return io::Error{"cannot write into " + options.out_dir};
    }
    std::fprintf(traj, "# plumb trajectory: t x y z qx qy qz qw (IMU frame in world)\n");
    std::fprintf(
        csv,
        "stamp_s,status,points_in,points_down,effective,iterations,converged,dim,gap_s,"
        "pre_ms,core_ms,match_ms,jacobian_ms,algebra_ms,map_points,vel_x_mps,vel_y_mps,vel_z_mps,"
        "bg_x_radps,bg_y_radps,bg_z_radps,ba_x_mps2,ba_y_mps2,ba_z_mps2,g_x_mps2,g_y_mps2,"
        "g_z_mps2,level,resets,switched,current_gap_s,nis,dir_before_deg,dir_after_deg\n");

    core::Estimator estimator(config.estimator, config.health);
    io::Preprocessor preprocessor(config.preprocess, config.estimator.max_scan_points);
    io::Diagnostics diag;
    ReplaySummary summary;
    PhaseTimer timer;
    std::vector<double> core_ms;
    core::Scan down;
    down.points.reserve(config.estimator.max_scan_points);
    io::SourceEvent event;
    io::Trajectory gt_from_source;  // ground-truth events of the source, if it has any
    // Preprocessing facts of each scan the estimator holds, oldest first: the estimator
    // processes (or drops) its pending scans in the same order, so the front belongs to the next
    // result.
    struct QueuedScan {
        std::size_t points_raw;
        double pre_ms;
    };
    std::deque<QueuedScan> queued;
    double first_stamp = std::nan("");
    double last_stamp = 0.0;
    const auto wall0 = Clock::now();
    std::uint64_t events = 0;
    Progress progress(options.progress, options.expected_events);

    auto handle_result = [&](const core::UpdateResult& r) {
        ++summary.scans_processed;
        ++summary.scan_status[core::to_string(r.status)];
        QueuedScan info{0, 0.0};
        if (!queued.empty()) {
            info = queued.front();
            queued.pop_front();
        }
        // gap_s: T_k for a correction (or the map's initialisation), the current gap for a
        // rejection, as the core's correction accounting books it.
        const double gap = r.gap_s;
        if (r.status == core::ScanStatus::kCorrected) ++summary.corrected;
        const core::NavState& x = estimator.state();
        io::StampedPose pose;
        pose.stamp_s = r.stamp_s;
        pose.pos_m = x.pos_world_m;
        pose.q = Eigen::Quaterniond(x.R_world_imu).normalized();
        io::write_tum_line(traj, pose);
        const double core_total = timer.total_ms();
        if (r.status == core::ScanStatus::kCorrected) core_ms.push_back(core_total);
        const bool t = options.timing;
        std::fprintf(csv, "%.9f,%s,%zu,%zu,%d,%d,%d,%d,%.6f,%.4f,%.4f,%.4f,%.4f,%.4f,%zu",
                     r.stamp_s, core::to_string(r.status), info.points_raw,
                     static_cast<std::size_t>(r.points_in), r.effective_points, r.iterations,
                     r.converged ? 1 : 0, estimator.dim(), gap, t ? info.pre_ms : 0.0,
                     t ? core_total : 0.0, t ? timer.ms(core::Phase::kMatch) : 0.0,
                     t ? timer.ms(core::Phase::kJacobian) : 0.0,
                     t ? timer.ms(core::Phase::kSolve) : 0.0, r.map_points);
        // State traces (velocity, biases, gravity) for plots and audits.
        for (const Eigen::Vector3d* v :
             {&x.vel_world_mps, &x.bias_gyr_radps, &x.bias_acc_mps2, &x.gravity_world_mps2}) {
            std::fprintf(csv, ",%.9g,%.9g,%.9g", v->x(), v->y(), v->z());
        }
        const bool anchored = r.status == core::ScanStatus::kCorrected ||
                              r.status == core::ScanStatus::kMapInitialized;
        std::fprintf(csv, ",%s,%llu,%d,%.6f,%.6g", core::to_string(r.health_level),
                     static_cast<unsigned long long>(estimator.resets()), r.switched ? 1 : 0,
                     anchored ? 0.0 : gap, r.innovation_nis);
        // Gravity-direction factor residuals (DESIGN.md §2); nan when it was not applied.
        if (r.direction_applied) {
            std::fprintf(csv, ",%.6f,%.6f\n", r.direction_residual_before_deg,
                         r.direction_residual_after_deg);
        } else {
            std::fprintf(csv, ",nan,nan\n");
        }
    };
    auto poll_all = [&](bool flush) {
        core::UpdateResult r;
        for (;;) {
            timer.reset();
            const bool got = flush ? estimator.flush(&r, &timer) : estimator.poll(&r, &timer);
            if (!got) break;
            handle_result(r);
        }
    };

    while (source.next(&event)) {
        ++events;
        double stamp = 0.0;
        if (event.kind == io::EventKind::kImu) {
            stamp = event.imu.stamp_s;
            ++summary.imu_events;
            const core::ImuStatus s = estimator.add_imu(event.imu);
            if (s != core::ImuStatus::kAccepted && s != core::ImuStatus::kUsedForInit) {
                diag.reject(core::to_string(s), config.common.imu_topic, stamp,
                            "refused by the estimator");
            }
        } else if (event.kind == io::EventKind::kScan) {
            stamp = event.scan.start_stamp_s;
            ++summary.scan_events;
            // Preprocessed upstream (cmd_replay does it on the prefetch thread) or here: the
            // same points either way.
            if (!event.scan_preprocessed) {
                const auto t0 = Clock::now();
                const io::PreprocessStats st = preprocessor.run(event.scan, &down);
                std::swap(event.scan, down);
                event.scan_prep.points_raw = st.points_in;
                event.scan_prep.points_nonfinite = st.nonfinite;
                event.scan_prep.pre_ms =
                    std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
            }
            const io::ScanPrepFacts& prep = event.scan_prep;
            if (prep.points_nonfinite > 0) {
                diag.count("cloud_nonfinite_points_preprocess", prep.points_nonfinite);
            }
            const core::ScanQueueStatus q = estimator.add_scan(event.scan);
            if (q == core::ScanQueueStatus::kDroppedOldest && !queued.empty()) queued.pop_front();
            if (q == core::ScanQueueStatus::kQueued || q == core::ScanQueueStatus::kDroppedOldest) {
                queued.push_back({prep.points_raw, prep.pre_ms});
            }
            if (q != core::ScanQueueStatus::kQueued) {
                diag.reject(
                    core::to_string(q), config.common.lid_topic, stamp,
                    std::to_string(event.scan.points.size()) + " points after preprocessing");
            }
        } else {
            // Ground truth recorded in the bag (common.gt_topic): kept for the evaluation when
            // no TUM file is given. It is not input to the estimator.
            io::StampedPose gt_pose;
            gt_pose.stamp_s = event.ground_truth.stamp_s;
            gt_pose.pos_m = event.ground_truth.pos_world_m;
            gt_pose.q = event.ground_truth.q_world_body;
            gt_from_source.push_back(gt_pose);
            continue;
        }
        if (!std::isfinite(first_stamp)) first_stamp = stamp;
        last_stamp = std::max(last_stamp, stamp);
        if (options.rate > 0.0) {
            const double target_s = (stamp - first_stamp) / options.rate;
            const double now_s = std::chrono::duration<double>(Clock::now() - wall0).count();
            if (target_s > now_s) {
                std::this_thread::sleep_for(std::chrono::duration<double>(target_s - now_s));
            }
        }
        poll_all(false);
        const double wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
        progress.update(events, last_stamp - first_stamp, wall_s);
    }
    poll_all(true);
    std::fclose(traj);
    std::fclose(csv);

    summary.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
    summary.sensor_duration_s = std::isfinite(first_stamp) ? last_stamp - first_stamp : 0.0;
    summary.realtime_factor =
        summary.wall_s > 0.0 ? summary.sensor_duration_s / summary.wall_s : 0.0;
    // The runtime audit excludes the first 100 scans (DESIGN.md §6).
    if (core_ms.size() > 200) core_ms.erase(core_ms.begin(), core_ms.begin() + 100);
    summary.core_ms_p50 = percentile(core_ms, 0.5);
    summary.core_ms_p99 = percentile(core_ms, 0.99);
    diag.merge(source.diagnostics());
    summary.rejections = diag.counts();
    summary.imu_g_units = estimator.init_report().g_units;
    summary.acc_scale = estimator.init_report().acc_scale;
    summary.init_gave_up = estimator.init_report().state == core::InitState::kReadyGaveUp;
    summary.init_moving_windows = estimator.init_report().moving_windows;
    summary.longest_gap_s = estimator.corrections().longest_gap_s;
    summary.resets = estimator.resets();
    summary.switch_events = estimator.switch_events().total();
    for (const core::SwitchEvent& e : estimator.switch_events()) {
        if (e.accepted) {
            summary.switched = true;
            summary.switch_stamp_s = e.stamp_s;
        }
    }
    summary.outcome = !estimator.initialized()       ? "not_initialized"
                      : summary.scans_processed == 0 ? "no_scans"
                      : summary.resets > 0           ? "R"
                                                     : "ok";

    if (!options.save_map_pcd.empty() && !write_pcd(options.save_map_pcd, estimator.map())) {
        return io::Error{"cannot write map " + options.save_map_pcd};
    }

    EvalResult eval;
    // A TUM file wins; otherwise the bag's own ground-truth topic, written next to the run.
    std::string gt_used = options.gt_path;
    if (gt_used.empty() && !gt_from_source.empty()) {
        gt_used = options.out_dir + "/gt_from_source.tum";
        if (!io::write_tum(gt_used, gt_from_source).ok()) {
            return io::Error{"cannot write " + gt_used};
        }
    }
    if (!gt_used.empty()) {
        auto gt = io::read_trajectory(gt_used, io::TrajectoryFormat::kTum);
        auto est = io::read_trajectory(traj_path, io::TrajectoryFormat::kTum);
        if (gt && est) {
            eval = evaluate(*gt, *est, EvalOptions{});
            // A run with a reset is a stability outcome: it has no accuracy value.
            summary.has_eval = eval.ok() && summary.resets == 0;
            summary.ate_rmse_m = eval.ate_rmse_m;
            summary.rmse_z_m = eval.rmse_z_m;
            summary.gt_path_length_m = eval.gt_path_length_m;
            summary.est_path_length_m = eval.est_path_length_m;
            if (summary.has_eval &&
                !arc_ratio_ok(summary.est_path_length_m, summary.gt_path_length_m)) {
                summary.arc_warning = true;
                summary.outcome = "A";
            }
        }
    }

    JsonWriter j(2);
    j.begin_object();
    j.field("tool", "plumb replay");
    j.field("binary_hash", file_hash(self_exe()));
    j.field("config", options.config_path);
    j.field("config_hash", file_hash(options.config_path));
    j.field("input", options.input_path);
    j.field("input_hash", file_hash(options.input_path));
    j.field("source", source.describe());
    j.field("layout", std::string(core::layout_name(estimator.layout())));
    j.field("dim", estimator.dim());
    j.field("proxy", config.estimator.proxy.enabled);
    j.field("outcome", summary.outcome);
    j.key("counts").begin_object();
    j.field("imu_events", summary.imu_events);
    j.field("scan_events", summary.scan_events);
    j.field("scans_processed", summary.scans_processed);
    j.field("corrected", summary.corrected);
    j.key("scan_status").begin_object();
    for (const auto& [k, v] : summary.scan_status) j.field(k, v);
    j.end_object();
    j.end_object();
    j.key("rejections").begin_object();
    for (const auto& [k, v] : summary.rejections) j.field(k, v);
    j.end_object();
    j.key("rejection_messages").begin_array();
    for (const auto& m : diag.messages()) j.value(m);
    j.end_array();
    const core::InitReport& init = estimator.init_report();
    j.key("init").begin_object();
    j.field("stamp_s", init.stamp_s);
    j.field("g_units", init.g_units);
    j.field("acc_scale", init.acc_scale);
    j.field("moving_windows", init.moving_windows);
    j.field("gave_up", init.state == core::InitState::kReadyGaveUp);
    // Initial gravity direction in the IMU frame, for the paired-run audit (within 0.1 deg).
    const Eigen::Vector3d g0_imu =
        -init.mean_acc_mps2.normalized() * config.estimator.init.gravity_magnitude_mps2;
    j.key("gravity0_imu_mps2").begin_array();
    for (int i = 0; i < 3; ++i) j.value(g0_imu(i));
    j.end_array();
    // The study's initial-state perturbation (estimator.init.gravity_error_*), as applied.
    const core::InitPerturbation& pert = init.perturbation;
    j.key("perturbation").begin_object();
    j.field("applied", pert.applied);
    j.field("gravity_error_deg", pert.gravity_error_deg);
    j.field("angle_deg", pert.angle_deg);
    j.field("coupled_bias_acc", pert.coupled_bias_acc);
    const auto vec = [&j](const char* name, const Eigen::Vector3d& v) {
        j.key(name).begin_array();
        for (int i = 0; i < 3; ++i) j.value(v(i));
        j.end_array();
    };
    vec("axis_world", pert.axis_world);
    vec("gravity0_world_mps2", pert.gravity0_world_mps2);
    vec("gravity1_world_mps2", pert.gravity1_world_mps2);
    vec("bias_acc1_mps2", pert.bias_acc1_mps2);
    j.end_object();
    j.end_object();
    // The direction factor's AHRS (DESIGN.md §2): where its down direction came from.
    j.key("ahrs").begin_object();
    j.field("message_samples", estimator.ahrs().message_samples());
    j.field("corrections", estimator.ahrs().corrections());
    j.field("gated", estimator.ahrs().gated());
    j.end_object();
    const core::NavState& x = estimator.state();
    j.key("final_state").begin_object();
    j.key("gravity_mps2").begin_array();
    for (int i = 0; i < 3; ++i) j.value(x.gravity_world_mps2(i));
    j.end_array();
    j.key("bias_acc_mps2").begin_array();
    for (int i = 0; i < 3; ++i) j.value(x.bias_acc_mps2(i));
    j.end_array();
    j.key("bias_gyr_radps").begin_array();
    for (int i = 0; i < 3; ++i) j.value(x.bias_gyr_radps(i));
    j.end_array();
    j.end_object();
    j.key("timing").begin_object();
    j.field("wall_s", summary.wall_s);
    j.field("sensor_duration_s", summary.sensor_duration_s);
    j.field("realtime_factor", summary.realtime_factor);
    j.field("core_ms_p50", summary.core_ms_p50);
    j.field("core_ms_p99", summary.core_ms_p99);
    j.end_object();
    j.field("longest_gap_s", summary.longest_gap_s);
    write_health(&j, estimator, config.health);
    j.key("modifiers").begin_array();
    if (options.modifiers != nullptr) {
        for (const io::ModifierReport& m : options.modifiers->reports()) {
            j.begin_object();
            j.field("name", m.name);
            j.field("params", m.params);
            j.field("scans_seen", m.scans_seen);
            j.field("scans_removed", m.scans_removed);
            j.field("points_seen", m.points_seen);
            j.field("points_removed", m.points_removed);
            if (m.imu_seen > 0) {
                j.field("imu_seen", m.imu_seen);
                j.field("imu_removed", m.imu_removed);
            }
            j.end_object();
        }
    }
    j.end_array();
    j.field("map_points", estimator.map().num_points());
    if (summary.has_eval) {
        j.key("eval").begin_object();
        j.field("gt", gt_used);
        j.field("pairs", eval.pairs);
        j.field("rmse_z_m", eval.rmse_z_m);
        j.field("ate_rmse_m", eval.ate_rmse_m);
        j.field("ate_mean_m", eval.ate_mean_m);
        j.field("ate_max_m", eval.ate_max_m);
        j.field("gt_path_length_m", eval.gt_path_length_m);
        j.field("est_path_length_m", eval.est_path_length_m);
        j.end_object();
    }
    j.end_object();
    std::ofstream(options.out_dir + "/manifest.json") << j.str() << "\n";
    progress.update(events, summary.sensor_duration_s, summary.wall_s, true);
    return summary;
}

}  // namespace plumb::bench
