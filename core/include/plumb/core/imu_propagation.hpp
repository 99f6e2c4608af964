// IMU propagation of the mean and the covariance (DESIGN.md §2, FAST-LIO2 eq. (2)-(8) in
// discrete form). One step uses the midpoint of two consecutive samples.
#pragma once

#include <Eigen/Core>

#include "plumb/core/config.hpp"
#include "plumb/core/state.hpp"

namespace plumb::core {

// Bias-free midpoint inputs of one step and its length.
struct ImuStep {
    Eigen::Vector3d gyr_radps = Eigen::Vector3d::Zero();  // measured, bias included
    Eigen::Vector3d acc_mps2 = Eigen::Vector3d::Zero();   // measured, bias included
    double dt_s = 0.0;
};

// Mean: a_w = R (a_m - b_a) + g;  p += v dt + a_w dt^2 / 2;  v += a_w dt;
// R = R Exp((w_m - b_g) dt). Biases, extrinsic and g are constant over a step.
inline void propagate_mean(const ImuStep& u, NavState* x) {
    const Eigen::Vector3d acc_world =
        x->R_world_imu * (u.acc_mps2 - x->bias_acc_mps2) + x->gravity_world_mps2;
    x->pos_world_m += x->vel_world_mps * u.dt_s + 0.5 * u.dt_s * u.dt_s * acc_world;
    x->vel_world_mps += acc_world * u.dt_s;
    x->R_world_imu = x->R_world_imu * so3_exp((u.gyr_radps - x->bias_gyr_radps) * u.dt_s);
}

// The error-state transition of propagate_mean, exploited block by block: F = I except
//   dp'  = dp + dt dv + dt^2/2 (A_th dth + A_ba dba + A_g dg)
//   dth' = Exp(-w dt) dth - Jr(w dt) dt dbg
//   dv'  = dv + dt (A_th dth + A_ba dba + A_g dg)
// with A_th = -R [a]x, A_ba = -R, A_g = -[g]x B(g). `x` is the state before the step.
template <class L>
struct TransitionBlocks {
    Eigen::Matrix3d rot_rot;            // Exp(-w dt)
    Eigen::Matrix3d rot_bg;             // -Jr(w dt) dt
    Eigen::Matrix3d acc_rot;            // A_th
    Eigen::Matrix3d acc_ba;             // A_ba
    Eigen::Matrix<double, 3, 2> acc_g;  // A_g
    double dt_s;

    TransitionBlocks(const ImuStep& u, const NavState& x) : dt_s(u.dt_s) {
        const Eigen::Vector3d w_dt = (u.gyr_radps - x.bias_gyr_radps) * u.dt_s;
        const Eigen::Vector3d a = u.acc_mps2 - x.bias_acc_mps2;
        rot_rot = so3_exp(-w_dt);
        rot_bg = -so3_jr(w_dt) * u.dt_s;
        acc_rot = -x.R_world_imu * skew(a);
        acc_ba = -x.R_world_imu;
        acc_g = -skew(x.gravity_world_mps2) * s2_basis(x.gravity_world_mps2);
    }

    // out = F * in for any number of columns, touching only the non-identity rows.
    template <class In, class Out>
    void apply_left(const Eigen::MatrixBase<In>& in, Eigen::MatrixBase<Out>& out) const {
        out = in;
        Eigen::Matrix<double, 3, In::ColsAtCompileTime> acc =
            acc_rot * in.template middleRows<3>(L::kRot);
        if constexpr (L::kHasBa) acc.noalias() += acc_ba * in.template middleRows<3>(L::kBiasAcc);
        if constexpr (L::kHasG) acc.noalias() += acc_g * in.template middleRows<2>(L::kGravity);
        out.template middleRows<3>(L::kPos) +=
            dt_s * in.template middleRows<3>(L::kVel) + (0.5 * dt_s * dt_s) * acc;
        out.template middleRows<3>(L::kRot) = rot_rot * in.template middleRows<3>(L::kRot) +
                                              rot_bg * in.template middleRows<3>(L::kBiasGyr);
        out.template middleRows<3>(L::kVel) += dt_s * acc;
    }

    // Dense F, for tests and for reference only.
    Cov<L> dense() const {
        Cov<L> f;
        const Cov<L> identity = Cov<L>::Identity();
        apply_left(identity, f);
        return f;
    }
};

// P <- F P F^T + F_w Q F_w^T with Q = diag(gyr, acc, b_gyr, b_acc) dt^2 (FAST-LIO2), using
// F's block sparsity twice: M = F P, then P' = F M^T (= F P F^T, symmetric).
template <class L>
void propagate_covariance(const ImuStep& u, const NavState& x_before, const ImuNoiseConfig& q,
                          Cov<L>* p) {
    const TransitionBlocks<L> f(u, x_before);
    Cov<L> m;
    f.apply_left(*p, m);
    const Cov<L> mt = m.transpose();
    f.apply_left(mt, *p);
    const double dt2 = u.dt_s * u.dt_s;
    // Noise Jacobian F_w: -I on theta (gyro), -R on v (acc; R R^T = I), I on the bias walks.
    p->template block<3, 3>(L::kRot, L::kRot).diagonal().array() += q.gyr_cov * dt2;
    p->template block<3, 3>(L::kVel, L::kVel).diagonal().array() += q.acc_cov * dt2;
    p->template block<3, 3>(L::kBiasGyr, L::kBiasGyr).diagonal().array() += q.b_gyr_cov * dt2;
    if constexpr (L::kHasBa) {
        p->template block<3, 3>(L::kBiasAcc, L::kBiasAcc).diagonal().array() += q.b_acc_cov * dt2;
    }
    *p = 0.5 * (*p + p->transpose()).eval();
}

}  // namespace plumb::core
