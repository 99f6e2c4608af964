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
//   - Every scan's output pose, and a keyframe's map pose, is its registration (LIO-SAM's split);
//     the window's solve supplies velocity, biases and gravity. Between scans the output is the
//     IMU propagation from the newest estimate (imu_state(), at IMU rate).
// Layouts: fix_g (g fixed, b_a estimated), fix_g_ba, online (g direction on S2 shared by the
// window, |g| fixed), fix_ba; b_g always estimated. Removed quantities are constant parameter
// blocks, so the solver's dimension changes (no tight prior).
// Divergence: LIO-SAM's rule, |v| > max_speed_mps or |b_g| or |b_a| > max_bias_norm, resets the
// window at the current registered pose (the map is kept), counted per reason, with the velocity
// the registrations measured, the last healthy b_g and b_a0 (not at rest).
// Health: the filter's correction accounting (core::CorrectionAccounting), reset events and
// status bits, so the driver, replay and the daemon report both estimators the same way; the
// smoother has no matched switch (its switch log stays empty).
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

#include "plumb/core/ahrs.hpp"
#include "plumb/core/config.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/core/health.hpp"
#include "plumb/core/health_config.hpp"
#include "plumb/core/phase.hpp"
#include "plumb/core/state.hpp"
#include "plumb/core/types.hpp"
#include "plumb/smoother/smoother_config.hpp"

namespace plumb::smoother {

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
    std::uint64_t imu_rejected = 0;      // non-finite, beyond the sensor range, not increasing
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
    // `health` supplies warn_gap_s (the correction-gap warning); its divergence limits are the
    // filter's, the smoother's are LIO-SAM's (SmootherConfig).
    Smoother(const core::EstimatorConfig& estimator, const SmootherConfig& config,
             const core::HealthConfig& health = core::HealthConfig{});
    ~Smoother();
    Smoother(const Smoother&) = delete;
    Smoother& operator=(const Smoother&) = delete;

    core::ImuStatus add_imu(const core::ImuSample& sample) noexcept;
    core::ScanQueueStatus add_scan(const core::Scan& scan) noexcept;
    // Processes the oldest pending scan once the IMU covers its end. `observer` (may be null)
    // receives the phase boundaries: propagate, deskew, match (the registration), solve (the
    // keyframe's marginalisation and Ceres solve), map update.
    bool poll(core::UpdateResult* result, core::PhaseObserver* observer = nullptr) noexcept;
    // Processes pending scans regardless of IMU coverage (end of a recording).
    bool flush(core::UpdateResult* result, core::PhaseObserver* observer = nullptr) noexcept;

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
    core::LayoutId layout() const noexcept;
    // Tangent dof of one keyframe's state that the solver varies (p, theta, v, b_g and b_a when
    // estimated) plus 2 for the online gravity direction: 17 online, 15 fix_g, 14 fix_ba,
    // 12 fix_g_ba. The health record's `dim` for the smoother.
    int state_dim() const noexcept;
    // Solver dimension of the newest solve (tangent dof of the variable blocks).
    int solver_dim() const noexcept;
    const core::InitReport& init_report() const noexcept;
    const core::VoxelMap& map() const noexcept;
    // The direction factor's AHRS (the filter's, fed the same samples).
    const core::Ahrs& ahrs() const noexcept;
    // The last processed scan's finite points deskewed to its end, LiDAR frame (as the filter's
    // last_scan_lidar()); valid until the next poll or flush.
    const std::vector<Eigen::Vector3f>& last_scan_lidar() const noexcept;
    // Covariance of the newest scan's pose, (p world, theta body) as the filter's error state:
    // the inverse of the information its registration gave the LiDAR factor (scaled and capped
    // as the factor's). Velocity and bias marginals are not computed (the window's full
    // marginal covariance would cost a solve per scan).
    const Eigen::Matrix<double, 6, 6>& pose_covariance() const noexcept;

    // --- health, as the filter's (docs/design.md section 6) ---
    const core::HealthConfig& health_config() const noexcept;
    const core::CorrectionStats& corrections() const noexcept;
    // Status now: the correction gap is measured to the newest IMU sample.
    core::HealthStatus health() const noexcept;
    const core::EventLog<core::ResetEvent, 32>& reset_events() const noexcept;
    // By core::DivergenceReason: speed, bias_acc / bias_gyr, non_finite, and an IMU gap as
    // correction_gap (the gap the preintegration cannot bridge).
    const std::array<std::uint64_t, core::kNumDivergenceReasons>& resets_by_reason() const noexcept;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::smoother
