// The estimator a service or replay drives: IMU and scans in, poses out. It owns the filter
// (one of the eight layouts, chosen at run time), the map, the IMU buffer and all work buffers,
// sized once in the constructor; add_imu/add_scan/poll never allocate afterwards.
//
// Thread contract: one thread calls everything (the estimator thread). The core owns no
// threads, clocks or logs; statuses say what happened and the caller decides how to report it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <variant>
#include <vector>

#include "plumb/core/config.hpp"
#include "plumb/core/iekf.hpp"
#include "plumb/core/initializer.hpp"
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
};

enum class ScanQueueStatus : std::uint8_t {
    kQueued = 0,
    kRejectedNotInitialized,  // before the IMU initialisation finished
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
};

// Stable names of the statuses: rejection keys in replay manifests and (later) Health.
const char* to_string(ImuStatus status) noexcept;
const char* to_string(ScanQueueStatus status) noexcept;
const char* to_string(ScanStatus status) noexcept;

class Estimator {
  public:
    explicit Estimator(const EstimatorConfig& config);

    ImuStatus add_imu(const ImuSample& sample) noexcept;
    ScanQueueStatus add_scan(const Scan& scan) noexcept;
    // Processes the oldest pending scan once IMU covers its end; returns false when nothing
    // was ready. `observer` (may be null) receives phase boundaries for timing.
    bool poll(UpdateResult* result, PhaseObserver* observer = nullptr) noexcept;
    // Processes every pending scan regardless of IMU coverage (end of a recording): the last
    // IMU sample is held to the scan end.
    bool flush(UpdateResult* result, PhaseObserver* observer = nullptr) noexcept;

    bool initialized() const noexcept { return initialized_; }
    const InitReport& init_report() const noexcept { return initializer_.report(); }
    LayoutId layout() const noexcept { return layout_; }
    int dim() const noexcept { return layout_dim(layout_); }
    const NavState& state() const noexcept;
    double state_stamp_s() const noexcept { return state_stamp_s_; }
    // P scattered into the full 23D error-state order; removed blocks are zero.
    Eigen::Matrix<double, 23, 23> covariance_full() const noexcept;
    const VoxelMap& map() const noexcept { return map_; }
    std::size_t pending_scans() const noexcept { return pending_count_; }
    const EstimatorConfig& config() const noexcept { return config_; }

  private:
    using Filter = std::variant<Iekf<LayoutOnline>, Iekf<LayoutFixG>, Iekf<LayoutFixBa>,
                                Iekf<LayoutFixGBa>, Iekf<LayoutOnlineNoExt>, Iekf<LayoutFixGNoExt>,
                                Iekf<LayoutFixBaNoExt>, Iekf<LayoutFixGBaNoExt>>;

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
    void process(const Scan& scan, UpdateResult* result, PhaseObserver* observer) noexcept;
    // Processes and pops the oldest pending scan.
    void process_oldest(UpdateResult* result, PhaseObserver* observer) noexcept;
    void propagate_to(double stamp_s, UpdateResult* result) noexcept;
    void record_pose(double stamp_s, const ImuStep& step) noexcept;
    void deskew(const Scan& scan, UpdateResult* result) noexcept;
    void insert_into_map() noexcept;
    ImuSample scaled(const ImuSample& s) const noexcept;

    EstimatorConfig config_;
    LayoutId layout_;
    Filter filter_;
    VoxelMap map_;
    PointToPlane matcher_;
    Initializer initializer_;
    bool initialized_ = false;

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

    std::vector<PoseRecord> poses_;
    std::vector<Eigen::Vector3f> points_lidar_;  // deskewed to scan end
    std::vector<Eigen::Vector3f> points_world_;
};

}  // namespace plumb::core
