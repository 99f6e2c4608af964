// The composite manifold state x = (p, R, R_LI, t_LI, v, b_g, b_a, g) of DESIGN.md §2, and its
// ⊞ / ⊟ for a given layout. The value always holds every quantity; a layout decides which of
// them are estimated (in the tangent vector) and which stay constant.
#pragma once

#include <Eigen/Core>

#include "plumb/core/layout.hpp"
#include "plumb/core/so3.hpp"

namespace plumb::core {

struct NavState {
    Eigen::Vector3d pos_world_m = Eigen::Vector3d::Zero();      // p: IMU position in world
    Eigen::Matrix3d R_world_imu = Eigen::Matrix3d::Identity();  // R
    Eigen::Matrix3d R_imu_lidar = Eigen::Matrix3d::Identity();  // R_LI: LiDAR to IMU
    Eigen::Vector3d t_imu_lidar_m = Eigen::Vector3d::Zero();    // t_LI: LiDAR origin in IMU
    Eigen::Vector3d vel_world_mps = Eigen::Vector3d::Zero();    // v
    Eigen::Vector3d bias_gyr_radps = Eigen::Vector3d::Zero();   // b_g
    Eigen::Vector3d bias_acc_mps2 = Eigen::Vector3d::Zero();    // b_a
    Eigen::Vector3d gravity_world_mps2 = Eigen::Vector3d(0.0, 0.0, -9.809);  // g on S2(|g|)
    // w: body-frame angular velocity, a state of the IMU-free layout only (zero otherwise).
    Eigen::Vector3d angvel_imu_radps = Eigen::Vector3d::Zero();
};

template <class L>
using Tangent = Eigen::Matrix<double, L::kDim, 1>;
template <class L>
using Cov = Eigen::Matrix<double, L::kDim, L::kDim>;

// x ⊞ dx: additive on vectors, right-multiplicative on SO(3), S2 boxplus on gravity.
template <class L>
NavState boxplus(const NavState& x, const Tangent<L>& dx) {
    NavState y = x;
    y.pos_world_m += dx.template segment<3>(L::kPos);
    y.R_world_imu = x.R_world_imu * so3_exp(dx.template segment<3>(L::kRot));
    if constexpr (L::kHasExt) {
        y.R_imu_lidar = x.R_imu_lidar * so3_exp(dx.template segment<3>(L::kExtRot));
        y.t_imu_lidar_m += dx.template segment<3>(L::kExtPos);
    }
    y.vel_world_mps += dx.template segment<3>(L::kVel);
    if constexpr (L::kBiasGyr >= 0) y.bias_gyr_radps += dx.template segment<3>(L::kBiasGyr);
    if constexpr (L::kHasBa) y.bias_acc_mps2 += dx.template segment<3>(L::kBiasAcc);
    if constexpr (L::kHasG) {
        y.gravity_world_mps2 =
            s2_boxplus(x.gravity_world_mps2, dx.template segment<2>(L::kGravity));
    }
    if constexpr (L::kAngVel >= 0) y.angvel_imu_radps += dx.template segment<3>(L::kAngVel);
    return y;
}

// x1 ⊟ x0 in the tangent space at x0.
template <class L>
Tangent<L> boxminus(const NavState& x1, const NavState& x0) {
    Tangent<L> d;
    d.template segment<3>(L::kPos) = x1.pos_world_m - x0.pos_world_m;
    d.template segment<3>(L::kRot) = so3_log(x0.R_world_imu.transpose() * x1.R_world_imu);
    if constexpr (L::kHasExt) {
        d.template segment<3>(L::kExtRot) = so3_log(x0.R_imu_lidar.transpose() * x1.R_imu_lidar);
        d.template segment<3>(L::kExtPos) = x1.t_imu_lidar_m - x0.t_imu_lidar_m;
    }
    d.template segment<3>(L::kVel) = x1.vel_world_mps - x0.vel_world_mps;
    if constexpr (L::kBiasGyr >= 0) {
        d.template segment<3>(L::kBiasGyr) = x1.bias_gyr_radps - x0.bias_gyr_radps;
    }
    if constexpr (L::kHasBa)
        d.template segment<3>(L::kBiasAcc) = x1.bias_acc_mps2 - x0.bias_acc_mps2;
    if constexpr (L::kHasG) {
        d.template segment<2>(L::kGravity) =
            s2_boxminus(x1.gravity_world_mps2, x0.gravity_world_mps2);
    }
    if constexpr (L::kAngVel >= 0) {
        d.template segment<3>(L::kAngVel) = x1.angvel_imu_radps - x0.angvel_imu_radps;
    }
    return d;
}

}  // namespace plumb::core
