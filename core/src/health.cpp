#include "plumb/core/health.hpp"

#include <algorithm>

namespace plumb::core {

const char* to_string(HealthLevel level) noexcept {
    switch (level) {
        case HealthLevel::kOk:
            return "OK";
        case HealthLevel::kWarn:
            return "WARN";
        case HealthLevel::kError:
            return "ERROR";
    }
    return "unknown";
}

const char* to_string(DivergenceReason reason) noexcept {
    switch (reason) {
        case DivergenceReason::kNonFinite:
            return "nonfinite";
        case DivergenceReason::kCovNotPd:
            return "covariance_not_pd";
        case DivergenceReason::kSpeed:
            return "speed";
        case DivergenceReason::kBiasAcc:
            return "bias_acc";
        case DivergenceReason::kBiasGyr:
            return "bias_gyr";
        case DivergenceReason::kLowPoints:
            return "low_effective_points";
        case DivergenceReason::kInnovation:
            return "innovation";
        case DivergenceReason::kCorrectionGap:
            return "correction_gap";
    }
    return "unknown";
}

const char* to_string(RejectReason reason) noexcept {
    switch (reason) {
        case RejectReason::kTooFewPoints:
            return "too_few_points";
        case RejectReason::kNonFinite:
            return "nonfinite";
        case RejectReason::kNoPoints:
            return "no_points";
        case RejectReason::kNoMap:
            return "no_map";
    }
    return "unknown";
}

const char* to_string(SwitchCause cause) noexcept {
    switch (cause) {
        case SwitchCause::kRequest:
            return "request";
        case SwitchCause::kAtTime:
            return "at_time_s";
        case SwitchCause::kCorrectionGap:
            return "first_correction_gap_s";
        case SwitchCause::kGravityConverged:
            return "gravity_converged";
    }
    return "unknown";
}

const char* to_string(SwitchTrigger trigger) noexcept {
    switch (trigger) {
        case SwitchTrigger::kNever:
            return "never";
        case SwitchTrigger::kAtTime:
            return "at_time_s";
        case SwitchTrigger::kFirstCorrectionGap:
            return "first_correction_gap_s";
        case SwitchTrigger::kGravityConverged:
            return "gravity_converged";
    }
    return "unknown";
}

bool parse_switch_trigger(std::string_view name, SwitchTrigger* out) noexcept {
    for (SwitchTrigger t : {SwitchTrigger::kNever, SwitchTrigger::kAtTime,
                            SwitchTrigger::kFirstCorrectionGap, SwitchTrigger::kGravityConverged}) {
        if (name == to_string(t)) {
            *out = t;
            return true;
        }
    }
    return false;
}

int CorrectionAccounting::bin_of(double interval_s) noexcept {
    const auto it = std::upper_bound(kGapBinEdges.begin(), kGapBinEdges.end(), interval_s);
    return static_cast<int>(it - kGapBinEdges.begin());
}

double CorrectionAccounting::current_gap_s(double now_s) const noexcept {
    if (!std::isfinite(stats_.last_anchor_s)) return 0.0;
    return std::max(0.0, now_s - stats_.last_anchor_s);
}

double CorrectionAccounting::close_interval(double stamp_s) noexcept {
    const double gap = current_gap_s(stamp_s);
    stats_.longest_gap_s = std::max(stats_.longest_gap_s, gap);
    stats_.last_anchor_s = stamp_s;
    return gap;
}

double CorrectionAccounting::on_correction(double stamp_s, bool converged) noexcept {
    const bool first = !std::isfinite(stats_.last_anchor_s);
    const double gap = close_interval(stamp_s);
    ++stats_.corrections;
    if (!converged) ++stats_.corrections_not_converged;
    if (!first) {
        stats_.last_interval_s = gap;
        ++stats_.gap_histogram[static_cast<std::size_t>(bin_of(gap))];
    }
    return gap;
}

double CorrectionAccounting::on_map_initialized(double stamp_s) noexcept {
    ++stats_.rejections_total;
    ++stats_.rejections[static_cast<std::size_t>(RejectReason::kNoMap)];
    return close_interval(stamp_s);
}

double CorrectionAccounting::on_rejection(double stamp_s, RejectReason reason) noexcept {
    ++stats_.rejections_total;
    ++stats_.rejections[static_cast<std::size_t>(reason)];
    const double gap = current_gap_s(stamp_s);
    stats_.longest_gap_s = std::max(stats_.longest_gap_s, gap);
    return gap;
}

DivergenceVerdict check_divergence(const HealthSample& s, const HealthConfig& c) noexcept {
    DivergenceVerdict v;
    auto fail = [&v](DivergenceReason r, double value, double limit) {
        v.diverged = true;
        v.reason = r;
        v.value = value;
        v.limit = limit;
        return v;
    };
    const NavState& x = *s.state;
    const bool finite = x.pos_world_m.allFinite() && x.R_world_imu.allFinite() &&
                        x.vel_world_mps.allFinite() && x.bias_gyr_radps.allFinite() &&
                        x.bias_acc_mps2.allFinite() && x.gravity_world_mps2.allFinite();
    if (!finite || !s.covariance_finite) return fail(DivergenceReason::kNonFinite, 0.0, 0.0);
    if (!s.covariance_pd) return fail(DivergenceReason::kCovNotPd, 0.0, 0.0);
    const double speed = x.vel_world_mps.norm();
    if (speed > c.max_speed_mps) return fail(DivergenceReason::kSpeed, speed, c.max_speed_mps);
    const double ba = x.bias_acc_mps2.norm();
    if (ba > c.max_bias_acc_mps2) return fail(DivergenceReason::kBiasAcc, ba, c.max_bias_acc_mps2);
    const double bg = x.bias_gyr_radps.norm();
    if (bg > c.max_bias_gyr_radps) {
        return fail(DivergenceReason::kBiasGyr, bg, c.max_bias_gyr_radps);
    }
    if (s.low_point_scans >= c.max_low_point_scans) {
        return fail(DivergenceReason::kLowPoints, s.low_point_scans, c.max_low_point_scans);
    }
    if (s.innovation_nis > c.max_innovation_nis) {
        return fail(DivergenceReason::kInnovation, s.innovation_nis, c.max_innovation_nis);
    }
    return v;
}

HealthLevel level_of(std::uint32_t bits) noexcept {
    const std::uint32_t error_mask = kHealthReset | (~0U << kHealthDivergenceShift);
    if ((bits & error_mask) != 0U) return HealthLevel::kError;
    const std::uint32_t warn_mask = kHealthNotInitialized | kHealthCorrectionGap | kHealthRejected |
                                    kHealthNotConverged | kHealthSwitchRefused;
    if ((bits & warn_mask) != 0U) return HealthLevel::kWarn;
    return HealthLevel::kOk;
}

double sigma_deg_of(const Eigen::Matrix2d& p) noexcept {
    // Largest eigenvalue of a symmetric 2x2 in closed form.
    const double a = p(0, 0);
    const double d = p(1, 1);
    const double b = 0.5 * (p(0, 1) + p(1, 0));
    const double mean = 0.5 * (a + d);
    const double half = std::sqrt(0.25 * (a - d) * (a - d) + b * b);
    return std::sqrt(std::max(0.0, mean + half)) * 180.0 / M_PI;
}

}  // namespace plumb::core
