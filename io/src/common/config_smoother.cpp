// Rows and cross checks of `estimator.kind` and the `smoother` section (the struct is
// smoother::SmootherConfig in plumb/smoother/smoother_config.hpp, header-only, so plumb_io
// holds it without linking the smoother). The walker, types and messages live in config.cpp.
#include <string>

#include "config_schema.hpp"

namespace plumb::io::config_detail {

void append_smoother_rows(std::vector<KeySpec>* rows) {
    const std::initializer_list<KeySpec> smoother = {
        {"estimator.kind", Kind::kChoice, kAnyValue, PLUMB_FIELD(estimator_kind), Role::kCanonical,
         "iekf: the filter (docs/design.md section 5); smoother: the keyframe fixed-lag "
         "smoother (section 5.9), LIO-SAM's structure",
         "iekf|smoother"},
        {"smoother.window_keyframes", Kind::kInt, closed(2, 1000),
         PLUMB_FIELD(smoother.window_keyframes), Role::kCanonical,
         "keyframes in the fixed-lag window; the oldest is marginalised into a prior"},
        {"smoother.keyframe_dist_m", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.keyframe_dist_m), Role::kCanonical,
         "m; a scan that moved farther since the last keyframe is one (LIO-SAM: 1)"},
        {"smoother.keyframe_angle_rad", Kind::kDouble, left_open(0, 3.2),
         PLUMB_FIELD(smoother.keyframe_angle_rad), Role::kCanonical,
         "rad; ... or turned more (LIO-SAM: 0.2)"},
        {"smoother.keyframe_max_interval_s", Kind::kDouble, left_open(0, 60),
         PLUMB_FIELD(smoother.keyframe_max_interval_s), Role::kCanonical,
         "s; a keyframe at least this often, so the preintegration interval stays bounded"},
        {"smoother.max_iterations", Kind::kInt, closed(1, 1000),
         PLUMB_FIELD(smoother.max_iterations), Role::kCanonical,
         "Ceres iterations per keyframe solve"},
        {"smoother.max_solve_time_s", Kind::kDouble, left_open(0, 10),
         PLUMB_FIELD(smoother.max_solve_time_s), Role::kCanonical,
         "s; Ceres wall-clock limit per keyframe solve (binding, it makes replays differ run to "
         "run)"},
        {"smoother.registration_iterations", Kind::kInt, closed(1, 100),
         PLUMB_FIELD(smoother.registration_iterations), Role::kCanonical,
         "Gauss-Newton steps of each scan's registration to the map"},
        {"smoother.lidar_info_scale", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.lidar_info_scale), Role::kCanonical,
         "the LiDAR factor's information: the registration's H^T R^-1 H times this"},
        {"smoother.lidar_info_max", Kind::kDouble, kPositive, PLUMB_FIELD(smoother.lidar_info_max),
         Role::kCanonical, "cap of that information's eigenvalues"},
        {"smoother.anchor.vel_sigma_mps", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.anchor_vel_sigma_mps), Role::kCanonical,
         "m/s; prior of the first keyframe's velocity (and after a reset)"},
        {"smoother.anchor.bias_acc_sigma_mps2", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.anchor_bias_acc_sigma_mps2), Role::kCanonical,
         "m/s^2; prior of the first keyframe's b_a"},
        {"smoother.anchor.bias_gyr_sigma_radps", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.anchor_bias_gyr_sigma_radps), Role::kCanonical,
         "rad/s; prior of the first keyframe's b_g"},
        {"smoother.divergence.max_speed_mps", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.max_speed_mps), Role::kCanonical,
         "m/s; LIO-SAM's rule: |v| above resets the window"},
        {"smoother.divergence.max_bias_norm", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.max_bias_norm), Role::kCanonical,
         "LIO-SAM's rule: |b_g| (rad/s) or |b_a| (m/s^2) above resets the window"},
        {"smoother.divergence.max_imu_gap_s", Kind::kDouble, kPositive,
         PLUMB_FIELD(smoother.max_imu_gap_s), Role::kCanonical,
         "s; a longer IMU gap before a scan resets the window"},
    };
    rows->insert(rows->end(), smoother.begin(), smoother.end());
}

bool check_smoother(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    if (!c.uses_smoother()) return true;
    const core::EstimatorConfig& est = c.estimator;
    if (!core::layout_uses_imu(est.layout)) {
        return cc.fail({"estimator.kind", "estimator.layout"},
                       "the smoother needs an IMU layout (online, fix_g, fix_ba, fix_g_ba); got "
                       "layout lidar_only",
                       err);
    }
    if (est.proxy.enabled) {
        return cc.fail({"estimator.kind", "estimator.proxy.enabled"},
                       "the proxy mode (correction nulling) is the filter's; the smoother has none",
                       err);
    }
    if (est.update.estimate_extrinsic) {
        return cc.fail({"estimator.kind", "mapping.extrinsic_est_en"},
                       "the smoother keeps the LiDAR-IMU extrinsic fixed; set "
                       "mapping.extrinsic_est_en: false",
                       err);
    }
    if (c.health.switch_trigger != "never") {
        return cc.fail({"estimator.kind", "health.switch.trigger"},
                       "the matched switch is the filter's; with the smoother set "
                       "health.switch.trigger: never (got " +
                           c.health.switch_trigger + ")",
                       err);
    }
    return true;
}

}  // namespace plumb::io::config_detail
