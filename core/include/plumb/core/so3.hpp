// SO(3) and S2 helpers used by the filter: exponential and logarithm maps, the right
// Jacobian, and the orthonormal tangent basis of S2 (FAST-LIO2 / IKFoM conventions).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace plumb::core {

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
    return m;
}

// Rodrigues' formula.
inline Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
    const double theta = w.norm();
    if (theta < 1e-9) return Eigen::Matrix3d::Identity() + skew(w);
    const Eigen::Vector3d axis = w / theta;
    const Eigen::Matrix3d k = skew(axis);
    return Eigen::Matrix3d::Identity() + std::sin(theta) * k + (1.0 - std::cos(theta)) * k * k;
}

inline Eigen::Vector3d so3_log(const Eigen::Matrix3d& r) {
    const Eigen::AngleAxisd aa(r);
    return aa.angle() * aa.axis();
}

// Right Jacobian Jr(w): Exp(w + dw) ~= Exp(w) Exp(Jr(w) dw).
inline Eigen::Matrix3d so3_jr(const Eigen::Vector3d& w) {
    const double theta = w.norm();
    const Eigen::Matrix3d k = skew(w);
    if (theta < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * k;
    const double t2 = theta * theta;
    return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / t2 * k +
           (theta - std::sin(theta)) / (t2 * theta) * k * k;
}

// Inverse right Jacobian.
inline Eigen::Matrix3d so3_jr_inv(const Eigen::Vector3d& w) {
    const double theta = w.norm();
    const Eigen::Matrix3d k = skew(w);
    if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * k;
    return Eigen::Matrix3d::Identity() + 0.5 * k +
           (1.0 / (theta * theta) - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * k *
               k;
}

// Orthonormal basis B (3x2) of the tangent plane of S2 at direction g (any length). The helper
// axis is the world axis least aligned with g, so B is smooth in a neighbourhood of g.
inline Eigen::Matrix<double, 3, 2> s2_basis(const Eigen::Vector3d& g) {
    const Eigen::Vector3d u = g.normalized();
    const Eigen::Vector3d a = u.cwiseAbs();
    Eigen::Vector3d helper = Eigen::Vector3d::UnitX();
    if (a.y() <= a.x() && a.y() <= a.z()) {
        helper = Eigen::Vector3d::UnitY();
    } else if (a.z() <= a.x() && a.z() <= a.y()) {
        helper = Eigen::Vector3d::UnitZ();
    }
    const Eigen::Vector3d b1 = u.cross(helper).normalized();
    const Eigen::Vector3d b2 = u.cross(b1);
    Eigen::Matrix<double, 3, 2> b;
    b.col(0) = b1;
    b.col(1) = b2;
    return b;
}

// g ⊞ d = Exp(B(g) d) g : keeps |g|.
inline Eigen::Vector3d s2_boxplus(const Eigen::Vector3d& g, const Eigen::Vector2d& d) {
    return so3_exp(s2_basis(g) * d) * g;
}

// g1 ⊟ g0: the 2D tangent coordinates at g0 of the rotation taking g0 to g1.
inline Eigen::Vector2d s2_boxminus(const Eigen::Vector3d& g1, const Eigen::Vector3d& g0) {
    const Eigen::Vector3d u0 = g0.normalized();
    const Eigen::Vector3d u1 = g1.normalized();
    const Eigen::Vector3d c = u0.cross(u1);
    const double s = c.norm();
    const double cosang = u0.dot(u1);
    if (s < 1e-12) {
        if (cosang > 0.0) return Eigen::Vector2d::Zero();
        // Antipodal: any axis; take the first basis vector (a boundary case the filter never
        // meets with a sane gravity prior).
        return Eigen::Vector2d(M_PI, 0.0);
    }
    const Eigen::Vector3d rotvec = std::atan2(s, cosang) / s * c;
    return s2_basis(g0).transpose() * rotvec;
}

}  // namespace plumb::core
