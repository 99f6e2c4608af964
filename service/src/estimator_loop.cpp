#include "plumb/service/estimator_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace plumb::service {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
        .count();
}

template <class E>
void bump(std::array<std::atomic<std::uint64_t>, 5>& a, E e) {
    const auto i = static_cast<std::size_t>(e);
    if (i < a.size()) a[i].fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

EstimatorLoop::EstimatorLoop(const io::PlumbConfig& config, PipelineCounters* counters,
                             ResultHandler* handler)
    : estimator_(config.estimator, config.health),
      counters_(counters),
      handler_(handler),
      imu_gyr_cov_(config.estimator.noise.gyr_cov),
      last_correction_s_(std::nan("")),
      last_imu_stamp_s_(-std::numeric_limits<double>::infinity()),
      last_output_stamp_s_(std::nan("")) {}

void EstimatorLoop::on_imu(const core::ImuSample& imu) noexcept {
    const core::ImuStatus s = estimator_.add_imu(imu);
    bump(counters_->imu_status, s);
    counters_->imu_processed.fetch_add(1, std::memory_order_relaxed);
    if (s == core::ImuStatus::kAccepted || s == core::ImuStatus::kUsedForInit) {
        last_imu_ = imu;
        last_imu_stamp_s_ = imu.stamp_s;
    }
    poll_all(false);
}

void EstimatorLoop::on_scan(const core::Scan& scan, const ScanFacts& facts) noexcept {
    const core::ScanQueueStatus q = estimator_.add_scan(scan);
    const auto qi = static_cast<std::size_t>(q);
    if (qi < counters_->scan_queue_status.size()) {
        counters_->scan_queue_status[qi].fetch_add(1, std::memory_order_relaxed);
    }
    // Same bookkeeping as replay: a dropped oldest scan takes its facts with it.
    if (q == core::ScanQueueStatus::kDroppedOldest && queued_count_ > 0) {
        queued_head_ = (queued_head_ + 1) % queued_.size();
        --queued_count_;
    }
    if ((q == core::ScanQueueStatus::kQueued || q == core::ScanQueueStatus::kDroppedOldest) &&
        queued_count_ < queued_.size()) {
        queued_[(queued_head_ + queued_count_) % queued_.size()] = facts;
        ++queued_count_;
    }
    poll_all(false);
}

void EstimatorLoop::finish() noexcept { poll_all(true); }

void EstimatorLoop::poll_all(bool flush) noexcept {
    core::UpdateResult r;
    for (;;) {
        const auto t0 = Clock::now();
        const bool got = flush ? estimator_.flush(&r) : estimator_.poll(&r);
        if (!got) break;
        const double core_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        emit(r, core_ms);
    }
}

void EstimatorLoop::emit(const core::UpdateResult& r, double core_ms) noexcept {
    ScanFacts info;
    if (queued_count_ > 0) {
        info = queued_[queued_head_];
        queued_head_ = (queued_head_ + 1) % queued_.size();
        --queued_count_;
    }
    // Correction accounting as in replay: the gap is measured between accepted corrections.
    double gap = 0.0;
    if (r.status == core::ScanStatus::kCorrected || r.status == core::ScanStatus::kMapInitialized) {
        if (std::isfinite(last_correction_s_)) gap = r.stamp_s - last_correction_s_;
        last_correction_s_ = r.stamp_s;
        if (r.status == core::ScanStatus::kCorrected) {
            counters_->corrected.fetch_add(1, std::memory_order_relaxed);
        }
    } else if (std::isfinite(last_correction_s_)) {
        gap = r.stamp_s - last_correction_s_;
    }
    bump(counters_->scan_status, r.status);
    const std::uint64_t index = counters_->scans_processed.fetch_add(1) + 1;
    if (handler_ == nullptr) return;

    OutputRecord& o = out_;
    fill_state(&o);
    o.heartbeat = false;
    o.has_cloud = false;
    o.result = r;
    o.stamp_s = r.stamp_s;
    o.layout = estimator_.layout();
    o.dim = estimator_.dim();
    o.correction_gap_s = gap;
    o.core_ms = core_ms;
    o.pre_ms = info.pre_ms;
    o.points_raw = info.points_raw;
    o.scan_arrival_ns = info.arrival_ns;
    o.scan_queued_ns = info.queued_ns;
    o.scan_popped_ns = info.popped_ns;
    o.trigger_ns = trigger_ns_;
    o.trigger_arrival_ns = trigger_arrival_ns_;
    o.done_ns = now_ns();
    o.scan_index = index;
    o.health = estimator_.health();
    last_output_stamp_s_ = o.stamp_s;
    handler_->on_result(o);
}

void EstimatorLoop::heartbeat(double newest_stamp_s) noexcept {
    if (handler_ == nullptr) return;
    OutputRecord& o = out_;
    fill_state(&o);
    o.heartbeat = true;
    o.has_cloud = false;
    o.result = core::UpdateResult{};
    o.result.stamp_s = newest_stamp_s;
    o.stamp_s = newest_stamp_s;
    o.layout = estimator_.layout();
    o.dim = estimator_.dim();
    o.health = estimator_.health();
    // The monitor measures the gap to the newest IMU sample; without IMU the scans still tell
    // how long the estimator has gone uncorrected.
    const double gap =
        std::isfinite(last_correction_s_) ? newest_stamp_s - last_correction_s_ : 0.0;
    o.correction_gap_s = std::max(gap, o.health.current_gap_s);
    o.health.current_gap_s = o.correction_gap_s;
    if (o.correction_gap_s > estimator_.health_config().warn_gap_s) {
        o.health.bits |= core::kHealthCorrectionGap;
        o.health.level = core::level_of(o.health.bits);
    }
    o.core_ms = 0.0;
    o.pre_ms = 0.0;
    o.points_raw = 0;
    o.scan_arrival_ns = o.scan_queued_ns = o.scan_popped_ns = 0;
    o.trigger_ns = trigger_ns_;
    o.trigger_arrival_ns = trigger_arrival_ns_;
    o.done_ns = now_ns();
    o.scan_index = counters_->scans_processed.load(std::memory_order_relaxed);
    counters_->heartbeats.fetch_add(1, std::memory_order_relaxed);
    last_output_stamp_s_ = newest_stamp_s;
    handler_->on_result(o);
}

void EstimatorLoop::fill_state(OutputRecord* out) const noexcept {
    OutputRecord& o = *out;
    const core::NavState& x = estimator_.state();
    o.pos_world_m = x.pos_world_m;
    o.q_world_imu = Eigen::Quaterniond(x.R_world_imu).normalized();
    o.vel_world_mps = x.vel_world_mps;
    o.vel_imu_mps = x.R_world_imu.transpose() * x.vel_world_mps;
    o.gyr_imu_radps = last_imu_.gyr_radps - x.bias_gyr_radps;
    o.bias_gyr_radps = x.bias_gyr_radps;
    o.bias_acc_mps2 = x.bias_acc_mps2;
    o.gravity_world_mps2 = x.gravity_world_mps2;
    // Error-state order (DESIGN.md §2): p 0-2, theta 3-5, v 12-14, b_g 15-17.
    const Eigen::Matrix<double, 23, 23> P = estimator_.covariance_full();
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j < 6; ++j) o.pose_cov[static_cast<std::size_t>(6 * i + j)] = P(i, j);
    }
    const Eigen::Matrix3d Rt = x.R_world_imu.transpose();
    const Eigen::Matrix3d P_vv = Rt * P.block<3, 3>(12, 12) * Rt.transpose();
    const Eigen::Matrix3d P_ww = P.block<3, 3>(15, 15) + imu_gyr_cov_ * Eigen::Matrix3d::Identity();
    o.twist_cov.fill(0.0);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            o.twist_cov[static_cast<std::size_t>(6 * i + j)] = P_vv(i, j);
            o.twist_cov[static_cast<std::size_t>(6 * (i + 3) + j + 3)] = P_ww(i, j);
        }
    }
}

}  // namespace plumb::service
