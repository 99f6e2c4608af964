// The gravity-direction factor (DESIGN.md §2, last paragraph): a 2D residual between the AHRS
// body-frame down direction d and the filter's gravity direction seen from the body,
// u = R^T g / |g|:   r = B(d)^T u,   B(d) the orthonormal S2 tangent basis at d (so3.hpp).
// r = 0 when u = d; |r| = sin(angle(d, u)). Jacobians are for the filter's right perturbations
// R Exp(dtheta) and g ⊞ dg = Exp(B(g) dg) g, so the IEKF adds H^T R^-1 H and H^T R^-1 (-r) on
// the theta (and, when g is estimated, the g tangent) blocks of its information form.
#pragma once

#include <Eigen/Core>

namespace plumb::core {

struct DirectionResidual {
    Eigen::Vector2d r = Eigen::Vector2d::Zero();                                  // B(d)^T u
    Eigen::Matrix<double, 2, 3> j_theta = Eigen::Matrix<double, 2, 3>::Zero();    // dr / dtheta
    Eigen::Matrix<double, 2, 2> j_gravity = Eigen::Matrix<double, 2, 2>::Zero();  // dr / dg (S2)
};

// `down_imu` unit (the AHRS output), `gravity_world_mps2` of any non-zero length.
//   dr/dtheta = B(d)^T [u]x                     (u' = Exp(-dtheta) u)
//   dr/dg     = -B(d)^T R^T [g/|g|]x B(g)        (g' = Exp(B(g) dg) g)
DirectionResidual direction_residual(const Eigen::Vector3d& down_imu,
                                     const Eigen::Matrix3d& R_world_imu,
                                     const Eigen::Vector3d& gravity_world_mps2) noexcept;

// Angle in degrees between d and R^T g (atan2 of |r| and d . u): the residual norm the scans
// log before and after the update.
double direction_angle_deg(const Eigen::Vector3d& down_imu, const Eigen::Matrix3d& R_world_imu,
                           const Eigen::Vector3d& gravity_world_mps2) noexcept;

// What the IEKF needs of the factor for one update: d at the scan end and its noise.
struct DirectionMeasurement {
    Eigen::Vector3d down_imu = Eigen::Vector3d(0.0, 0.0, -1.0);  // unit, IMU frame
    double sigma_rad = 0.0349;                                   // per residual component
};

}  // namespace plumb::core
