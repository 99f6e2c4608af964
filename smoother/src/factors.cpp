// Ceres cost functions of the smoother (autodiff on templated residuals; the tests check them
// against perturbation through evaluate_factor).
#include "plumb/smoother/factors.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/cost_function.h>
#include <ceres/manifold.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "plumb/core/so3.hpp"

namespace plumb::smoother {
namespace {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Quat = Eigen::Quaternion<T>;

template <typename T>
Quat<T> quat_exp(const Vec3<T>& w) {
    const T aa[3] = {w[0], w[1], w[2]};
    T q[4];
    ceres::AngleAxisToQuaternion(aa, q);  // w x y z
    return Quat<T>(q[0], q[1], q[2], q[3]);
}

template <typename T>
Vec3<T> quat_log(const Quat<T>& q) {
    const T qq[4] = {q.w(), q.x(), q.y(), q.z()};
    T aa[3];
    ceres::QuaternionToAngleAxis(qq, aa);
    return Vec3<T>(aa[0], aa[1], aa[2]);
}

// The pose block [p, q] with p + dp and q Exp(dtheta): the filter's right perturbation.
struct PosePlus {
    template <typename T>
    bool Plus(const T* x, const T* delta, T* out) const {
        for (int i = 0; i < 3; ++i) out[i] = x[i] + delta[i];
        const Eigen::Map<const Quat<T>> q(x + 3);
        const Vec3<T> w(delta[3], delta[4], delta[5]);
        Eigen::Map<Quat<T>> qo(out + 3);
        qo = (q * quat_exp(w)).normalized();
        return true;
    }
    template <typename T>
    bool Minus(const T* y, const T* x, T* out) const {
        for (int i = 0; i < 3; ++i) out[i] = y[i] - x[i];
        const Eigen::Map<const Quat<T>> qx(x + 3);
        const Eigen::Map<const Quat<T>> qy(y + 3);
        const Vec3<T> w = quat_log(Quat<T>(qx.conjugate() * qy));
        for (int i = 0; i < 3; ++i) out[3 + i] = w[i];
        return true;
    }
};
using PoseManifold = ceres::AutoDiffManifold<PosePlus, 7, 6>;

template <int N>
using SqrtInfo = Eigen::Matrix<double, N, N>;

// Upper factor U with U^T U = info (residual U r has cost r^T info r).
template <int N>
SqrtInfo<N> sqrt_information(const Eigen::Matrix<double, N, N>& info) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(0.5 * (info + info.transpose()));
    const Eigen::Matrix<double, N, 1> s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    return s.asDiagonal() * es.eigenvectors().transpose();
}

struct ImuFunctor {
    Eigen::Quaterniond dq;
    Eigen::Vector3d dv, dp, bg_lin, ba_lin;
    Eigen::Matrix3d dR_dbg, dv_dbg, dv_dba, dp_dbg, dp_dba;
    double T_s = 0.0;
    double g_mps2 = 9.809;
    SqrtInfo<15> sqrt_info;

    template <typename T>
    bool operator()(const T* pose_i, const T* vel_i, const T* bg_i, const T* ba_i, const T* pose_j,
                    const T* vel_j, const T* bg_j, const T* ba_j, const T* g_dir,
                    T* residual) const {
        const Eigen::Map<const Vec3<T>> p_i(pose_i), p_j(pose_j), v_i(vel_i), v_j(vel_j);
        const Eigen::Map<const Quat<T>> q_i(pose_i + 3), q_j(pose_j + 3);
        const Eigen::Map<const Vec3<T>> bgi(bg_i), bgj(bg_j), bai(ba_i), baj(ba_j), u(g_dir);
        const Vec3<T> dbg = bgi - bg_lin.cast<T>();
        const Vec3<T> dba = bai - ba_lin.cast<T>();
        // First-order bias correction (Forster eq. (44)).
        const Quat<T> dq_c = dq.cast<T>() * quat_exp(Vec3<T>(dR_dbg.cast<T>() * dbg));
        const Vec3<T> dv_c = dv.cast<T>() + dv_dbg.cast<T>() * dbg + dv_dba.cast<T>() * dba;
        const Vec3<T> dp_c = dp.cast<T>() + dp_dbg.cast<T>() * dbg + dp_dba.cast<T>() * dba;
        const Vec3<T> g = T(g_mps2) * u;
        const T dt(T_s);
        const Quat<T> q_i_inv = q_i.conjugate();
        Eigen::Matrix<T, 15, 1> r;
        r.template segment<3>(0) = quat_log(Quat<T>(dq_c.conjugate() * q_i_inv * q_j));
        r.template segment<3>(3) = q_i_inv * (v_j - v_i - g * dt) - dv_c;
        r.template segment<3>(6) = q_i_inv * (p_j - p_i - v_i * dt - T(0.5) * g * dt * dt) - dp_c;
        r.template segment<3>(9) = bgj - bgi;
        r.template segment<3>(12) = baj - bai;
        Eigen::Map<Eigen::Matrix<T, 15, 1>> out(residual);
        out = sqrt_info.cast<T>() * r;
        return true;
    }
};

struct RelativePoseFunctor {
    Eigen::Quaterniond dq;
    Eigen::Vector3d dp;
    SqrtInfo<6> sqrt_info;

    template <typename T>
    bool operator()(const T* pose_i, const T* pose_j, T* residual) const {
        const Eigen::Map<const Vec3<T>> p_i(pose_i), p_j(pose_j);
        const Eigen::Map<const Quat<T>> q_i(pose_i + 3), q_j(pose_j + 3);
        Eigen::Matrix<T, 6, 1> r;
        r.template head<3>() = q_i.conjugate() * (p_j - p_i) - dp.cast<T>();
        r.template tail<3>() = quat_log(Quat<T>(dq.cast<T>().conjugate() * q_i.conjugate() * q_j));
        Eigen::Map<Eigen::Matrix<T, 6, 1>> out(residual);
        out = sqrt_info.cast<T>() * r;
        return true;
    }
};

struct PosePriorFunctor {
    Eigen::Quaterniond q0;
    Eigen::Vector3d p0;
    SqrtInfo<6> sqrt_info;

    template <typename T>
    bool operator()(const T* pose, T* residual) const {
        const Eigen::Map<const Vec3<T>> p(pose);
        const Eigen::Map<const Quat<T>> q(pose + 3);
        Eigen::Matrix<T, 6, 1> r;
        r.template head<3>() = p - p0.cast<T>();
        r.template tail<3>() = quat_log(Quat<T>(q0.cast<T>().conjugate() * q));
        Eigen::Map<Eigen::Matrix<T, 6, 1>> out(residual);
        out = sqrt_info.cast<T>() * r;
        return true;
    }
};

struct DirectionFunctor {
    Eigen::Matrix<double, 3, 2> basis;  // B(d)
    double inv_sigma = 1.0;

    template <typename T>
    bool operator()(const T* pose, const T* g_dir, T* residual) const {
        const Eigen::Map<const Quat<T>> q(pose + 3);
        const Eigen::Map<const Vec3<T>> u(g_dir);
        const Vec3<T> u_imu = q.conjugate() * u;
        const Eigen::Matrix<T, 2, 1> r = basis.transpose().cast<T>() * u_imu;
        residual[0] = T(inv_sigma) * r[0];
        residual[1] = T(inv_sigma) * r[1];
        return true;
    }
};

// Fixed blocks pose (7), vel, bg, ba, g_dir (3 each): the prior of one kept keyframe and the
// window's gravity, the only shape marginalisation produces here (tangent 6+3+3+3+2 = 17).
struct MarginalFunctor {
    MarginalPrior prior;
    Eigen::Matrix<double, 3, 2> g_chart;  // P (P^T P)^-1, P the PlusJacobian at u_lin

    template <typename T>
    bool operator()(const T* pose, const T* vel, const T* bg, const T* ba, const T* g_dir,
                    T* residual) const {
        Eigen::Matrix<T, 17, 1> dx;
        const Eigen::VectorXd& x0 = prior.x_lin[0];
        for (int i = 0; i < 3; ++i) dx[i] = pose[i] - T(x0[i]);
        const Quat<T> q0{T(x0[6]), T(x0[3]), T(x0[4]), T(x0[5])};
        const Eigen::Map<const Quat<T>> q(pose + 3);
        dx.template segment<3>(3) = quat_log(Quat<T>(q0.conjugate() * q));
        const T* vec[3] = {vel, bg, ba};
        for (int b = 0; b < 3; ++b) {
            for (int i = 0; i < 3; ++i) dx[6 + 3 * b + i] = vec[b][i] - T(prior.x_lin[1 + b][i]);
        }
        Vec3<T> du;
        for (int i = 0; i < 3; ++i) du[i] = g_dir[i] - T(prior.x_lin[4][i]);
        dx.template segment<2>(15) = g_chart.transpose().cast<T>() * du;
        Eigen::Map<Eigen::Matrix<T, 17, 1>> out(residual);
        out = prior.sqrt_info.cast<T>() * dx + prior.r0.cast<T>();
        return true;
    }
};

}  // namespace

int ambient_size(BlockKind kind) noexcept { return kind == BlockKind::kPose ? 7 : 3; }
int tangent_size(BlockKind kind) noexcept {
    switch (kind) {
        case BlockKind::kPose:
            return 6;
        case BlockKind::kGravityDir:
            return 2;
        case BlockKind::kVector3:
            break;
    }
    return 3;
}

void CostFunctionDeleter::operator()(ceres::CostFunction* f) const noexcept { delete f; }
void ManifoldDeleter::operator()(ceres::Manifold* m) const noexcept { delete m; }

ManifoldPtr make_manifold(BlockKind kind) {
    switch (kind) {
        case BlockKind::kPose:
            return ManifoldPtr(new PoseManifold);
        case BlockKind::kGravityDir:
            return ManifoldPtr(new ceres::SphereManifold<3>);
        case BlockKind::kVector3:
            break;
    }
    return nullptr;
}

void block_plus(BlockKind kind, const double* x, const double* delta, double* out) noexcept {
    switch (kind) {
        case BlockKind::kPose:
            PosePlus{}.Plus(x, delta, out);
            return;
        case BlockKind::kGravityDir:
            ceres::SphereManifold<3>{}.Plus(x, delta, out);
            return;
        case BlockKind::kVector3:
            break;
    }
    for (int i = 0; i < 3; ++i) out[i] = x[i] + delta[i];
}

FactorPtr make_imu_factor(const Preintegration& pre, double gravity_mps2) {
    auto* f = new ImuFunctor;
    f->dq = Eigen::Quaterniond(pre.delta_R()).normalized();
    f->dv = pre.delta_v_mps();
    f->dp = pre.delta_p_m();
    f->bg_lin = pre.bias_gyr_lin();
    f->ba_lin = pre.bias_acc_lin();
    f->dR_dbg = pre.dR_dbg();
    f->dv_dbg = pre.dv_dbg();
    f->dv_dba = pre.dv_dba();
    f->dp_dbg = pre.dp_dbg();
    f->dp_dba = pre.dp_dba();
    f->T_s = pre.dt_s();
    f->g_mps2 = gravity_mps2;
    Eigen::Matrix<double, 15, 15> cov = Eigen::Matrix<double, 15, 15>::Zero();
    cov.topLeftCorner<9, 9>() = pre.covariance();
    // A floor keeps a very short interval (a few samples) from an information near 1e12.
    cov.diagonal().head<9>().array() += 1e-10;
    cov.diagonal().segment<3>(9).setConstant(std::max(pre.bias_gyr_walk_var(), 1e-14));
    cov.diagonal().segment<3>(12).setConstant(std::max(pre.bias_acc_walk_var(), 1e-14));
    f->sqrt_info = sqrt_information<15>(cov.inverse());
    return FactorPtr(new ceres::AutoDiffCostFunction<ImuFunctor, 15, 7, 3, 3, 3, 7, 3, 3, 3, 3>(f));
}

FactorPtr make_relative_pose_factor(const Eigen::Matrix3d& dR_ij, const Eigen::Vector3d& dp_ij_m,
                                    const Eigen::Matrix<double, 6, 6>& info) {
    auto* f = new RelativePoseFunctor;
    f->dq = Eigen::Quaterniond(dR_ij).normalized();
    f->dp = dp_ij_m;
    f->sqrt_info = sqrt_information<6>(info);
    return FactorPtr(new ceres::AutoDiffCostFunction<RelativePoseFunctor, 6, 7, 7>(f));
}

FactorPtr make_pose_prior_factor(const Eigen::Matrix3d& R_world_imu,
                                 const Eigen::Vector3d& p_world_m,
                                 const Eigen::Matrix<double, 6, 6>& info) {
    auto* f = new PosePriorFunctor;
    f->q0 = Eigen::Quaterniond(R_world_imu).normalized();
    f->p0 = p_world_m;
    f->sqrt_info = sqrt_information<6>(info);
    return FactorPtr(new ceres::AutoDiffCostFunction<PosePriorFunctor, 6, 7>(f));
}

FactorPtr make_direction_factor(const Eigen::Vector3d& down_imu, double sigma_rad) {
    auto* f = new DirectionFunctor;
    f->basis = core::s2_basis(down_imu);
    f->inv_sigma = 1.0 / sigma_rad;
    return FactorPtr(new ceres::AutoDiffCostFunction<DirectionFunctor, 2, 7, 3>(f));
}

FactorPtr make_marginal_prior_factor(const MarginalPrior& prior) {
    auto* f = new MarginalFunctor;
    f->prior = prior;
    ceres::SphereManifold<3> sphere;
    Eigen::Matrix<double, 3, 2, Eigen::RowMajor> p;
    sphere.PlusJacobian(prior.x_lin[4].data(), p.data());
    // The chart (P^T P)^-1 P^T (u - u_lin): first order equal to the sphere's own Minus, with the
    // tangent coordinates of the Jacobians the Schur complement was built from.
    const Eigen::Matrix<double, 3, 2> pc = p;
    f->g_chart = (pc * (pc.transpose() * pc).inverse());
    return FactorPtr(new ceres::AutoDiffCostFunction<MarginalFunctor, 17, 7, 3, 3, 3, 3>(f));
}

bool evaluate_factor(const ceres::CostFunction& f, const std::vector<const double*>& blocks,
                     const std::vector<BlockKind>& kinds, FactorEvaluation* out) {
    const int m = f.num_residuals();
    const auto& sizes = f.parameter_block_sizes();
    if (sizes.size() != blocks.size() || kinds.size() != blocks.size()) return false;
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> amb(
        blocks.size());
    std::vector<double*> jac(blocks.size());
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        amb[b].resize(m, sizes[b]);
        jac[b] = amb[b].data();
    }
    out->residual.resize(m);
    if (!f.Evaluate(blocks.data(), out->residual.data(), jac.data())) return false;
    out->jacobians.resize(blocks.size());
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        const int t = tangent_size(kinds[b]);
        const ManifoldPtr manifold = make_manifold(kinds[b]);
        if (!manifold) {
            out->jacobians[b] = amb[b];
            continue;
        }
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> plus(sizes[b], t);
        manifold->PlusJacobian(blocks[b], plus.data());
        out->jacobians[b] = amb[b] * plus;
    }
    return true;
}

}  // namespace plumb::smoother
