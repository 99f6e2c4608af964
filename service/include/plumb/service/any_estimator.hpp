// The estimator the driver runs, chosen by `estimator.kind`: the filter (core::Estimator, the
// default) or the keyframe smoother (smoother::Smoother). The driver and its sinks see only this
// narrow surface: input, poll/flush, the state and its covariance, the map and last scan, the
// initialiser's and the AHRS's reports, and the health accounting. Dispatch is one branch per
// call (no virtual call per IMU sample); the filter is held in place, so the iekf path allocates
// nothing after construction, as before.
//
// Thread contract: as the estimator's (one thread calls everything).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "plumb/core/estimator.hpp"
#include "plumb/io/config.hpp"
#include "plumb/smoother/smoother.hpp"

namespace plumb::service {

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
    const smoother::Smoother* smoother() const noexcept { return smoother_.get(); }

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

  private:
    std::optional<core::Estimator> iekf_;
    std::unique_ptr<smoother::Smoother> smoother_;
    core::EventLog<core::SwitchEvent, 8> no_switches_;
};

}  // namespace plumb::service
