// The estimator a service or replay drives: IMU and scans in, poses out. It owns the filter
// (one of the nine layouts, chosen at run time), the map, the IMU buffer and all work buffers,
// sized once in the constructor; add_imu/add_scan/poll never allocate afterwards.
//
// Thread contract: one thread calls everything (the estimator thread). The core owns no
// threads, clocks or logs; statuses say what happened and the caller decides how to report it.
// An executor lent with set_executor() runs matching chunks on its own threads, inside poll()
// and flush() only; they read the map and write disjoint per-point slots, and the call returns
// after every chunk did.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <variant>
#include <vector>

#include "plumb/core/ahrs.hpp"
#include "plumb/core/config.hpp"
#include "plumb/core/direction_factor.hpp"
#include "plumb/core/health.hpp"
#include "plumb/core/health_config.hpp"
#include "plumb/core/iekf.hpp"
#include "plumb/core/initializer.hpp"
#include "plumb/core/parallel.hpp"
#include "plumb/core/phase.hpp"
#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/types.hpp"
#include "plumb/core/voxel_map.hpp"

namespace plumb::core {

enum class ImuStatus : std::uint8_t {
    kAccepted = 0,
    kUsedForInit,  // consumed by the initialiser
    kRejectedNonFinite,
    kRejectedTimeNotIncreasing,
    kRejectedBufferFull,  // the caller did not poll; the sample is refused, not lost silently
    kRejectedNotUsed,     // the layout runs without IMU (lidar_only)
    kRejectedOutOfRange,  // a gyro or accelerometer axis beyond imu_max_gyr_radps/_acc_mps2
};
inline constexpr int kNumImuStatuses = 7;
static_assert(static_cast<int>(ImuStatus::kRejectedOutOfRange) + 1 == kNumImuStatuses);

enum class ScanQueueStatus : std::uint8_t {
    kQueued = 0,
    kRejectedNotInitialized,  // before the IMU initialisation finished (never in lidar_only)
    kRejectedEmpty,
    kRejectedNoPointTime,    // no per-point time and no yaw fallback configured
    kRejectedTimeBackwards,  // ends before the last processed scan
    kDroppedOldest,          // queued, but the oldest pending scan was dropped whole
};

enum class ScanStatus : std::uint8_t {
    kCorrected = 0,         // an accepted LiDAR correction
    kMapInitialized,        // first scan: map built, no correction
    kRejectedTooFewPoints,  // fewer effective points than min_effective_points
    kRejectedNonFinite,     // the solve went non-finite; prior kept
    kRejectedNoPoints,      // nothing finite left after deskew
};

// Status bits of one processed scan.
enum ScanFlags : std::uint32_t {
    kFlagNotConverged = 1U << 0,
    kFlagNonFinitePointsDropped = 1U << 1,
    kFlagPointsTruncated = 1U << 2,  // more points than max_scan_points
    kFlagImuExtrapolated = 1U << 3,  // scan end beyond the last IMU sample (sync tolerance)
    kFlagNoDeskew = 1U << 4,         // yaw fallback used
};

struct UpdateResult {
    ScanStatus status = ScanStatus::kRejectedNoPoints;
    std::uint32_t flags = 0;
    double stamp_s = 0.0;  // scan end: the time of the state after this scan
    int points_in = 0;     // points handed to the core
    int points_used = 0;   // finite points deskewed and matched
    int effective_points = 0;
    int iterations = 0;
    bool converged = false;
    std::size_t map_points = 0;
    // Health (DESIGN.md §3), as of the end of this scan.
    double gap_s = 0.0;           // T_k for a correction, the current gap otherwise
    double innovation_nis = 0.0;  // dx^T P_prior^-1 dx of the correction (0 when none)
    int dim = 0;                  // filter dimension after this scan
    bool switched = false;        // the matched switch happened before this scan's propagation
    bool reset = false;           // this scan found a divergence and re-initialised the filter
    DivergenceReason reset_reason = DivergenceReason::kNonFinite;  // valid when reset
    HealthLevel health_level = HealthLevel::kOk;
    std::uint32_t health_bits = 0;  // HealthBits
    // Gravity-direction factor (DESIGN.md §2): angle between the AHRS down direction and R^T g
    // at the scan end, before (prior) and after (posterior) the update; NaN when the factor is
    // off or was not applied (no accepted correction, or no AHRS direction).
    double direction_residual_before_deg = std::numeric_limits<double>::quiet_NaN();
    double direction_residual_after_deg = std::numeric_limits<double>::quiet_NaN();
    bool direction_applied = false;
};

// Stable names of the statuses: rejection keys in replay manifests and (later) Health.
const char* to_string(ImuStatus status) noexcept;
const char* to_string(ScanQueueStatus status) noexcept;
const char* to_string(ScanStatus status) noexcept;

class Estimator {
  public:
    // Throws std::invalid_argument for a health choice (trigger, conditioning) or an AHRS
    // source it does not know; the config loader rejects those before.
    explicit Estimator(const EstimatorConfig& config, const HealthConfig& health = HealthConfig{});

    ImuStatus add_imu(const ImuSample& sample) noexcept;
    ScanQueueStatus add_scan(const Scan& scan) noexcept;
    // Processes the oldest pending scan once IMU covers its end; returns false when nothing
    // was ready. `observer` (may be null) receives phase boundaries for timing.
    bool poll(UpdateResult* result, PhaseObserver* observer = nullptr) noexcept;
    // Processes every pending scan regardless of IMU coverage (end of a recording): the last
    // IMU sample is held to the scan end.
    bool flush(UpdateResult* result, PhaseObserver* observer = nullptr) noexcept;
    // Lends the matching an executor (parallel.hpp; it must stay valid while set); null (the
    // default) runs the matching on the calling thread. The trajectory is the same bits either
    // way: the executor only changes which threads do the work.
    void set_executor(ChunkExecutor* executor) noexcept { executor_ = executor; }
    ChunkExecutor* executor() const noexcept { return executor_; }

    bool initialized() const noexcept { return initialized_; }
    // The IMU initialiser's report; in lidar_only one made at the first scan (kReady, its start
    // stamp, no samples).
    const InitReport& init_report() const noexcept {
        return uses_imu_ ? initializer_.report() : scan_init_report_;
    }
    // False for lidar_only: no IMU is read, scans are processed as they come.
    bool uses_imu() const noexcept { return uses_imu_; }
    LayoutId layout() const noexcept { return layout_; }
    int dim() const noexcept { return layout_dim(layout_); }
    const NavState& state() const noexcept;
    double state_stamp_s() const noexcept { return state_stamp_s_; }
    // P scattered into the full 23D error-state order; removed blocks are zero. lidar_only's
    // angular velocity is not in that order: angular_velocity_covariance() gives it.
    Eigen::Matrix<double, 23, 23> covariance_full() const noexcept;
    // lidar_only: P of the body-frame angular velocity w; zero for the IMU layouts.
    Eigen::Matrix3d angular_velocity_covariance() const noexcept;
    const VoxelMap& map() const noexcept { return map_; }
    // The last processed scan's finite points, deskewed to its end, in the LiDAR frame at that
    // time (state() then places them in the world: the registered cloud). Valid until the next
    // poll or flush.
    const std::vector<Eigen::Vector3f>& last_scan_lidar() const noexcept { return points_lidar_; }
    std::size_t pending_scans() const noexcept { return pending_count_; }
    const EstimatorConfig& config() const noexcept { return config_; }
    // The IMU noise the filter's Q uses: config().noise times imu_noise_scale (white noise) and
    // bias_walk_scale (random walks).
    const ImuNoiseConfig& effective_noise() const noexcept { return noise_; }
    // The body-frame down direction source of the direction factor (runs whether or not the
    // factor is enabled; it never touches the filter unless it is).
    const Ahrs& ahrs() const noexcept { return ahrs_; }

    // --- health monitor (DESIGN.md §3) ---
    const HealthConfig& health_config() const noexcept { return health_config_; }
    const CorrectionStats& corrections() const noexcept { return accounting_.stats(); }
    // Status now: the correction gap is measured to the newest IMU sample.
    HealthStatus health() const noexcept;
    const EventLog<SwitchEvent, 8>& switch_events() const noexcept { return switch_events_; }
    const EventLog<ResetEvent, 32>& reset_events() const noexcept { return reset_events_; }
    std::uint64_t resets() const noexcept { return reset_events_.total(); }
    const std::array<std::uint64_t, kNumDivergenceReasons>& resets_by_reason() const noexcept {
        return resets_by_reason_;
    }
    bool switched() const noexcept { return switched_; }
    // Asks for the matched switch before the next frame's propagation (e.g. an operator
    // command); a no-op once a switch was attempted.
    void request_switch() noexcept { switch_requested_ = true; }
    double stream_start_s() const noexcept { return stream_start_s_; }

  private:
    using Filter =
        std::variant<Iekf<LayoutOnline>, Iekf<LayoutFixG>, Iekf<LayoutFixBa>, Iekf<LayoutFixGBa>,
                     Iekf<LayoutOnlineNoExt>, Iekf<LayoutFixGNoExt>, Iekf<LayoutFixBaNoExt>,
                     Iekf<LayoutFixGBaNoExt>, Iekf<LayoutLidarOnly>>;

    // IMU state at the start of one propagation step, with that step's bias-free inputs.
    struct PoseRecord {
        double stamp_s;
        Eigen::Matrix3d R_world_imu;
        Eigen::Vector3d pos_world_m;
        Eigen::Vector3d vel_world_mps;
        Eigen::Vector3d acc_world_mps2;
        Eigen::Vector3d gyr_imu_radps;
    };

    void initialize(const InitReport& report) noexcept;
    // lidar_only: identity pose, zero v and w at the first scan's start (no gravity alignment).
    void initialize_without_imu(double stamp_s) noexcept;
    // lidar_only: one constant-velocity step to stamp_s, with the deskew records at both ends.
    void propagate_constant_velocity_to(double stamp_s) noexcept;
    void record_cv_pose() noexcept;
    void process(const Scan& scan, UpdateResult* result, PhaseObserver* observer) noexcept;
    // Processes and pops the oldest pending scan.
    void process_oldest(UpdateResult* result, PhaseObserver* observer) noexcept;
    void propagate_to(double stamp_s, UpdateResult* result) noexcept;
    void record_pose(double stamp_s, const ImuStep& step) noexcept;
    void deskew(const Scan& scan, UpdateResult* result) noexcept;
    void insert_into_map() noexcept;
    ImuSample scaled(const ImuSample& s) const noexcept;
    // Propagates the oldest `n` buffered IMU samples (ring full, no scan pending).
    void advance_imu(std::size_t n) noexcept;
    // Drops buffered samples up to stamp_s without propagating (the start of a reset).
    void skip_imu_until(double stamp_s) noexcept;
    // Steps the filter through buffered samples up to stamp_s, at most max_samples of them.
    void step_buffered(double stamp_s, std::size_t max_samples, bool record) noexcept;
    // Health: the switch trigger and gap check before a frame's propagation, the checks after.
    void before_frame(const Scan& scan, UpdateResult* result) noexcept;
    void switch_to_fixed_gravity(double stamp_s, SwitchCause cause, UpdateResult* result) noexcept;
    void reset_filter(const DivergenceVerdict& verdict, UpdateResult* result) noexcept;
    bool covariance_healthy(bool* finite) const noexcept;
    // Books the scan, runs the divergence checks (resetting on one); false when it diverged.
    bool finish_health(UpdateResult* result) noexcept;

    EstimatorConfig config_;
    ImuNoiseConfig noise_;  // config_.noise with the study's scales applied
    LayoutId layout_;
    bool uses_imu_ = true;
    InitReport scan_init_report_;  // lidar_only
    Filter filter_;
    VoxelMap map_;
    PointToPlane matcher_;
    ChunkExecutor* executor_ = nullptr;  // not owned
    Initializer initializer_;
    bool initialized_ = false;
    Ahrs ahrs_;
    DirectionMeasurement direction_;  // the factor's input of the scan being processed

    // IMU ring (oldest at imu_head_).
    std::vector<ImuSample> imu_ring_;
    std::size_t imu_head_ = 0;
    std::size_t imu_count_ = 0;
    bool have_last_imu_ = false;
    ImuSample last_imu_;          // newest sample accepted (for time checks)
    ImuSample prop_imu_;          // sample the propagation last stepped from
    double state_stamp_s_ = 0.0;  // time of the filter state
    double acc_scale_ = 1.0;

    // Pending scans, a small ring of reserved buffers.
    static constexpr std::size_t kMaxPendingScans = 4;
    std::array<Scan, kMaxPendingScans> pending_;
    std::size_t pending_head_ = 0;
    std::size_t pending_count_ = 0;
    double last_scan_end_s_ = -1e300;

    // Health monitor.
    HealthConfig health_config_;
    SwitchTrigger trigger_ = SwitchTrigger::kNever;
    ConditioningMode conditioning_ = ConditioningMode::kConditioned;
    CorrectionAccounting accounting_;
    EventLog<SwitchEvent, 8> switch_events_;
    EventLog<ResetEvent, 32> reset_events_;
    std::array<std::uint64_t, kNumDivergenceReasons> resets_by_reason_{};
    bool have_stream_start_ = false;
    double stream_start_s_ = 0.0;
    bool switched_ = false;
    bool switch_attempted_ = false;
    bool switch_requested_ = false;
    bool switch_refused_ = false;
    double gravity_converged_since_s_ = -1.0;  // < 0: sigma not below the threshold
    double last_reset_s_ = -1e300;             // a reset also restarts the gap limit
    int low_point_scans_ = 0;
    bool have_healthy_ = false;
    NavState last_healthy_;
    NavState initial_state_;
    double last_healthy_s_ = 0.0;
    std::uint32_t last_bits_ = 0;

    std::vector<PoseRecord> poses_;
    std::vector<Eigen::Vector3f> points_lidar_;  // deskewed to scan end
    std::vector<Eigen::Vector3f> points_world_;
};

}  // namespace plumb::core
