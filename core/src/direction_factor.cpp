#include "plumb/core/direction_factor.hpp"

#include <cmath>

#include "plumb/core/so3.hpp"

namespace plumb::core {

DirectionResidual direction_residual(const Eigen::Vector3d& down_imu,
                                     const Eigen::Matrix3d& R_world_imu,
                                     const Eigen::Vector3d& gravity_world_mps2) noexcept {
    DirectionResidual out;
    const Eigen::Vector3d g_unit = gravity_world_mps2.normalized();
    const Eigen::Vector3d u = R_world_imu.transpose() * g_unit;
    const Eigen::Matrix<double, 3, 2> bd = s2_basis(down_imu);
    out.r = bd.transpose() * u;
    out.j_theta = bd.transpose() * skew(u);
    out.j_gravity =
        -bd.transpose() * R_world_imu.transpose() * skew(g_unit) * s2_basis(gravity_world_mps2);
    return out;
}

double direction_angle_deg(const Eigen::Vector3d& down_imu, const Eigen::Matrix3d& R_world_imu,
                           const Eigen::Vector3d& gravity_world_mps2) noexcept {
    const Eigen::Vector3d u = R_world_imu.transpose() * gravity_world_mps2.normalized();
    return std::atan2(down_imu.cross(u).norm(), down_imu.dot(u)) * 180.0 / M_PI;
}

}  // namespace plumb::core
