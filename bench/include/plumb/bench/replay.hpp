// Replay: runs the estimator on a recorded stream through the same Source interface the
// daemon uses, as fast as the CPU allows (or at a given rate), and writes the run directory:
// trajectory.tum, scans.csv and manifest.json (DESIGN.md §4 "Outputs for tools", §6).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "plumb/bench/eval.hpp"
#include "plumb/core/initializer.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/source.hpp"

namespace plumb::bench {

struct ReplayOptions {
    std::string input_path;             // for the manifest (hashed)
    std::string config_path;            // for the manifest (hashed)
    std::string out_dir;                // created if missing
    double rate = 0.0;                  // 0: as fast as possible; 1: real time; 2: twice real time
    std::string save_map_pcd;           // write the final map as binary PCD when set
    std::string gt_path;                // TUM ground truth to score against (optional)
    bool progress = true;               // progress bar on a terminal, plain lines otherwise
    bool timing = true;                 // false: timing columns are written as 0 (byte-stable CSV)
    std::uint64_t expected_events = 0;  // messages the source will deliver (progress), 0: unknown
    // The stream modifiers wrapped around the source (for the manifest); null when none.
    const io::ModifierChain* modifiers = nullptr;
    // The scoring against ground truth (the study's protocol by default; the LIO-SAM transfer
    // campaign ends the alignment prefix by time only: prefix_length_m 0).
    EvalOptions eval;
};

struct ReplaySummary {
    std::uint64_t imu_events = 0;
    std::uint64_t scan_events = 0;
    std::uint64_t scans_processed = 0;
    std::uint64_t corrected = 0;
    std::map<std::string, std::uint64_t> scan_status;  // per core status name
    std::map<std::string, std::uint64_t> rejections;   // counted rejections by reason
    double sensor_duration_s = 0.0;
    double wall_s = 0.0;
    double realtime_factor = 0.0;
    double core_ms_p50 = 0.0;
    double core_ms_p99 = 0.0;
    double longest_gap_s = 0.0;
    // "ok"; "R" a reset happened (a stability outcome: no accuracy value); "A" the estimated
    // path length is outside [0.6, 1.6] x the reference (metrics kept); "not_initialized",
    // "no_scans".
    std::string outcome;
    bool imu_g_units = false;   // the initialiser found the accelerometer in g and scaled it
    double acc_scale = 1.0;     // factor applied to every accelerometer sample
    bool init_gave_up = false;  // never static: initialised anyway after init.give_up_s
    int init_moving_windows = 0;
    // The static-initialisation result, from the IMU alone (reported whether or not any scan
    // was processed): samples in the window, mean specific force and its norm, the tilt of the
    // mean specific force from the IMU z axis, and the mean gyro (the initial gyro bias).
    bool init_ready = false;
    int init_samples = 0;
    double init_acc_norm_mps2 = 0.0;
    double init_tilt_deg = 0.0;
    double init_mean_acc_mps2[3] = {0.0, 0.0, 0.0};
    double init_mean_gyr_radps[3] = {0.0, 0.0, 0.0};
    // The first kept message of each rejection reason ("reason: topic @ t=... s: detail").
    std::map<std::string, std::string> rejection_first_message;
    bool has_eval = false;
    double ate_rmse_m = 0.0;
    double rmse_z_m = 0.0;
    double gt_path_length_m = 0.0;
    double est_path_length_m = 0.0;
    std::uint64_t resets = 0;
    bool switched = false;
    double switch_stamp_s = 0.0;  // frame start of the accepted switch
    std::uint64_t switch_events = 0;
    bool arc_warning = false;  // est/gt path length ratio outside [0.6, 1.6]
    // estimator.kind: "iekf" or "smoother". The smoother's keyframe solves (marginalisation and
    // Ceres, the scans' solve phase when one ran), wall ms over the whole run, and its counts.
    std::string estimator_kind = "iekf";
    std::uint64_t keyframe_solves = 0;
    double solve_ms_p50 = 0.0;
    double solve_ms_p99 = 0.0;
    double solve_ms_max = 0.0;
};

// Angle in degrees between the initialiser's mean specific force and the IMU z axis (the
// platform's tilt when z points up at rest).
double init_tilt_deg(const core::InitReport& init);

// The arc check of DESIGN.md §3: estimated / reference path length within [0.6, 1.6].
bool arc_ratio_ok(double est_path_length_m, double gt_path_length_m);

// Runs `source` through preprocessing and the estimator configured by `config`.
io::Expected<ReplaySummary> run_replay(io::Source& source, const io::PlumbConfig& config,
                                       const ReplayOptions& options);

// A 64-bit hash of a file's bytes as 16 hex digits ("" when unreadable): four FNV-1a 64 lanes
// over 64-bit words, folded with the length (the same bytes give the same digits on any host).
// Used for the manifest's binary, config and input hashes: an identity check for admission,
// not a security measure.
std::string file_hash(const std::string& path);

}  // namespace plumb::bench
