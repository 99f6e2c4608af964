#include "plumb/smoother/preintegration.hpp"

#include <cmath>

namespace plumb::smoother {

using core::skew;
using core::so3_exp;
using core::so3_jr;

Preintegration::Preintegration(const Eigen::Vector3d& bias_gyr_radps,
                               const Eigen::Vector3d& bias_acc_mps2,
                               const core::ImuNoiseConfig& noise) noexcept
    : noise_(noise) {
    reset(bias_gyr_radps, bias_acc_mps2);
}

void Preintegration::reset(const Eigen::Vector3d& bias_gyr_radps,
                           const Eigen::Vector3d& bias_acc_mps2) noexcept {
    bg_lin_ = bias_gyr_radps;
    ba_lin_ = bias_acc_mps2;
    delta_R_.setIdentity();
    delta_v_.setZero();
    delta_p_.setZero();
    dt_s_ = 0.0;
    steps_ = 0;
    cov_.setZero();
    b_gyr_var_ = 0.0;
    b_acc_var_ = 0.0;
    dR_dbg_.setZero();
    dv_dbg_.setZero();
    dv_dba_.setZero();
    dp_dbg_.setZero();
    dp_dba_.setZero();
}

bool Preintegration::integrate(const Eigen::Vector3d& gyr_radps, const Eigen::Vector3d& acc_mps2,
                               double dt_s) noexcept {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !gyr_radps.allFinite() || !acc_mps2.allFinite()) {
        return false;
    }
    const Eigen::Vector3d a = acc_mps2 - ba_lin_;
    const Eigen::Vector3d w_dt = (gyr_radps - bg_lin_) * dt_s;
    const Eigen::Matrix3d dR_step = so3_exp(w_dt);
    const Eigen::Matrix3d jr = so3_jr(w_dt);
    const Eigen::Matrix3d R_a_skew = delta_R_ * skew(a);
    const double dt2 = dt_s * dt_s;

    // Error propagation (Forster eq. (59)-(63)) in the order dtheta, dv, dp:
    //   dth' = dR_step^T dth + Jr dt n_g
    //   dv'  = dv - dR [a]x dt dth + dR dt n_a
    //   dp'  = dp + dt dv - dR [a]x dt^2/2 dth + dR dt^2/2 n_a
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
    A.block<3, 3>(kPreRot, kPreRot) = dR_step.transpose();
    A.block<3, 3>(kPreVel, kPreRot) = -R_a_skew * dt_s;
    A.block<3, 3>(kPrePos, kPreRot) = -0.5 * R_a_skew * dt2;
    A.block<3, 3>(kPrePos, kPreVel) = Eigen::Matrix3d::Identity() * dt_s;
    Eigen::Matrix<double, 9, 6> B = Eigen::Matrix<double, 9, 6>::Zero();
    B.block<3, 3>(kPreRot, 0) = jr * dt_s;
    B.block<3, 3>(kPreVel, 3) = delta_R_ * dt_s;
    B.block<3, 3>(kPrePos, 3) = 0.5 * delta_R_ * dt2;
    // Per-sample covariances as the filter reads them (ImuNoiseConfig): the white noise enters a
    // step as cov * dt^2 there, so here the input noise is cov per sample, scaled by B's dt.
    Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
    Q.diagonal().head<3>().setConstant(noise_.gyr_cov);
    Q.diagonal().tail<3>().setConstant(noise_.acc_cov);
    cov_ = A * cov_ * A.transpose() + B * Q * B.transpose();
    b_gyr_var_ += noise_.b_gyr_cov * dt2;
    b_acc_var_ += noise_.b_acc_cov * dt2;

    // Bias Jacobians (Forster appendix B), with the deltas before this step.
    dp_dba_ += dv_dba_ * dt_s - 0.5 * delta_R_ * dt2;
    dp_dbg_ += dv_dbg_ * dt_s - 0.5 * R_a_skew * dR_dbg_ * dt2;
    dv_dba_ -= delta_R_ * dt_s;
    dv_dbg_ -= R_a_skew * dR_dbg_ * dt_s;
    dR_dbg_ = dR_step.transpose() * dR_dbg_ - jr * dt_s;

    // Mean (Forster eq. (38)): p first, then v, then R, each with the values before the step.
    const Eigen::Vector3d acc_i = delta_R_ * a;
    delta_p_ += delta_v_ * dt_s + 0.5 * acc_i * dt2;
    delta_v_ += acc_i * dt_s;
    delta_R_ = delta_R_ * dR_step;
    // Keep dR a rotation over long intervals.
    if ((steps_ & 63) == 63) {
        const Eigen::Quaterniond q(delta_R_);
        delta_R_ = q.normalized().toRotationMatrix();
    }
    dt_s_ += dt_s;
    ++steps_;
    return true;
}

Eigen::Matrix3d Preintegration::corrected_delta_R(
    const Eigen::Vector3d& bias_gyr_radps) const noexcept {
    return delta_R_ * so3_exp(dR_dbg_ * (bias_gyr_radps - bg_lin_));
}

Eigen::Vector3d Preintegration::corrected_delta_v(
    const Eigen::Vector3d& bias_gyr_radps, const Eigen::Vector3d& bias_acc_mps2) const noexcept {
    return delta_v_ + dv_dbg_ * (bias_gyr_radps - bg_lin_) + dv_dba_ * (bias_acc_mps2 - ba_lin_);
}

Eigen::Vector3d Preintegration::corrected_delta_p(
    const Eigen::Vector3d& bias_gyr_radps, const Eigen::Vector3d& bias_acc_mps2) const noexcept {
    return delta_p_ + dp_dbg_ * (bias_gyr_radps - bg_lin_) + dp_dba_ * (bias_acc_mps2 - ba_lin_);
}

}  // namespace plumb::smoother
