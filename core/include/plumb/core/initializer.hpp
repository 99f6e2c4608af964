// Static initialisation from an IMU window (DESIGN.md §2 "Initialisation"): mean acc and gyro,
// motion detection, g-unit detection. Pure arithmetic on the samples it is given.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "plumb/core/config.hpp"
#include "plumb/core/types.hpp"

namespace plumb::core {

enum class InitState : std::uint8_t {
    kCollecting = 0,  // window not full yet
    kReady,           // static window found
    kReadyGaveUp,     // moving for longer than give_up_s: initialised anyway
};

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
};

class Initializer {
  public:
    explicit Initializer(const InitConfig& config) : config_(config) {}

    // Adds one raw sample (acc in the sensor's unit). Returns the report; state becomes
    // kReady / kReadyGaveUp once, after which further samples are ignored.
    const InitReport& add(const ImuSample& sample) noexcept;
    const InitReport& report() const noexcept { return report_; }
    void restart() noexcept;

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
