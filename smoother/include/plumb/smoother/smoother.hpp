// The keyframe fixed-lag smoother (issue 20): LIO-SAM's structure [2] with Ceres as optimiser.
//   - Every scan is deskewed with the IMU and registered scan-to-map (point-to-plane against
//     core's VoxelMap, the filter's own matcher) from the IMU-propagated pose.
//   - A scan becomes a keyframe by LIO-SAM's rule (moved more than keyframe_dist_m or turned more
//     than keyframe_angle_rad since the last one), or after keyframe_max_interval_s so the
//     preintegration interval stays bounded when the platform stands still.
//   - Each keyframe adds: an IMU preintegration factor from the previous keyframe (Forster, with
//     the bias random walks), a LiDAR relative-pose factor T_ij from the two registrations with
//     the registration's Hessian as information, and, when enabled, the gravity-direction factor
//     against the AHRS down direction. The window keeps `window_keyframes`; the oldest one is
//     marginalised into a prior (Schur complement of the linearised factors touching it).
//   - The Ceres solve is bounded by max_iterations and max_solve_time_s.
//   - Between keyframes the pose output is the IMU propagation from the newest estimate
//     (imu_state(), at IMU rate), corrected by each scan's registration.
// Layouts: fix_g (g fixed, b_a estimated), fix_g_ba, online (g direction on S2 shared by the
// window, |g| fixed), fix_ba; b_g always estimated. Removed quantities are constant parameter
// blocks, so the solver's dimension changes (no tight prior).
// Divergence: LIO-SAM's rule, |v| > max_speed_mps or |b_g| or |b_a| > max_bias_norm, resets the
// window at the current registered pose (the map is kept), counted per reason.
//
// Thread contract: one thread calls everything. No threads, logs or files; Ceres reads a clock
// only for its own time limit. Ceres types stay in smoother.cpp (pimpl).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "plumb/core/config.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/core/state.hpp"
#include "plumb/core/types.hpp"

namespace plumb::smoother {

struct SmootherConfig {
    int window_keyframes = 10;             // keyframes kept in the fixed-lag window
    double keyframe_dist_m = 1.0;          // LIO-SAM surroundingkeyframeAddingDistThreshold
    double keyframe_angle_rad = 0.2;       // LIO-SAM surroundingkeyframeAddingAngleThreshold
    double keyframe_max_interval_s = 1.0;  // a keyframe at least this often (bounded preint.)
    int max_iterations = 10;               // Ceres iterations per keyframe solve
    double max_solve_time_s = 0.05;        // Ceres wall-clock limit per keyframe solve
    int registration_iterations = 4;       // Gauss-Newton steps of the scan-to-map registration
    // Weak prior of the registration toward the IMU prediction, 1/sigma^2 (sigma 0.3 m, 0.1 rad).
    double registration_prior_pos_info = 11.0;
    double registration_prior_rot_info = 100.0;
    // The relative-pose information is the registration's H^T R^-1 H times this, with its
    // eigenvalues capped at lidar_info_max (a Hessian of 10^4 points claims sub-mm accuracy).
    double lidar_info_scale = 0.01;
    double lidar_info_max = 1e6;
    double max_speed_mps = 30.0;  // LIO-SAM divergence rule
    double max_bias_norm = 1.0;   // LIO-SAM divergence rule (either bias)
    double max_imu_gap_s = 0.5;   // a larger gap before a scan end resets the window
    // Anchor of the first keyframe (and after a reset), sigmas.
    double anchor_pos_sigma_m = 1e-3;
    double anchor_rot_sigma_rad = 1e-3;
    double anchor_vel_sigma_mps = 0.1;
    double anchor_bias_gyr_sigma_radps = 0.01;
    double anchor_bias_acc_sigma_mps2 = 0.1;
    double anchor_gravity_sigma_rad = 0.003;  // sqrt(init_gravity_cov 1e-5), online layouts
};

// Why a smoother reset (LIO-SAM's rule, plus the input checks).
enum class SmootherReset : std::uint8_t { kSpeed = 0, kBias, kNonFinite, kImuGap };
inline constexpr int kNumSmootherResets = 4;
const char* to_string(SmootherReset reason) noexcept;

struct SmootherStats {
    std::uint64_t scans = 0;
    std::uint64_t keyframes = 0;
    std::uint64_t solves = 0;
    std::uint64_t solves_hit_limit = 0;  // stopped by the iteration or time limit
    std::uint64_t marginalisations = 0;
    std::uint64_t imu_rejected = 0;      // non-finite or not increasing
    std::uint64_t scans_rejected = 0;    // too few matches, time backwards, empty
    std::uint64_t points_nonfinite = 0;  // dropped before registration
    std::array<std::uint64_t, kNumSmootherResets> resets{};
    double last_solve_s = 0.0;  // Ceres' own total time of the last solve
    int last_solve_iterations = 0;
    double last_direction_residual_deg = 0.0;  // gravity-direction factor after the last solve
};

class Smoother {
  public:
    // `estimator` supplies layout, noise, init, map, update, AHRS, direction factor and the
    // extrinsic (the same keys as the filter). Throws std::invalid_argument for a layout the
    // smoother has no equivalent of (lidar_only) or a bad window.
    Smoother(const core::EstimatorConfig& estimator, const SmootherConfig& config);
    ~Smoother();
    Smoother(const Smoother&) = delete;
    Smoother& operator=(const Smoother&) = delete;

    core::ImuStatus add_imu(const core::ImuSample& sample) noexcept;
    core::ScanQueueStatus add_scan(const core::Scan& scan) noexcept;
    // Processes the oldest pending scan once the IMU covers its end.
    bool poll(core::UpdateResult* result) noexcept;
    // Processes pending scans regardless of IMU coverage (end of a recording).
    bool flush(core::UpdateResult* result) noexcept;

    bool initialized() const noexcept;
    // The estimate at state_stamp_s(): the newest scan's corrected state.
    const core::NavState& state() const noexcept;
    double state_stamp_s() const noexcept;
    // High-rate output: the newest estimate propagated through every IMU sample since.
    const core::NavState& imu_state() const noexcept;
    double imu_state_stamp_s() const noexcept;
    const SmootherStats& stats() const noexcept;
    std::uint64_t resets() const noexcept;
    int window_size() const noexcept;  // keyframes in the window now
    // Solver dimension of the newest solve (tangent dof of the variable blocks).
    int solver_dim() const noexcept;
    const core::InitReport& init_report() const noexcept;
    const core::VoxelMap& map() const noexcept;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::smoother
