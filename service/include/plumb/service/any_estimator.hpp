// The estimator the driver runs, chosen by `estimator.kind`: the filter (core::Estimator, the
// default) or the keyframe smoother (smoother::Smoother). The driver and its sinks see only this
// narrow surface: input, poll/flush, the state and its covariance, the map and last scan, the
// initialiser's and the AHRS's reports, and the health accounting. Dispatch is one branch per
// call (no virtual call per IMU sample); the filter is held in place, so the iekf path allocates
// nothing after construction, as before. With `estimator.threads` > 1 it owns the WorkerPool
// that it lends the filter's matching (same results, more threads).
//
// Thread contract: as the estimator's (one thread calls everything).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "plumb/core/estimator.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/worker_pool.hpp"

namespace plumb::service {

// The smoother's own counts, for the replay manifest (the filter has no equivalent block).
struct SmootherSummary {
    std::uint64_t keyframes = 0;
    std::uint64_t solves = 0;
    std::uint64_t solves_hit_limit = 0;
    std::uint64_t marginalisations = 0;
    std::uint64_t imu_rejected = 0;
    std::uint64_t scans_rejected = 0;
    std::uint64_t points_nonfinite = 0;
    std::vector<std::pair<std::string, std::uint64_t>> resets;  // by LIO-SAM reason
    int window_keyframes = 0;
    int solver_dim = 0;
};

// What AnyEstimator asks of the smoother, with smoother::Smoother's names. The one
// implementation wraps smoother::Smoother (any_estimator_smoother.cpp); a build without the
// smoother (PLUMB_BUILD_SMOOTHER=OFF: no Ceres, e.g. the arm64 cross build) has none and refuses
// `estimator.kind: smoother` (any_estimator_no_smoother.cpp). The smoother's cost per call is
// far above a virtual call's; the filter is not behind this.
class SmootherPort {
  public:
    virtual ~SmootherPort() = default;
    virtual core::ImuStatus add_imu(const core::ImuSample& sample) noexcept = 0;
    virtual core::ScanQueueStatus add_scan(const core::Scan& scan) noexcept = 0;
    virtual bool poll(core::UpdateResult* result, core::PhaseObserver* observer) noexcept = 0;
    virtual bool flush(core::UpdateResult* result, core::PhaseObserver* observer) noexcept = 0;
    virtual bool initialized() const noexcept = 0;
    virtual const core::InitReport& init_report() const noexcept = 0;
    virtual core::LayoutId layout() const noexcept = 0;
    virtual int state_dim() const noexcept = 0;
    virtual const core::NavState& state() const noexcept = 0;
    virtual const Eigen::Matrix<double, 6, 6>& pose_covariance() const noexcept = 0;
    virtual const core::VoxelMap& map() const noexcept = 0;
    virtual const std::vector<Eigen::Vector3f>& last_scan_lidar() const noexcept = 0;
    virtual const core::Ahrs& ahrs() const noexcept = 0;
    virtual const core::HealthConfig& health_config() const noexcept = 0;
    virtual const core::CorrectionStats& corrections() const noexcept = 0;
    virtual core::HealthStatus health() const noexcept = 0;
    virtual const core::EventLog<core::ResetEvent, 32>& reset_events() const noexcept = 0;
    virtual const std::array<std::uint64_t, core::kNumDivergenceReasons>& resets_by_reason()
        const noexcept = 0;
    virtual SmootherSummary summary() const = 0;
};

// The smoother for `config`; throws std::invalid_argument as its constructor does, or when this
// build has no smoother.
std::unique_ptr<SmootherPort> make_smoother_port(const io::PlumbConfig& config);
// Whether this build has the smoother (a test skips the smoother's cases without it).
bool smoother_built() noexcept;
// Empty when this build can run `config`'s estimator.kind, else the error to print before
// constructing anything (plumbd, plumb replay): `estimator.kind: smoother` without the smoother.
std::string estimator_kind_error(const io::PlumbConfig& config);

class AnyEstimator {
  public:
    // Throws std::invalid_argument as the estimator's constructor does (the config loader
    // rejects those choices before).
    explicit AnyEstimator(const io::PlumbConfig& config);
    AnyEstimator(const AnyEstimator&) = delete;
    AnyEstimator& operator=(const AnyEstimator&) = delete;

    bool is_smoother() const noexcept { return smoother_ != nullptr; }
    const char* kind_name() const noexcept { return is_smoother() ? "smoother" : "iekf"; }
    // The one that runs; the other is null.
    core::Estimator* iekf() noexcept { return iekf_ ? &*iekf_ : nullptr; }
    const core::Estimator* iekf() const noexcept { return iekf_ ? &*iekf_ : nullptr; }
    // The smoother's counts; empty for the filter.
    std::optional<SmootherSummary> smoother_summary() const {
        if (!smoother_) return std::nullopt;
        return smoother_->summary();
    }

    core::ImuStatus add_imu(const core::ImuSample& sample) noexcept {
        return smoother_ ? smoother_->add_imu(sample) : iekf_->add_imu(sample);
    }
    core::ScanQueueStatus add_scan(const core::Scan& scan) noexcept {
        return smoother_ ? smoother_->add_scan(scan) : iekf_->add_scan(scan);
    }
    bool poll(core::UpdateResult* result, core::PhaseObserver* observer) noexcept {
        return smoother_ ? smoother_->poll(result, observer) : iekf_->poll(result, observer);
    }
    bool flush(core::UpdateResult* result, core::PhaseObserver* observer) noexcept {
        return smoother_ ? smoother_->flush(result, observer) : iekf_->flush(result, observer);
    }

    bool initialized() const noexcept {
        return smoother_ ? smoother_->initialized() : iekf_->initialized();
    }
    const core::InitReport& init_report() const noexcept {
        return smoother_ ? smoother_->init_report() : iekf_->init_report();
    }
    bool uses_imu() const noexcept { return smoother_ ? true : iekf_->uses_imu(); }
    core::LayoutId layout() const noexcept {
        return smoother_ ? smoother_->layout() : iekf_->layout();
    }
    // The filter's dimension; the smoother's per-keyframe state dimension (state_dim()).
    int dim() const noexcept { return smoother_ ? smoother_->state_dim() : iekf_->dim(); }
    const core::NavState& state() const noexcept {
        return smoother_ ? smoother_->state() : iekf_->state();
    }
    // The 23D error-state order. The smoother fills the pose block (p, theta) only: its
    // registration's covariance (smoother::Smoother::pose_covariance()).
    Eigen::Matrix<double, 23, 23> covariance_full() const noexcept;
    Eigen::Matrix3d angular_velocity_covariance() const noexcept {
        return smoother_ ? Eigen::Matrix3d::Zero() : iekf_->angular_velocity_covariance();
    }
    const core::VoxelMap& map() const noexcept {
        return smoother_ ? smoother_->map() : iekf_->map();
    }
    const std::vector<Eigen::Vector3f>& last_scan_lidar() const noexcept {
        return smoother_ ? smoother_->last_scan_lidar() : iekf_->last_scan_lidar();
    }
    const core::Ahrs& ahrs() const noexcept {
        return smoother_ ? smoother_->ahrs() : iekf_->ahrs();
    }

    // --- health (the smoother books it as the filter does; it never switches) ---
    const core::HealthConfig& health_config() const noexcept {
        return smoother_ ? smoother_->health_config() : iekf_->health_config();
    }
    const core::CorrectionStats& corrections() const noexcept {
        return smoother_ ? smoother_->corrections() : iekf_->corrections();
    }
    core::HealthStatus health() const noexcept {
        return smoother_ ? smoother_->health() : iekf_->health();
    }
    const core::EventLog<core::ResetEvent, 32>& reset_events() const noexcept {
        return smoother_ ? smoother_->reset_events() : iekf_->reset_events();
    }
    const core::EventLog<core::SwitchEvent, 8>& switch_events() const noexcept {
        return smoother_ ? no_switches_ : iekf_->switch_events();
    }
    std::uint64_t resets() const noexcept {
        return smoother_ ? smoother_->reset_events().total() : iekf_->resets();
    }
    const std::array<std::uint64_t, core::kNumDivergenceReasons>& resets_by_reason()
        const noexcept {
        return smoother_ ? smoother_->resets_by_reason() : iekf_->resets_by_reason();
    }

    // The filter's matching threads (estimator.threads; null for 1 and for the smoother).
    const WorkerPool* worker_pool() const noexcept { return pool_.get(); }

  private:
    std::unique_ptr<WorkerPool> pool_;  // lent to iekf_, so it outlives it
    std::optional<core::Estimator> iekf_;
    std::unique_ptr<SmootherPort> smoother_;
    core::EventLog<core::SwitchEvent, 8> no_switches_;
};

}  // namespace plumb::service
