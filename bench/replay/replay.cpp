#include "plumb/bench/replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "plumb/bench/csv.hpp"
#include "plumb/bench/eval.hpp"
#include "plumb/bench/replay_manifest.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/io/percentile.hpp"
#include "plumb/io/trajectory_io.hpp"
#include "plumb/service/driver.hpp"

namespace plumb::bench {

namespace {

using Clock = std::chrono::steady_clock;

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

constexpr const char* kScansCsvHeader =
    "stamp_s,status,points_in,points_down,effective,iterations,converged,dim,gap_s,"
    "pre_ms,core_ms,match_ms,jacobian_ms,algebra_ms,map_points,vel_x_mps,vel_y_mps,vel_z_mps,"
    "bg_x_radps,bg_y_radps,bg_z_radps,ba_x_mps2,ba_y_mps2,ba_z_mps2,g_x_mps2,g_y_mps2,"
    "g_z_mps2,level,resets,switched,current_gap_s,nis,dir_before_deg,dir_after_deg\n";

// Replay's sink of the driver: one trajectory line and one scans.csv row per processed scan,
// the estimate and the recorded ground truth kept in memory for scoring, counted rejections,
// the optional real-time pacing and the progress line.
class ReplayRecorder final : public service::DriverSink {
  public:
    ReplayRecorder(std::FILE* traj, std::FILE* csv, const io::PlumbConfig& config,
                   const ReplayOptions& options, ReplaySummary* summary)
        : traj_(traj),
          csv_(csv),
          config_(config),
          options_(options),
          summary_(summary),
          progress_(options.progress, options.expected_events),
          wall0_(Clock::now()) {}

    void on_event(const io::SourceEvent& event) override {
        ++events_;
        if (event.kind == io::EventKind::kGroundTruth) return;
        const double stamp = io::event_stamp_s(event);
        if (!std::isfinite(first_stamp_)) first_stamp_ = stamp;
        last_stamp_ = std::max(last_stamp_, stamp);
        if (options_.rate > 0.0) pace(stamp);
    }

    void on_imu(const core::ImuSample& imu, core::ImuStatus s) override {
        ++summary_->imu_events;
        if (s != core::ImuStatus::kAccepted && s != core::ImuStatus::kUsedForInit) {
            diag_.reject(core::to_string(s), config_.common.imu_topic, imu.stamp_s,
                         "refused by the estimator");
        }
    }

    void on_scan_queued(const io::SourceEvent& event, core::ScanQueueStatus q) override {
        ++summary_->scan_events;
        if (event.scan_prep.points_nonfinite > 0) {
            diag_.count("cloud_nonfinite_points_preprocess", event.scan_prep.points_nonfinite);
        }
        if (q != core::ScanQueueStatus::kQueued) {
            diag_.reject(core::to_string(q), config_.common.lid_topic, event.scan.start_stamp_s,
                         std::to_string(event.scan.points.size()) + " points after preprocessing");
        }
    }

    void on_ground_truth(const io::GroundTruthPose& g) override {
        // Ground truth recorded in the bag (common.gt_topic): kept for the evaluation when no
        // TUM file is given.
        io::StampedPose pose;
        pose.stamp_s = g.stamp_s;
        pose.pos_m = g.pos_world_m;
        pose.q = g.q_world_body;
        gt_from_source_.push_back(pose);
    }

    void on_result(const service::AnyEstimator& est, const service::ScanOutcome& o) override {
        const core::UpdateResult& r = o.result;
        ++summary_->scans_processed;
        ++summary_->scan_status[core::to_string(r.status)];
        if (r.status == core::ScanStatus::kCorrected) ++summary_->corrected;
        const core::NavState& x = est.state();
        io::StampedPose pose;
        pose.stamp_s = r.stamp_s;
        pose.pos_m = x.pos_world_m;
        pose.q = Eigen::Quaterniond(x.R_world_imu).normalized();
        io::write_tum_line(traj_, pose);
        estimate_.push_back(pose);
        if (r.status == core::ScanStatus::kCorrected) core_ms_.push_back(o.core_ms());
        // The smoother's keyframe solve (its solve phase runs at keyframes only).
        if (est.is_smoother() && o.timer != nullptr && o.timer->ms(core::Phase::kSolve) > 0.0) {
            solve_ms_.push_back(o.timer->ms(core::Phase::kSolve));
        }
        write_csv_row(est, o);
    }

    void after_event(const io::SourceEvent& event) override {
        static_cast<void>(event);
        progress_.update(events_, last_stamp_ - first_stamp_, wall_s());
    }

    void start_clock() { wall0_ = Clock::now(); }

    // Summary fields of the whole stream, after the driver finished.
    void finish_summary() {
        summary_->wall_s = wall_s();
        summary_->sensor_duration_s =
            std::isfinite(first_stamp_) ? last_stamp_ - first_stamp_ : 0.0;
        summary_->realtime_factor =
            summary_->wall_s > 0.0 ? summary_->sensor_duration_s / summary_->wall_s : 0.0;
        // The runtime audit excludes the first 100 scans.
        if (core_ms_.size() > 200) core_ms_.erase(core_ms_.begin(), core_ms_.begin() + 100);
        summary_->core_ms_p50 = io::percentile(core_ms_, 0.5);
        summary_->core_ms_p99 = io::percentile(core_ms_, 0.99);
        summary_->keyframe_solves = solve_ms_.size();
        if (!solve_ms_.empty()) {
            summary_->solve_ms_p50 = io::percentile(solve_ms_, 0.5);
            summary_->solve_ms_p99 = io::percentile(solve_ms_, 0.99);
            summary_->solve_ms_max = *std::max_element(solve_ms_.begin(), solve_ms_.end());
        }
    }
    void final_progress() {
        progress_.update(events_, summary_->sensor_duration_s, summary_->wall_s, true);
    }

    io::Diagnostics& diagnostics() { return diag_; }
    const io::Trajectory& estimate() const { return estimate_; }
    const io::Trajectory& gt_from_source() const { return gt_from_source_; }

  private:
    double wall_s() const { return std::chrono::duration<double>(Clock::now() - wall0_).count(); }

    void pace(double stamp_s) {
        const double target_s = (stamp_s - first_stamp_) / options_.rate;
        const double now_s = wall_s();
        if (target_s > now_s) {
            std::this_thread::sleep_for(std::chrono::duration<double>(target_s - now_s));
        }
    }

    void write_csv_row(const service::AnyEstimator& est, const service::ScanOutcome& o) {
        const core::UpdateResult& r = o.result;
        const service::PhaseTimer& timer = *o.timer;
        // gap_s: T_k for a correction (or the map's initialisation), the current gap for a
        // rejection, as the core's correction accounting books it.
        const double gap = r.gap_s;
        const bool t = options_.timing;
        std::fprintf(csv_, "%.9f,%s,%zu,%zu,%d,%d,%d,%d,%.6f,%.4f,%.4f,%.4f,%.4f,%.4f,%zu",
                     r.stamp_s, core::to_string(r.status), o.facts.points_raw,
                     static_cast<std::size_t>(r.points_in), r.effective_points, r.iterations,
                     r.converged ? 1 : 0, est.dim(), gap, t ? o.facts.pre_ms : 0.0,
                     t ? o.core_ms() : 0.0, t ? timer.ms(core::Phase::kMatch) : 0.0,
                     t ? timer.ms(core::Phase::kJacobian) : 0.0,
                     t ? timer.ms(core::Phase::kSolve) : 0.0, r.map_points);
        // State traces (velocity, biases, gravity) for plots and audits.
        const core::NavState& x = est.state();
        for (const Eigen::Vector3d* v :
             {&x.vel_world_mps, &x.bias_gyr_radps, &x.bias_acc_mps2, &x.gravity_world_mps2}) {
            std::fprintf(csv_, ",%.9g,%.9g,%.9g", v->x(), v->y(), v->z());
        }
        const bool anchored = r.status == core::ScanStatus::kCorrected ||
                              r.status == core::ScanStatus::kMapInitialized;
        std::fprintf(csv_, ",%s,%llu,%d,%.6f,%.6g", core::to_string(r.health_level),
                     static_cast<unsigned long long>(est.resets()), r.switched ? 1 : 0,
                     anchored ? 0.0 : gap, r.innovation_nis);
        // Gravity-direction factor residuals; nan when it was not applied.
        if (r.direction_applied) {
            std::fprintf(csv_, ",%.6f,%.6f\n", r.direction_residual_before_deg,
                         r.direction_residual_after_deg);
        } else {
            std::fprintf(csv_, ",nan,nan\n");
        }
    }

    std::FILE* traj_;
    std::FILE* csv_;
    const io::PlumbConfig& config_;
    const ReplayOptions& options_;
    ReplaySummary* summary_;
    Progress progress_;
    Clock::time_point wall0_;
    io::Diagnostics diag_;
    io::Trajectory estimate_;
    io::Trajectory gt_from_source_;
    std::vector<double> core_ms_;
    std::vector<double> solve_ms_;
    std::uint64_t events_ = 0;
    double first_stamp_ = std::nan("");
    double last_stamp_ = 0.0;
};

}  // namespace

double init_tilt_deg(const core::InitReport& init) {
    const double norm = init.mean_acc_mps2.norm();
    if (!(norm > 0.0)) return 0.0;
    return std::acos(std::clamp(init.mean_acc_mps2.z() / norm, -1.0, 1.0)) * 180.0 / M_PI;
}

namespace {

// Outcome and estimator facts of the finished run.
void summarize_estimator(const service::AnyEstimator& est, ReplaySummary* s) {
    s->estimator_kind = est.kind_name();
    const core::InitReport& init = est.init_report();
    s->imu_g_units = init.g_units;
    s->acc_scale = init.acc_scale;
    s->init_gave_up = init.state == core::InitState::kReadyGaveUp;
    s->init_moving_windows = init.moving_windows;
    s->init_ready = init.state != core::InitState::kCollecting;
    s->init_samples = init.samples;
    s->init_acc_norm_mps2 = init.mean_acc_mps2.norm();
    s->init_tilt_deg = init_tilt_deg(init);
    for (int i = 0; i < 3; ++i) {
        s->init_mean_acc_mps2[i] = init.mean_acc_mps2[i];
        s->init_mean_gyr_radps[i] = init.mean_gyr_radps[i];
    }
    s->longest_gap_s = est.corrections().longest_gap_s;
    s->resets = est.resets();
    s->switch_events = est.switch_events().total();
    for (const core::SwitchEvent& e : est.switch_events()) {
        if (e.accepted) {
            s->switched = true;
            s->switch_stamp_s = e.stamp_s;
        }
    }
    s->outcome = !est.initialized()        ? "not_initialized"
                 : s->scans_processed == 0 ? "no_scans"
                 : s->resets > 0           ? "R"
                                           : "ok";
}

// Scores the in-memory estimate against `gt` (the study's protocol); a run with a reset is a
// stability outcome and has no accuracy value.
EvalResult score(const io::Trajectory& gt, const io::Trajectory& estimate,
                 const EvalOptions& options, ReplaySummary* s) {
    EvalResult eval = evaluate(gt, estimate, options);
    s->has_eval = eval.ok() && s->resets == 0;
    s->ate_rmse_m = eval.ate_rmse_m;
    s->rmse_z_m = eval.rmse_z_m;
    s->gt_path_length_m = eval.gt_path_length_m;
    s->est_path_length_m = eval.est_path_length_m;
    if (s->has_eval && !arc_ratio_ok(s->est_path_length_m, s->gt_path_length_m)) {
        s->arc_warning = true;
        s->outcome = "A";
    }
    return eval;
}

}  // namespace

bool arc_ratio_ok(double est_path_length_m, double gt_path_length_m) {
    if (!(gt_path_length_m > 0.0)) return true;  // nothing to compare with
    const double ratio = est_path_length_m / gt_path_length_m;
    return ratio >= 0.6 && ratio <= 1.6;
}

std::string file_hash(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) return "";
    // Four FNV-1a 64 lanes over little-endian 64-bit words (lane = word index mod 4), the tail
    // bytes into lane 0 one at a time, then the lanes and the length folded into one FNV-1a 64.
    // A word per multiply and four independent multiplies in flight: a 700 MB bag hashes in a
    // fraction of a second instead of the ~2 s a byte at a time took at the end of every replay.
    constexpr std::uint64_t kPrime = 1099511628211ULL;
    std::array<std::uint64_t, 4> lane = {1469598103934665603ULL, 1469598103934665603ULL ^ 1U,
                                         1469598103934665603ULL ^ 2U, 1469598103934665603ULL ^ 3U};
    std::uint64_t total = 0;
    std::vector<unsigned char> buf(std::size_t{1} << 20);  // a multiple of 32 bytes
    for (;;) {
        const std::size_t n = std::fread(buf.data(), 1, buf.size(), f);
        total += n;
        std::size_t i = 0;
        for (; i + 32 <= n; i += 32) {
            for (std::size_t k = 0; k < 4; ++k) {
                std::uint64_t w = 0;
                for (std::size_t b = 0; b < 8; ++b) {
                    w |= static_cast<std::uint64_t>(buf[i + 8 * k + b]) << (8 * b);
                }
                lane[k] = (lane[k] ^ w) * kPrime;
            }
        }
        for (; i < n; ++i) lane[0] = (lane[0] ^ buf[i]) * kPrime;
        if (n < buf.size()) break;
    }
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) return "";
    std::uint64_t h = 1469598103934665603ULL;
    for (const std::uint64_t v : {lane[0], lane[1], lane[2], lane[3], total}) {
        for (std::size_t b = 0; b < 8; ++b) h = (h ^ ((v >> (8 * b)) & 0xFFU)) * kPrime;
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
    std::fputs(kScansCsvHeader, csv);

    // The daemon's driver; scans that arrive raw (no preprocessing stage upstream) are
    // preprocessed on this thread, with the same points either way.
    ReplaySummary summary;
    ReplayRecorder recorder(traj, csv, config, options, &summary);
    service::DriverOptions driver_options;
    driver_options.preprocess_inline = true;
    service::Driver driver(config, driver_options, &recorder);
    recorder.start_clock();  // the run's wall time excludes building the estimator's buffers
    driver.run(source);
    std::fclose(traj);
    std::fclose(csv);

    recorder.finish_summary();
    io::Diagnostics& diag = recorder.diagnostics();
    diag.merge(source.diagnostics());
    summary.rejections = diag.counts();
    for (const std::string& line : diag.messages()) {
        const std::size_t colon = line.find(": ");
        if (colon != std::string::npos)
            summary.rejection_first_message.emplace(line.substr(0, colon), line);
    }
    const service::AnyEstimator& estimator = driver.estimator();
    summarize_estimator(estimator, &summary);

    if (!options.save_map_pcd.empty() && !write_pcd(options.save_map_pcd, estimator.map())) {
        return io::Error{"cannot write map " + options.save_map_pcd};
    }

    // A TUM file wins; otherwise the bag's own ground-truth topic, also written next to the run.
    EvalResult eval;
    std::string gt_used = options.gt_path;
    if (!gt_used.empty()) {
        if (auto gt = io::read_trajectory(gt_used, io::TrajectoryFormat::kTum)) {
            eval = score(*gt, recorder.estimate(), options.eval, &summary);
        }
    } else if (!recorder.gt_from_source().empty()) {
        gt_used = options.out_dir + "/gt_from_source.tum";
        if (!io::write_tum(gt_used, recorder.gt_from_source()).ok()) {
            return io::Error{"cannot write " + gt_used};
        }
        eval = score(recorder.gt_from_source(), recorder.estimate(), options.eval, &summary);
    }

    ManifestInputs m;
    m.summary = &summary;
    m.estimator = &estimator;
    m.config = &config;
    m.options = &options;
    m.source = source.describe();
    m.rejection_messages = &diag.messages();
    m.eval = &eval;
    m.gt_used = gt_used;
    // Atomic: a campaign resumes by the manifest's presence, so a run killed while writing it
    // must leave none rather than a torn one.
    const std::string manifest_path = options.out_dir + "/manifest.json";
    if (!write_text_atomic(manifest_path, manifest_json(m) + "\n")) {
        return io::Error{"cannot write " + manifest_path};
    }
    recorder.final_progress();
    return summary;
}

}  // namespace plumb::bench
