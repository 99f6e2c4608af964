// Rows and cross checks of the config's `health` section (the struct is core::HealthConfig in
// plumb/core/health_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp.
#include "config_schema.hpp"

namespace plumb::io::config_detail {

void append_health_rows(std::vector<KeySpec>* rows) {
    const std::initializer_list<KeySpec> health = {
        {"health.switch.trigger", Kind::kChoice, kAnyValue, PLUMB_FIELD(health.switch_trigger),
         Role::kCanonical, "matched 23D->21D switch: when g is fixed and P conditioned",
         "never|at_time_s|first_correction_gap_s|gravity_converged"},
        {"health.switch.at_time_s", Kind::kDouble, kNonNegative,
         PLUMB_FIELD(health.switch_at_time_s), Role::kCanonical,
         "s after the first IMU sample; before the first frame starting at or after it"},
        {"health.switch.gap_s", Kind::kDouble, kPositive, PLUMB_FIELD(health.switch_gap_s),
         Role::kCanonical, "s; first correction gap longer than this"},
        {"health.switch.gravity_sigma_deg", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.switch_gravity_sigma_deg), Role::kCanonical,
         "deg; gravity_converged: direction sigma below this ..."},
        {"health.switch.gravity_duration_s", Kind::kDouble, kNonNegative,
         PLUMB_FIELD(health.switch_gravity_duration_s), Role::kCanonical,
         "s; ... continuously for this long"},
        {"health.switch.conditioning", Kind::kChoice, kAnyValue,
         PLUMB_FIELD(health.switch_conditioning), Role::kCanonical,
         "conditioned: P_xx - P_xg P_gg^-1 P_gx; marginal: P_xx (labelled control)",
         "conditioned|marginal"},
        {"health.warn_gap_s", Kind::kDouble, kPositive, PLUMB_FIELD(health.warn_gap_s),
         Role::kCanonical, "s; level WARN when no correction for longer"},
        {"health.divergence.max_speed_mps", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.max_speed_mps), Role::kCanonical, "m/s; |v| above: divergence"},
        {"health.divergence.max_bias_acc_mps2", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.max_bias_acc_mps2), Role::kCanonical, "m/s^2; |b_a| above: divergence"},
        {"health.divergence.max_bias_gyr_radps", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.max_bias_gyr_radps), Role::kCanonical,
         "rad/s; |b_g| above: divergence"},
        {"health.divergence.min_effective_points", Kind::kInt, closed(0, 1e6),
         PLUMB_FIELD(health.min_effective_points), Role::kCanonical,
         "a scan with fewer effective points counts as lost"},
        {"health.divergence.max_low_point_scans", Kind::kInt, closed(1, 1e6),
         PLUMB_FIELD(health.max_low_point_scans), Role::kCanonical,
         "lost scans in a row that make a divergence"},
        {"health.divergence.max_innovation_nis", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.max_innovation_nis), Role::kCanonical,
         "dx^T P_prior^-1 dx of one correction above: divergence"},
        {"health.divergence.max_correction_gap_s", Kind::kDouble, kPositive,
         PLUMB_FIELD(health.max_correction_gap_s), Role::kCanonical,
         "s; no correction for longer (LiDAR absent): divergence"},
        {"health.reset.enabled", Kind::kBool, kAnyValue, PLUMB_FIELD(health.reset_enabled),
         Role::kCanonical, "false: report divergences, never reset"},
        {"health.reset.clear_map", Kind::kBool, kAnyValue, PLUMB_FIELD(health.reset_clear_map),
         Role::kCanonical, "rebuild the map from the last healthy pose on a reset"},
    };
    rows->insert(rows->end(), health.begin(), health.end());
}

bool check_health(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    const core::HealthConfig& h = c.health;
    // A switch waiting for a gap the reset would end first never happens.
    if (h.switch_trigger == "first_correction_gap_s" && h.reset_enabled &&
        h.switch_gap_s >= h.max_correction_gap_s) {
        return cc.fail({"health.switch.gap_s", "health.divergence.max_correction_gap_s"},
                       "must be below health.divergence.max_correction_gap_s (" +
                           std::to_string(h.max_correction_gap_s) +
                           " s): the reset would end the gap before the switch",
                       err);
    }
    if (h.warn_gap_s >= h.max_correction_gap_s) {
        return cc.fail({"health.warn_gap_s", "health.divergence.max_correction_gap_s"},
                       "must be below health.divergence.max_correction_gap_s", err);
    }
    return true;
}

}  // namespace plumb::io::config_detail
