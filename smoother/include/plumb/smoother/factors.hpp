// The factors of the keyframe smoother (issue 20) as Ceres cost functions, created here so that
// only factors.cpp and smoother.cpp include Ceres. Parameter blocks of one keyframe:
//   pose  [p_world_m (3), q_world_imu (4, Eigen order x y z w)]  tangent (dp, dtheta), right
//         perturbation R Exp(dtheta) as the filter's boxplus (PoseManifold below);
//   vel   v_world_mps (3);  bias_gyr b_g (3);  bias_acc b_a (3);
// and one block for the window: the unit gravity direction (3) on S2 (Ceres' SphereManifold,
// tangent 2), with the fixed magnitude |g| held by the factors. A layout that removes g or b_a
// holds those blocks constant, so Ceres drops them from the problem (the state dimension changes;
// no tight prior).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "plumb/smoother/preintegration.hpp"

namespace ceres {
class CostFunction;
class Manifold;
}  // namespace ceres

namespace plumb::smoother {

enum class BlockKind : int {
    kPose = 0,    // 7 ambient, 6 tangent
    kVector3,     // 3 / 3
    kGravityDir,  // 3 / 2 (unit sphere)
};
int ambient_size(BlockKind kind) noexcept;
int tangent_size(BlockKind kind) noexcept;

struct CostFunctionDeleter {
    void operator()(ceres::CostFunction* f) const noexcept;
};
using FactorPtr = std::unique_ptr<ceres::CostFunction, CostFunctionDeleter>;
struct ManifoldDeleter {
    void operator()(ceres::Manifold* m) const noexcept;
};
using ManifoldPtr = std::unique_ptr<ceres::Manifold, ManifoldDeleter>;

// The manifold of a block kind (nullptr for kVector3: Euclidean).
ManifoldPtr make_manifold(BlockKind kind);

// x ⊞ delta of one block (out may not alias x).
void block_plus(BlockKind kind, const double* x, const double* delta, double* out) noexcept;

// IMU preintegration factor between keyframes i and j (Forster eq. (45)) with the bias random
// walks, 15 residuals (r_theta, r_v, r_p, r_bg, r_ba) whitened by the preintegration's covariance
// and the walk variances. Blocks: pose_i, vel_i, bg_i, ba_i, pose_j, vel_j, bg_j, ba_j, g_dir.
FactorPtr make_imu_factor(const Preintegration& pre, double gravity_mps2);

// LiDAR relative-pose factor: measured T_ij = T_i^-1 T_j (from two scan-to-map registrations),
// residual (R_i^T (p_j - p_i) - dp_ij, Log(dR_ij^T R_i^T R_j)) whitened by `info` (6x6, order
// p then theta, in frame i). Blocks: pose_i, pose_j.
FactorPtr make_relative_pose_factor(const Eigen::Matrix3d& dR_ij, const Eigen::Vector3d& dp_ij_m,
                                    const Eigen::Matrix<double, 6, 6>& info);

// Absolute pose prior (the first keyframe's anchor), same residual order. Blocks: pose.
FactorPtr make_pose_prior_factor(const Eigen::Matrix3d& R_world_imu,
                                 const Eigen::Vector3d& p_world_m,
                                 const Eigen::Matrix<double, 6, 6>& info);

// The study's gravity-direction factor (core/direction_factor.hpp): r = B(d)^T R^T u / sigma with
// u the unit gravity direction of the window and d the AHRS down direction. Blocks: pose, g_dir.
FactorPtr make_direction_factor(const Eigen::Vector3d& down_imu, double sigma_rad);

// Marginalisation prior on the blocks kept after the oldest keyframe is removed: residual
// S (x ⊟ x_lin) + r0 over the tangent spaces of `kinds` (S^T S = H', S^T r0 = b' of the Schur
// complement). Pose and vector blocks use their exact ⊟; the gravity direction the first-order
// chart P^T (u - u_lin) of its manifold at u_lin.
struct MarginalPrior {
    std::vector<BlockKind> kinds;
    std::vector<Eigen::VectorXd> x_lin;  // ambient values at linearisation
    Eigen::MatrixXd sqrt_info;           // S, rows = sum of tangent sizes
    Eigen::VectorXd r0;
};
FactorPtr make_marginal_prior_factor(const MarginalPrior& prior);

// Residual and Jacobians in the tangent spaces of the blocks (Ceres' ambient Jacobian times the
// manifold's PlusJacobian): what the tests check by perturbation and what marginalisation
// stacks. Jacobians of blocks listed in `skip` (held constant) are left empty. False when the
// cost function failed.
struct FactorEvaluation {
    Eigen::VectorXd residual;
    std::vector<Eigen::MatrixXd> jacobians;  // residuals x tangent size, per block
};
bool evaluate_factor(const ceres::CostFunction& f, const std::vector<const double*>& blocks,
                     const std::vector<BlockKind>& kinds, FactorEvaluation* out);

}  // namespace plumb::smoother
