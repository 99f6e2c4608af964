// Gaussian conditioning of a covariance on its trailing block (DESIGN.md §3, the matched
// 23D -> 21D switch). With x the leading and g the trailing K coordinates,
//   P_x|g = P_xx - P_xg P_gg^-1 P_gx
// is the covariance of x once g is known exactly (fixed at its mean). The marginal variant
// keeps P_xx and drops the cross terms: the study's labelled control, which forgets what the
// correlations with g said about x. Fixed-size Eigen only: nothing here allocates.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cstdint>
#include <string_view>

namespace plumb::core {

enum class ConditioningMode : std::uint8_t {
    kConditioned = 0,  // Schur complement: P_xx - P_xg P_gg^-1 P_gx
    kMarginal,         // P_xx, cross terms dropped (control, not a conditioning)
};

constexpr std::string_view conditioning_name(ConditioningMode mode) {
    return mode == ConditioningMode::kConditioned ? "conditioned" : "marginal";
}

// Parses "conditioned" / "marginal"; false for anything else.
constexpr bool parse_conditioning(std::string_view name, ConditioningMode* out) {
    if (name == "conditioned") {
        *out = ConditioningMode::kConditioned;
        return true;
    }
    if (name == "marginal") {
        *out = ConditioningMode::kMarginal;
        return true;
    }
    return false;
}

template <int kK>
struct ConditioningReport {
    bool accepted = false;
    // Static text saying why the result was refused (nullptr when accepted).
    const char* refusal = nullptr;
    Eigen::Matrix<double, kK, kK> p_gg = Eigen::Matrix<double, kK, kK>::Zero();
    double cross_norm_f = 0.0;    // ||P_xg||_F
    double min_eigenvalue = 0.0;  // of the result (after symmetrisation)
};

// Conditions the kN x kN covariance `p` on its trailing kK coordinates and writes the leading
// (kN - kK) block into `out`. Refuses (out untouched) when P_gg is not positive definite, the
// result is not finite, or its smallest eigenvalue is not > 0.
template <int kN, int kK>
ConditioningReport<kK> condition_on_trailing(
    const Eigen::Matrix<double, kN, kN>& p, ConditioningMode mode,
    Eigen::Matrix<double, kN - kK, kN - kK>* out) noexcept {
    static_assert(kK > 0 && kK < kN, "the conditioned block must be a proper trailing block");
    constexpr int kX = kN - kK;
    using MatX = Eigen::Matrix<double, kX, kX>;
    ConditioningReport<kK> report;
    report.p_gg = p.template bottomRightCorner<kK, kK>();
    const Eigen::Matrix<double, kX, kK> p_xg = p.template topRightCorner<kX, kK>();
    report.cross_norm_f = p_xg.norm();
    if (!p.allFinite()) {
        report.refusal = "covariance not finite";
        return report;
    }
    MatX result = p.template topLeftCorner<kX, kX>();
    if (mode == ConditioningMode::kConditioned) {
        // LDLT of the small block; a semi-definite P_gg would make the Schur complement
        // meaningless, so it must be strictly positive.
        const Eigen::Matrix<double, kK, kK> p_gg_sym =
            0.5 * (report.p_gg + report.p_gg.transpose());
        const Eigen::LDLT<Eigen::Matrix<double, kK, kK>> ldlt(p_gg_sym);
        if (ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
            !(ldlt.vectorD().array() > 0.0).all()) {
            report.refusal = "P_gg not positive definite";
            return report;
        }
        const Eigen::Matrix<double, kK, kX> gain = ldlt.solve(p_xg.transpose());
        result.noalias() -= p_xg * gain;
    }
    result = (0.5 * (result + result.transpose())).eval();
    if (!result.allFinite()) {
        report.refusal = "conditioned covariance not finite";
        return report;
    }
    const Eigen::SelfAdjointEigenSolver<MatX> eig(result, Eigen::EigenvaluesOnly);
    report.min_eigenvalue = eig.eigenvalues()(0);
    if (eig.info() != Eigen::Success || !(report.min_eigenvalue > 0.0)) {
        report.refusal = "conditioned covariance not positive definite";
        return report;
    }
    *out = result;
    report.accepted = true;
    return report;
}

}  // namespace plumb::core
