// Static initialisation from an IMU window (DESIGN.md §2 "Initialisation"): mean acc and gyro,
// motion detection, g-unit detection. Pure arithmetic on the samples it is given.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "plumb/core/config.hpp"
#include "plumb/core/state.hpp"
#include "plumb/core/types.hpp"

namespace plumb::core {

enum class InitState : std::uint8_t {
    kCollecting = 0,  // window not full yet
    kReady,           // static window found
    kReadyGaveUp,     // moving for longer than give_up_s: initialised anyway
};

// The study's initial-state perturbation (InitConfig::gravity_error_deg, issue 6) as applied
// right after initialisation, for the run manifest. For layouts that fix g or b_a the perturbed
// value is the constant.
struct InitPerturbation {
    bool applied = false;            // a non-zero angle tilted g0
    double gravity_error_deg = 0.0;  // as configured
    double angle_deg = 0.0;          // angle between g0 and g1, as applied
    // Unit tilt axis in the world frame: the configured axis without its component along g0
    // (so the tilt equals the configured angle); a basis vector of g0's tangent plane when the
    // configured axis is parallel to g0 (then axis_replaced).
    Eigen::Vector3d axis_world = Eigen::Vector3d::UnitX();
    bool axis_replaced = false;
    bool coupled_bias_acc = false;                                  // b_a1 = b_a0 + R0^T (g1 - g0)
    Eigen::Vector3d gravity0_world_mps2 = Eigen::Vector3d::Zero();  // from the static window
    Eigen::Vector3d gravity1_world_mps2 = Eigen::Vector3d::Zero();  // the initial g used
    Eigen::Vector3d bias_acc0_mps2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_acc1_mps2 = Eigen::Vector3d::Zero();  // the initial b_a used
};

// g1 = Exp(angle axis_perp) g0, |g1| = |g0|; with config.coupled_bias_acc also
// b_a1 = b_a0 + R0^T (g1 - g0), so R0 (a - b_a1) + g1 = R0 (a - b_a0) + g0 for every a. A zero
// angle returns g1 = g0 and b_a1 = b_a0 untouched (applied false).
InitPerturbation perturb_initial_gravity(const InitConfig& config,
                                         const Eigen::Matrix3d& R_world_imu0,
                                         const Eigen::Vector3d& gravity0_world_mps2,
                                         const Eigen::Vector3d& bias_acc0_mps2) noexcept;

struct InitReport {
    InitState state = InitState::kCollecting;
    double stamp_s = 0.0;  // end of the window used
    int samples = 0;
    Eigen::Vector3d mean_acc_mps2 = Eigen::Vector3d::Zero();  // after unit scaling
    Eigen::Vector3d mean_gyr_radps = Eigen::Vector3d::Zero();
    double acc_std_mps2 = 0.0;
    double gyr_std_radps = 0.0;
    bool moving = false;     // the last window failed the static test
    int moving_windows = 0;  // windows rejected as moving so far
    bool g_units = false;    // |mean acc| near 1: input was in g
    // Factor applied to every measured acceleration from now on: |g| for g units, times
    // |g|/|mean_acc| when init.rescale_acc (FAST-LIO2's hidden scale calibration), else 1.
    double acc_scale = 1.0;
    // Filled by the estimator when it builds the initial state from this report.
    InitPerturbation perturbation;
};

// The state an estimator starts from once the IMU initialiser is ready (the filter and the
// smoother alike): roll and pitch from the window's mean specific force with yaw zero (or, with
// init.gravity_aligned_world off, the IMU frame as world and g0 = -mean_acc/|mean_acc| |g|),
// b_g the window's mean rate, b_a and the extrinsic from the config, then the study's initial
// gravity perturbation, which `perturbation` receives.
NavState initial_state(const InitReport& report, const EstimatorConfig& config,
                       InitPerturbation* perturbation) noexcept;

class Initializer {
  public:
    explicit Initializer(const InitConfig& config) : config_(config) {}

    // Adds one raw sample (acc in the sensor's unit). Returns the report; state becomes
    // kReady / kReadyGaveUp once, after which further samples are ignored.
    const InitReport& add(const ImuSample& sample) noexcept;
    const InitReport& report() const noexcept { return report_; }
    void restart() noexcept;
    // Records the perturbation the estimator applied to the state built from this report.
    void record_perturbation(const InitPerturbation& p) noexcept { report_.perturbation = p; }

  private:
    void reset_window() noexcept;

    InitConfig config_;
    InitReport report_;
    double first_stamp_s_ = 0.0;  // first sample ever seen (for give-up)
    double window_start_s_ = 0.0;
    bool have_first_ = false;
    int n_ = 0;
    Eigen::Vector3d acc_mean_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_m2_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyr_mean_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyr_m2_ = Eigen::Vector3d::Zero();
};

}  // namespace plumb::core
