// The constant-velocity motion prior of the IMU-free layout (docs/design.md 4.3): the mean and
// covariance step that replaces IMU propagation when no IMU is used (Point-LIO's
// `imu_en: false`). Fixed-size Eigen; nothing allocates.
#pragma once

#include <Eigen/Core>

#include "plumb/core/config.hpp"
#include "plumb/core/state.hpp"

namespace plumb::core {

// Mean over dt: p += v dt; R = R Exp(w dt); v and w constant.
inline void propagate_cv_mean(double dt_s, NavState* x) {
    x->pos_world_m += x->vel_world_mps * dt_s;
    x->R_world_imu = x->R_world_imu * so3_exp(x->angvel_imu_radps * dt_s);
}

// The error-state transition of propagate_cv_mean (right perturbation R = R^ Exp(dth)):
//   dp' = dp + dt dv,  dth' = Exp(-w dt) dth + Jr(w dt) dt dw,  dv' = dv,  dw' = dw.
// `x` is the state before the step.
template <class L>
Cov<L> cv_transition(double dt_s, const NavState& x) {
    static_assert(L::kAngVel >= 0, "the constant-velocity prior needs the angular velocity");
    const Eigen::Vector3d w_dt = x.angvel_imu_radps * dt_s;
    Cov<L> f = Cov<L>::Identity();
    f.template block<3, 3>(L::kPos, L::kVel).diagonal().setConstant(dt_s);
    f.template block<3, 3>(L::kRot, L::kRot) = so3_exp(-w_dt);
    f.template block<3, 3>(L::kRot, L::kAngVel) = so3_jr(w_dt) * dt_s;
    return f;
}

// P <- F P F^T + Q, Q the white-acceleration noise integrated over dt for each (position,
// velocity) and (rotation, angular velocity) pair: psd [dt^3/3, dt^2/2; dt^2/2, dt].
template <class L>
void propagate_cv_covariance(double dt_s, const NavState& x_before, const MotionPriorConfig& q,
                             Cov<L>* p) {
    const Cov<L> f = cv_transition<L>(dt_s, x_before);
    *p = (f * (*p) * f.transpose()).eval();
    const double d1 = dt_s;
    const double d2 = 0.5 * dt_s * dt_s;
    const double d3 = dt_s * dt_s * dt_s / 3.0;
    auto add_pair = [p, d1, d2, d3](int a, int b, double psd) {
        p->template block<3, 3>(a, a).diagonal().array() += psd * d3;
        p->template block<3, 3>(a, b).diagonal().array() += psd * d2;
        p->template block<3, 3>(b, a).diagonal().array() += psd * d2;
        p->template block<3, 3>(b, b).diagonal().array() += psd * d1;
    };
    add_pair(L::kPos, L::kVel, q.acc_psd);
    add_pair(L::kRot, L::kAngVel, q.ang_acc_psd);
    *p = 0.5 * (*p + p->transpose()).eval();
}

}  // namespace plumb::core
