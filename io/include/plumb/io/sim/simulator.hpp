// The simulator: a sensor rig (IMU + one of three LiDARs) moving through a scene, with ground
// truth, deterministic by seed (DESIGN.md §6). It is an io::Source, generating lazily one IMU
// sample or one sweep at a time, so the daemon's --demo mode and the bag writer use it alike.
// Its library (plumb_io_sim) links plumb_io and plumb_core only; writing a drive into a bag is
// plumb/bench/write_bag.hpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/sim/lidar.hpp"
#include "plumb/io/sim/rng.hpp"
#include "plumb/io/sim/scene.hpp"
#include "plumb/io/sim/trajectory.hpp"
#include "plumb/io/sim/world.hpp"
#include "plumb/io/source.hpp"

namespace plumb::sim {

// IMU noise model (per-sample sigma = density * sqrt(rate)) and initial biases.
struct ImuNoiseModel {
    double gyr_white_radps_rthz = 2e-4;
    double acc_white_mps2_rthz = 2e-3;
    double gyr_walk_radps2_rthz = 2e-5;
    double acc_walk_mps3_rthz = 3e-4;
    Eigen::Vector3d gyr_bias0_radps = Eigen::Vector3d(0.002, -0.003, 0.0015);
    Eigen::Vector3d acc_bias0_mps2 = Eigen::Vector3d(0.04, -0.06, 0.05);
};

struct SimSpec {
    SceneKind scene = SceneKind::kUrban;
    MotionKind motion = MotionKind::kVehicle;
    LidarKind lidar = LidarKind::kVlp16;
    StartKind start = StartKind::kStatic;
    double duration_s = 60.0;
    std::uint64_t seed = 1;
    int imu_rate_hz = 200;           // 200 or 400
    double gravity_mps2 = 9.809;     // |g| of the simulated world
    bool imu_g_units = false;        // accelerometer output in g (divided by |g|)
    double noise_scale = 1.0;        // scales IMU white noise, bias walk and range noise
    bool imu_initial_biases = true;  // start from ImuNoiseModel's biases (else zero)
    double dropout_fraction = 0.01;  // returns removed at random
};

// A clear message for every field out of range; Ok otherwise.
io::Status validate(const SimSpec& spec);
// "vehicle_urban_vlp16_static"
std::string sequence_name(const SimSpec& spec);

struct SimSummary {
    double duration_s = 0.0;
    double path_length_m = 0.0;  // of the IMU frame, summed at the IMU rate
    double height_span_m = 0.0;  // max z - min z of the IMU frame
    double speed_min_mps = 0.0;  // after the still period of a static start
    double speed_max_mps = 0.0;
    std::int64_t scans = 0;
    std::int64_t imu_samples = 0;
    std::int64_t ground_truth_poses = 0;
    std::int64_t points = 0;
    std::int64_t points_min = 0;  // per scan
    std::int64_t points_max = 0;
    std::int64_t rays = 0;  // cast
    std::int64_t dropped_returns = 0;
    double scan_sim_ms_total = 0.0;  // thread CPU time generating sweeps (not deterministic)
    double mean_points_per_scan() const {
        return scans ? static_cast<double>(points) / scans : 0.0;
    }
    double ms_per_scan() const { return scans ? scan_sim_ms_total / scans : 0.0; }
};

class Simulator final : public io::Source {
  public:
    // Stamps are kEpochNs + trajectory time: real-data magnitudes (2023-11), so consumers meet
    // the same double-precision limits as with recorded bags.
    static constexpr std::int64_t kEpochNs = 1'700'000'000'000'000'000LL;
    static constexpr double kEpoch_s = 1'700'000'000.0;

    static io::Expected<std::unique_ptr<Simulator>> create(const SimSpec& spec);

    bool next(io::SourceEvent* event) override;
    const io::Diagnostics& diagnostics() const override { return diagnostics_; }
    std::string describe() const override;

    const SimSpec& spec() const { return spec_; }
    const LidarRig& rig() const { return rig_; }
    const Scene& scene() const { return world_.scene; }
    const Trajectory& trajectory() const { return trajectory_; }
    // The summary of what next() has produced so far (complete once it returned false).
    const SimSummary& summary() const { return summary_; }
    std::int64_t total_imu_samples() const { return imu_count_; }
    std::int64_t total_scans() const { return scan_count_; }
    // Exact stamp of the event next() filled last (event stamps are doubles; a bag needs ns).
    std::int64_t last_stamp_ns() const { return last_stamp_ns_; }

    // Exact ground truth at an absolute stamp (seconds), for tests and evaluation.
    Eigen::Isometry3d T_world_imu(double stamp_s) const;
    Eigen::Isometry3d T_imu_lidar() const;
    Eigen::Vector3d gravity_world() const { return Eigen::Vector3d(0.0, 0.0, -spec_.gravity_mps2); }
    // Noise-free IMU reading at trajectory time t (bias excluded).
    core::ImuSample ideal_imu(double t_s) const;

  private:
    Simulator(const SimSpec& spec, World world, Trajectory trajectory);
    void fill_imu(std::int64_t i, io::SourceEvent* event);
    void fill_scan(std::int64_t j, io::SourceEvent* event);

    SimSpec spec_;
    LidarRig rig_;
    World world_;
    Trajectory trajectory_;
    ImuNoiseModel noise_;
    Rng imu_rng_;
    Rng range_rng_;
    io::Diagnostics diagnostics_;
    SimSummary summary_;

    std::int64_t imu_period_ns_ = 5'000'000;
    std::int64_t scan_period_ns_ = 100'000'000;
    std::int64_t imu_count_ = 0;
    std::int64_t scan_count_ = 0;
    std::int64_t next_imu_ = 0;
    std::int64_t next_scan_ = 0;
    std::int64_t last_stamp_ns_ = 0;
    bool gt_pending_ = false;
    bool have_speed_ = false;
    io::GroundTruthPose pending_gt_;
    Eigen::Vector3d gyr_bias_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_bias_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d last_p_ = Eigen::Vector3d::Zero();
    double z_min_ = 0.0;
    double z_max_ = 0.0;
    std::vector<LidarRay> rays_;
    std::vector<Eigen::Vector3d> knot_p_;
    std::vector<Eigen::Quaterniond> knot_q_;
};

inline constexpr const char* kGroundTruthTopic = "/ground_truth";

// The standard population for the study tools: >= 12 sequences over the three motions, three
// LiDARs and four scenes, static and dynamic starts, ~35 m to ~3 km.
struct SuiteEntry {
    std::string name;
    SimSpec spec;
};
std::vector<SuiteEntry> core_suite(std::uint64_t seed = 1);

}  // namespace plumb::sim
