// On-manifold IMU preintegration between two keyframes (Forster et al., "On-Manifold
// Preintegration for Real-Time Visual-Inertial Odometry", T-RO 2017, section VI). The deltas
// dR, dv, dp are integrated in the frame of keyframe i with the biases held at a linearisation
// point b_lin; their 9x9 covariance (order dtheta, dv, dp) and the Jacobians with respect to the
// biases let the factor correct them to first order when the solver moves the biases, without
// integrating again (Forster eq. (44)). Eigen only, fixed-size, no allocation.
#pragma once

#include <Eigen/Core>

#include "plumb/core/config.hpp"
#include "plumb/core/so3.hpp"

namespace plumb::smoother {

// Index of the blocks of the preintegrated error (dtheta, dv, dp) in the 9x9 covariance.
inline constexpr int kPreRot = 0;
inline constexpr int kPreVel = 3;
inline constexpr int kPrePos = 6;

class Preintegration {
  public:
    Preintegration() = default;
    // Starts an empty interval at the bias linearisation point. `noise` is the filter's noise
    // (per-sample covariances, ImuNoiseConfig): the step noise is cov * dt^2, as the filter's Q.
    Preintegration(const Eigen::Vector3d& bias_gyr_radps, const Eigen::Vector3d& bias_acc_mps2,
                   const core::ImuNoiseConfig& noise) noexcept;

    void reset(const Eigen::Vector3d& bias_gyr_radps,
               const Eigen::Vector3d& bias_acc_mps2) noexcept;

    // One step with inputs constant over dt_s (the caller passes the midpoint of two samples, as
    // the filter's propagation does). dt_s <= 0 or non-finite input is ignored (returns false).
    bool integrate(const Eigen::Vector3d& gyr_radps, const Eigen::Vector3d& acc_mps2,
                   double dt_s) noexcept;

    // Deltas at the linearisation biases.
    const Eigen::Matrix3d& delta_R() const noexcept { return delta_R_; }
    const Eigen::Vector3d& delta_v_mps() const noexcept { return delta_v_; }
    const Eigen::Vector3d& delta_p_m() const noexcept { return delta_p_; }
    double dt_s() const noexcept { return dt_s_; }
    int steps() const noexcept { return steps_; }

    // Forster eq. (44): the deltas with biases b = b_lin + db, to first order.
    Eigen::Matrix3d corrected_delta_R(const Eigen::Vector3d& bias_gyr_radps) const noexcept;
    Eigen::Vector3d corrected_delta_v(const Eigen::Vector3d& bias_gyr_radps,
                                      const Eigen::Vector3d& bias_acc_mps2) const noexcept;
    Eigen::Vector3d corrected_delta_p(const Eigen::Vector3d& bias_gyr_radps,
                                      const Eigen::Vector3d& bias_acc_mps2) const noexcept;

    // Covariance of (dtheta, dv, dp), and of the two bias random walks over the interval.
    const Eigen::Matrix<double, 9, 9>& covariance() const noexcept { return cov_; }
    double bias_gyr_walk_var() const noexcept { return b_gyr_var_; }
    double bias_acc_walk_var() const noexcept { return b_acc_var_; }

    const Eigen::Matrix3d& dR_dbg() const noexcept { return dR_dbg_; }
    const Eigen::Matrix3d& dv_dbg() const noexcept { return dv_dbg_; }
    const Eigen::Matrix3d& dv_dba() const noexcept { return dv_dba_; }
    const Eigen::Matrix3d& dp_dbg() const noexcept { return dp_dbg_; }
    const Eigen::Matrix3d& dp_dba() const noexcept { return dp_dba_; }
    const Eigen::Vector3d& bias_gyr_lin() const noexcept { return bg_lin_; }
    const Eigen::Vector3d& bias_acc_lin() const noexcept { return ba_lin_; }

  private:
    core::ImuNoiseConfig noise_;
    Eigen::Vector3d bg_lin_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d ba_lin_ = Eigen::Vector3d::Zero();
    Eigen::Matrix3d delta_R_ = Eigen::Matrix3d::Identity();
    Eigen::Vector3d delta_v_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d delta_p_ = Eigen::Vector3d::Zero();
    double dt_s_ = 0.0;
    int steps_ = 0;
    Eigen::Matrix<double, 9, 9> cov_ = Eigen::Matrix<double, 9, 9>::Zero();
    double b_gyr_var_ = 0.0;
    double b_acc_var_ = 0.0;
    Eigen::Matrix3d dR_dbg_ = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d dv_dbg_ = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d dv_dba_ = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d dp_dbg_ = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d dp_dba_ = Eigen::Matrix3d::Zero();
};

}  // namespace plumb::smoother
