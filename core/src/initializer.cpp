#include "plumb/core/initializer.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "plumb/core/so3.hpp"

namespace plumb::core {

NavState initial_state(const InitReport& report, const EstimatorConfig& config,
                       InitPerturbation* perturbation) noexcept {
    const double g_norm = config.init.gravity_magnitude_mps2;
    const Eigen::Vector3d up_imu = report.mean_acc_mps2.normalized();
    NavState x0;
    if (config.init.gravity_aligned_world) {
        // Roll and pitch from the specific force at rest, yaw zero: R^T (0,0,|g|) = f.
        const double roll = std::atan2(up_imu.y(), up_imu.z());
        const double pitch = std::atan2(-up_imu.x(), std::hypot(up_imu.y(), up_imu.z()));
        x0.R_world_imu = (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                             .toRotationMatrix();
        x0.gravity_world_mps2 = Eigen::Vector3d(0.0, 0.0, -g_norm);
    } else {
        x0.R_world_imu.setIdentity();
        x0.gravity_world_mps2 = -up_imu * g_norm;
    }
    x0.bias_gyr_radps = report.mean_gyr_radps;
    x0.bias_acc_mps2 = config.bias_acc0_mps2;
    x0.R_imu_lidar = config.R_imu_lidar;
    x0.t_imu_lidar_m = config.t_imu_lidar_m;
    // A zero angle leaves g and b_a as they are.
    *perturbation = perturb_initial_gravity(config.init, x0.R_world_imu, x0.gravity_world_mps2,
                                            x0.bias_acc_mps2);
    x0.gravity_world_mps2 = perturbation->gravity1_world_mps2;
    x0.bias_acc_mps2 = perturbation->bias_acc1_mps2;
    return x0;
}

InitPerturbation perturb_initial_gravity(const InitConfig& config,
                                         const Eigen::Matrix3d& R_world_imu0,
                                         const Eigen::Vector3d& gravity0_world_mps2,
                                         const Eigen::Vector3d& bias_acc0_mps2) noexcept {
    InitPerturbation p;
    p.gravity_error_deg = config.gravity_error_deg;
    p.coupled_bias_acc = config.coupled_bias_acc;
    p.gravity0_world_mps2 = gravity0_world_mps2;
    p.gravity1_world_mps2 = gravity0_world_mps2;
    p.bias_acc0_mps2 = bias_acc0_mps2;
    p.bias_acc1_mps2 = bias_acc0_mps2;
    const Eigen::Vector3d g0_unit = gravity0_world_mps2.normalized();
    Eigen::Vector3d axis =
        config.gravity_error_axis - config.gravity_error_axis.dot(g0_unit) * g0_unit;
    if (!(axis.norm() > 1e-9 * config.gravity_error_axis.norm()) || !axis.allFinite()) {
        axis = s2_basis(gravity0_world_mps2).col(0);
        p.axis_replaced = true;
    }
    p.axis_world = axis.normalized();
    if (config.gravity_error_deg == 0.0) return p;
    const double angle_rad = config.gravity_error_deg * M_PI / 180.0;
    p.applied = true;
    p.gravity1_world_mps2 = so3_exp(p.axis_world * angle_rad) * gravity0_world_mps2;
    p.angle_deg = std::atan2(gravity0_world_mps2.cross(p.gravity1_world_mps2).norm(),
                             gravity0_world_mps2.dot(p.gravity1_world_mps2)) *
                  180.0 / M_PI;
    if (config.coupled_bias_acc) {
        // v_dot = R (a - b_a) + g is unchanged at R0: the tilt moves into the bias.
        p.bias_acc1_mps2 = bias_acc0_mps2 +
                           R_world_imu0.transpose() * (p.gravity1_world_mps2 - gravity0_world_mps2);
    }
    return p;
}

void Initializer::restart() noexcept {
    report_ = InitReport{};
    have_first_ = false;
    reset_window();
}

void Initializer::reset_window() noexcept {
    n_ = 0;
    acc_mean_.setZero();
    acc_m2_.setZero();
    gyr_mean_.setZero();
    gyr_m2_.setZero();
}

const InitReport& Initializer::add(const ImuSample& s) noexcept {
    if (report_.state != InitState::kCollecting) return report_;
    if (!s.acc_mps2.allFinite() || !s.gyr_radps.allFinite() || !std::isfinite(s.stamp_s)) {
        return report_;
    }
    if (!have_first_) {
        have_first_ = true;
        first_stamp_s_ = s.stamp_s;
    }
    if (n_ == 0) window_start_s_ = s.stamp_s;
    // Welford running mean and variance.
    ++n_;
    const Eigen::Vector3d da = s.acc_mps2 - acc_mean_;
    acc_mean_ += da / n_;
    acc_m2_ += da.cwiseProduct(s.acc_mps2 - acc_mean_);
    const Eigen::Vector3d dg = s.gyr_radps - gyr_mean_;
    gyr_mean_ += dg / n_;
    gyr_m2_ += dg.cwiseProduct(s.gyr_radps - gyr_mean_);
    report_.samples = n_;
    report_.stamp_s = s.stamp_s;
    if (s.stamp_s - window_start_s_ < config_.window_s || n_ < 10) return report_;

    const double mean_norm = acc_mean_.norm();
    report_.g_units = std::abs(mean_norm - 1.0) < config_.acc_scale_detect_tolerance;
    double scale = report_.g_units ? config_.gravity_magnitude_mps2 : 1.0;
    if (config_.rescale_acc && mean_norm > 0.0) {
        scale = config_.gravity_magnitude_mps2 / mean_norm;
    }
    report_.acc_scale = scale;
    report_.mean_acc_mps2 = acc_mean_ * scale;
    report_.mean_gyr_radps = gyr_mean_;
    // Root of the summed per-axis variances (the norm of the std vector).
    report_.acc_std_mps2 = std::sqrt((acc_m2_ / (n_ - 1)).sum()) * scale;
    report_.gyr_std_radps = std::sqrt((gyr_m2_ / (n_ - 1)).sum());
    report_.moving = report_.acc_std_mps2 > config_.max_acc_std_mps2 ||
                     report_.gyr_std_radps > config_.max_gyr_std_radps;
    if (!report_.moving) {
        report_.state = InitState::kReady;
    } else if (config_.give_up_s > 0.0 && s.stamp_s - first_stamp_s_ >= config_.give_up_s) {
        report_.state = InitState::kReadyGaveUp;
    } else {
        ++report_.moving_windows;
        reset_window();
    }
    return report_;
}

}  // namespace plumb::core
