#include "plumb/service/record_builder.hpp"

#include "plumb/io/steady_clock.hpp"

namespace plumb::service {

void RecordBuilder::on_imu(const core::ImuSample& imu, core::ImuStatus status) noexcept {
    if (status == core::ImuStatus::kAccepted || status == core::ImuStatus::kUsedForInit) {
        last_imu_ = imu;
    }
}

const OutputRecord& RecordBuilder::result(const AnyEstimator& est,
                                          const ScanOutcome& outcome) noexcept {
    const core::UpdateResult& r = outcome.result;
    OutputRecord& o = out_;
    fill_state(est);
    o.heartbeat = false;
    o.has_cloud = false;
    o.result = r;
    o.stamp_s = r.stamp_s;
    // The core's correction accounting (T_k for a correction, the current gap otherwise), the
    // number replay writes into scans.csv.
    o.correction_gap_s = r.gap_s;
    o.core_ms = outcome.core_ms();
    o.pre_ms = outcome.facts.pre_ms;
    o.points_raw = outcome.facts.points_raw;
    o.scan_arrival_ns = outcome.facts.arrival_ns;
    o.scan_decoded_ns = outcome.facts.decoded_ns;
    o.scan_queued_ns = outcome.facts.queued_ns;
    o.scan_popped_ns = outcome.facts.popped_ns;
    o.done_ns = io::steady_now_ns();
    o.scan_index = outcome.scan_index;
    o.health = est.health();
    return o;
}

const OutputRecord& RecordBuilder::heartbeat(const AnyEstimator& est,
                                             const HeartbeatOutcome& beat) noexcept {
    OutputRecord& o = out_;
    fill_state(est);
    o.heartbeat = true;
    o.has_cloud = false;
    o.result = core::UpdateResult{};
    o.result.stamp_s = beat.stamp_s;
    o.stamp_s = beat.stamp_s;
    o.health = beat.health;
    o.correction_gap_s = beat.health.current_gap_s;
    o.core_ms = 0.0;
    o.pre_ms = 0.0;
    o.points_raw = 0;
    o.scan_arrival_ns = o.scan_decoded_ns = o.scan_queued_ns = o.scan_popped_ns = 0;
    o.done_ns = io::steady_now_ns();
    o.scan_index = beat.scans_processed;
    return o;
}

void RecordBuilder::fill_state(const AnyEstimator& est) noexcept {
    OutputRecord& o = out_;
    const core::NavState& x = est.state();
    o.layout = est.layout();
    o.dim = est.dim();
    o.trigger_ns = trigger_ns_;
    o.trigger_arrival_ns = trigger_arrival_ns_;
    o.pos_world_m = x.pos_world_m;
    o.q_world_imu = Eigen::Quaterniond(x.R_world_imu).normalized();
    o.vel_world_mps = x.vel_world_mps;
    o.vel_imu_mps = x.R_world_imu.transpose() * x.vel_world_mps;
    // lidar_only has no gyro: its angular velocity is a state.
    o.gyr_imu_radps = est.uses_imu() ? Eigen::Vector3d(last_imu_.gyr_radps - x.bias_gyr_radps)
                                     : x.angvel_imu_radps;
    o.bias_gyr_radps = x.bias_gyr_radps;
    o.bias_acc_mps2 = x.bias_acc_mps2;
    o.gravity_world_mps2 = x.gravity_world_mps2;
    // Error-state order (docs/design.md): p 0-2, theta 3-5, v 12-14, b_g 15-17.
    const Eigen::Matrix<double, 23, 23> P = est.covariance_full();
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j < 6; ++j) o.pose_cov[static_cast<std::size_t>(6 * i + j)] = P(i, j);
    }
    const Eigen::Matrix3d Rt = x.R_world_imu.transpose();
    const Eigen::Matrix3d P_vv = Rt * P.block<3, 3>(12, 12) * Rt.transpose();
    const Eigen::Matrix3d P_ww =
        est.uses_imu()
            ? Eigen::Matrix3d(P.block<3, 3>(15, 15) + gyr_cov_ * Eigen::Matrix3d::Identity())
            : est.angular_velocity_covariance();
    o.twist_cov.fill(0.0);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            o.twist_cov[static_cast<std::size_t>(6 * i + j)] = P_vv(i, j);
            o.twist_cov[static_cast<std::size_t>(6 * (i + 3) + j + 3)] = P_ww(i, j);
        }
    }
}

}  // namespace plumb::service
