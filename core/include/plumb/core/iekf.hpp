// The iterated error-state Kalman filter on manifolds for one compile-time layout
// (DESIGN.md §2; FAST-LIO2 eq. (14)-(19), information form). Fixed-size Eigen throughout:
// nothing here allocates. The nine layouts are explicitly instantiated in core/src.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "plumb/core/config.hpp"
#include "plumb/core/direction_factor.hpp"
#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/motion_prior.hpp"
#include "plumb/core/parallel.hpp"
#include "plumb/core/phase.hpp"
#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/state.hpp"
#include "plumb/core/voxel_map.hpp"

namespace plumb::core {

// What the iterated update needs besides the filter itself.
struct UpdateInputs {
    PointToPlane* matcher = nullptr;
    const VoxelMap* map = nullptr;
    const Eigen::Vector3f* points_lidar = nullptr;  // deskewed to scan end, LiDAR frame
    std::size_t count = 0;
    const UpdateConfig* config = nullptr;
    const ProxyConfig* proxy = nullptr;
    PhaseObserver* observer = nullptr;
    // The gravity-direction factor's two rows, re-linearised at every iterate; null when off.
    const DirectionMeasurement* direction = nullptr;
    // Runs the matching chunks (parallel.hpp); null: this thread. Never changes the result.
    ChunkExecutor* executor = nullptr;
};

struct IekfUpdateResult {
    bool applied = false;  // the posterior replaced the prior
    bool converged = false;
    bool nonfinite = false;  // the solve produced non-finite numbers; prior kept
    int iterations = 0;
    int effective_points = 0;
};

template <class L>
class Iekf {
  public:
    using Layout = L;
    static constexpr int kDim = L::kDim;
    using TangentT = Tangent<L>;
    using CovT = Cov<L>;

    Iekf() = default;
    Iekf(const NavState& x, const CovT& p) : x_(x), p_(p) {}

    // One IMU step of mean and covariance (midpoint inputs). Layouts with an IMU only; a no-op
    // for the IMU-free layout, which the estimator never calls it for.
    void propagate(const ImuStep& step, const ImuNoiseConfig& noise) noexcept;
    // One constant-velocity step of mean and covariance (motion_prior.hpp). The IMU-free layout
    // only; a no-op for the others.
    void propagate_constant_velocity(double dt_s, const MotionPriorConfig& prior) noexcept;

    // The iterated point-to-plane update. On too few effective points or a non-finite solve the
    // prior is kept and the result says so.
    IekfUpdateResult update(const UpdateInputs& in) noexcept;

    const NavState& state() const noexcept { return x_; }
    NavState& mutable_state() noexcept { return x_; }
    const CovT& covariance() const noexcept { return p_; }
    CovT& mutable_covariance() noexcept { return p_; }

  private:
    NavState x_;
    CovT p_ = CovT::Identity();
};

extern template class Iekf<LayoutOnline>;
extern template class Iekf<LayoutFixG>;
extern template class Iekf<LayoutFixBa>;
extern template class Iekf<LayoutFixGBa>;
extern template class Iekf<LayoutOnlineNoExt>;
extern template class Iekf<LayoutFixGNoExt>;
extern template class Iekf<LayoutFixBaNoExt>;
extern template class Iekf<LayoutFixGBaNoExt>;
extern template class Iekf<LayoutLidarOnly>;

}  // namespace plumb::core
