// Definitions of Iekf<L>, included only by the translation units that instantiate layouts.
#pragma once

#include <Eigen/Cholesky>

#include "plumb/core/iekf.hpp"

namespace plumb::core {

template <class L>
void Iekf<L>::propagate(const ImuStep& step, const ImuNoiseConfig& noise) noexcept {
    if constexpr (L::kHasImu) {
        const NavState before = x_;
        propagate_mean(step, &x_);
        propagate_covariance<L>(step, before, noise, &p_);
    }
}

template <class L>
void Iekf<L>::propagate_constant_velocity(double dt_s, const MotionPriorConfig& prior) noexcept {
    if constexpr (!L::kHasImu) {
        const NavState before = x_;
        propagate_cv_mean(dt_s, &x_);
        propagate_cv_covariance<L>(dt_s, before, prior, &p_);
    }
}

// The prior's tangent-space correction J^-1 at iterate xk (FAST-LIO2 eq. (17)): maps
// coordinates at the prior x0 to coordinates at xk. Identity except the SO(3) blocks (right
// Jacobian of the rotation difference) and the S2 block (transport between tangent planes).
template <class L>
Cov<L> prior_tangent_map(const NavState& xk, const NavState& x0, const Tangent<L>& e) {
    Cov<L> j = Cov<L>::Identity();
    j.template block<3, 3>(L::kRot, L::kRot) = so3_jr(e.template segment<3>(L::kRot));
    if constexpr (L::kHasExt) {
        j.template block<3, 3>(L::kExtRot, L::kExtRot) = so3_jr(e.template segment<3>(L::kExtRot));
    }
    if constexpr (L::kHasG) {
        const Eigen::Matrix<double, 3, 2> b0 = s2_basis(x0.gravity_world_mps2);
        const Eigen::Vector3d v = b0 * e.template segment<2>(L::kGravity);
        j.template block<2, 2>(L::kGravity, L::kGravity) =
            s2_basis(xk.gravity_world_mps2).transpose() * so3_exp(v) * b0;
    }
    return j;
}

// The gravity-direction factor's H^T R^-1 H and H^T R^-1 z (z = -r) at iterate xk: H has a
// theta block and, when g is estimated, an S2 g block (direction_factor.hpp).
template <class L>
void add_direction_rows(const DirectionMeasurement& m, const NavState& xk, Cov<L>* a,
                        Tangent<L>* rhs) {
    const DirectionResidual d =
        direction_residual(m.down_imu, xk.R_world_imu, xk.gravity_world_mps2);
    const double w = 1.0 / (m.sigma_rad * m.sigma_rad);
    const Eigen::Matrix<double, 3, 2> jt_w = w * d.j_theta.transpose();
    a->template block<3, 3>(L::kRot, L::kRot) += jt_w * d.j_theta;
    rhs->template segment<3>(L::kRot) -= jt_w * d.r;
    if constexpr (L::kHasG) {
        const Eigen::Matrix2d jg_w = w * d.j_gravity.transpose();
        const Eigen::Matrix<double, 3, 2> cross = jt_w * d.j_gravity;
        a->template block<3, 2>(L::kRot, L::kGravity) += cross;
        a->template block<2, 3>(L::kGravity, L::kRot) += cross.transpose();
        a->template block<2, 2>(L::kGravity, L::kGravity) += jg_w * d.j_gravity;
        rhs->template segment<2>(L::kGravity) -= jg_w * d.r;
    }
}

template <class L>
IekfUpdateResult Iekf<L>::update(const UpdateInputs& in) noexcept {
    constexpr int kM = L::kMeasDim;
    IekfUpdateResult result;
    const UpdateConfig& cfg = *in.config;
    const bool with_ext = L::kHasExt && cfg.estimate_extrinsic;
    const NavState x_prior = x_;
    NavState xk = x_;

    int converged_steps = 0;
    bool search = true;
    CovT a_inv = p_;
    for (int it = 0; it <= cfg.max_iteration; ++it) {
        result.iterations = it + 1;
        if (search) {
            PhaseScope scope(in.observer, Phase::kMatch);
            in.matcher->search(xk, in.points_lidar, in.count, *in.map, in.executor);
        }
        NormalEquations ne;
        {
            PhaseScope scope(in.observer, Phase::kJacobian);
            in.matcher->accumulate(xk, with_ext, &ne);
        }
        result.effective_points = ne.effective;
        if (ne.effective < cfg.min_effective_points) {
            x_ = x_prior;
            return result;
        }

        PhaseScope scope(in.observer, Phase::kSolve);
        const TangentT e = boxminus<L>(xk, x_prior);
        const CovT jinv = prior_tangent_map<L>(xk, x_prior, e);
        const CovT pk = jinv * p_ * jinv.transpose();
        const TangentT e_k = jinv * e;
        const CovT pk_inv = pk.ldlt().solve(CovT::Identity());
        // Information form: A = P_k^-1 + H^T R^-1 H; dx = A^-1 (H^T R^-1 z - P_k^-1 e_k), which
        // is FAST-LIO2's  K z - (I - K H) e_k  without forming K.
        CovT a = pk_inv;
        a.template topLeftCorner<kM, kM>() += ne.hth.template topLeftCorner<kM, kM>();
        TangentT rhs = -pk_inv * e_k;
        rhs.template head<kM>() += ne.htz.template head<kM>();
        if (in.direction != nullptr) add_direction_rows<L>(*in.direction, xk, &a, &rhs);
        const Eigen::LDLT<CovT> ldlt(a);
        TangentT dx = ldlt.solve(rhs);
        if (in.proxy != nullptr && in.proxy->enabled) {
            // Correction nulling (the study's control): the state keeps its dimension and its
            // covariance update, only the chosen blocks receive no correction.
            if constexpr (L::kHasG) {
                if (in.proxy->null_gravity) dx.template segment<2>(L::kGravity).setZero();
            }
            if constexpr (L::kHasBa) {
                if (in.proxy->null_bias_acc) dx.template segment<3>(L::kBiasAcc).setZero();
            }
        }
        if (!dx.allFinite()) {
            result.nonfinite = true;
            x_ = x_prior;
            return result;
        }
        xk = boxplus<L>(xk, dx);

        const bool step_converged = (dx.array().abs() <= cfg.converge_limit).all();
        search = step_converged;
        if (step_converged) ++converged_steps;
        // FAST-LIO2: force a re-search before the last iteration when nothing converged yet.
        if (converged_steps == 0 && it == cfg.max_iteration - 1) search = true;
        if (converged_steps > 1 || it == cfg.max_iteration) {
            // (I - K H) P_k = A^-1 in the information form.
            a_inv = ldlt.solve(CovT::Identity());
            result.converged = converged_steps > 0;
            break;
        }
    }
    const CovT p_post = 0.5 * (a_inv + a_inv.transpose());
    if (!p_post.allFinite() || !xk.pos_world_m.allFinite() || !xk.R_world_imu.allFinite() ||
        !xk.vel_world_mps.allFinite()) {
        result.nonfinite = true;
        x_ = x_prior;
        return result;
    }
    x_ = xk;
    p_ = p_post;
    result.applied = true;
    return result;
}

}  // namespace plumb::core
