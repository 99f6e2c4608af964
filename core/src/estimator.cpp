#include "plumb/core/estimator.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "plumb/core/conditioning.hpp"
#include "plumb/core/imu_range.hpp"

namespace plumb::core {

namespace {

// `moving`: the initialisation window never came to rest (a dynamic start), so v0 = 0 is a
// guess and the gap to the true velocity must go into v, not into b_a: a wide v prior and a
// narrow b_a prior. A static start keeps the FAST-LIO2-like values.
template <class L>
Cov<L> initial_covariance(const EstimatorConfig& c, bool moving = false) {
    Cov<L> p = Cov<L>::Zero();
    auto set = [&p](int index, int dof, double value) {
        if (index >= 0) p.block(index, index, dof, dof).diagonal().setConstant(value);
    };
    set(L::kPos, 3, c.init_pos_cov);
    set(L::kRot, 3, c.init_rot_cov);
    set(L::kExtRot, 3, c.init_ext_rot_cov);
    set(L::kExtPos, 3, c.init_ext_pos_cov);
    set(L::kVel, 3, moving ? c.init_moving_vel_cov : c.init_vel_cov);
    set(L::kBiasGyr, 3, c.init_bias_gyr_cov);
    set(L::kBiasAcc, 3, moving ? c.init_moving_bias_acc_cov : c.init_bias_acc_cov);
    set(L::kGravity, 2, c.init_gravity_cov);
    if constexpr (!L::kHasImu) {
        // No IMU says whether the platform moves: v0 = w0 = 0 are guesses with wide priors.
        set(L::kVel, 3, c.motion_prior.init_vel_cov);
        set(L::kAngVel, 3, c.motion_prior.init_angvel_cov);
    }
    return p;
}

// The filter's Q inputs with the study's IMU weighting (issue 6) applied.
ImuNoiseConfig scaled_noise(const EstimatorConfig& c) {
    ImuNoiseConfig n = c.noise;
    n.gyr_cov *= c.imu_noise_scale;
    n.acc_cov *= c.imu_noise_scale;
    n.b_gyr_cov *= c.bias_walk_scale;
    n.b_acc_cov *= c.bias_walk_scale;
    return n;
}

AhrsSource ahrs_source_of(const AhrsConfig& c) {
    AhrsSource source = AhrsSource::kAuto;
    if (!parse_ahrs_source(c.source, &source)) {
        throw std::invalid_argument("estimator.ahrs.source: unknown value '" + c.source + "'");
    }
    return source;
}

// Run-time id of a compile-time layout (the LayoutId order: ext, then ba, then g removed).
template <class L>
constexpr LayoutId layout_id_of() {
    return static_cast<LayoutId>((L::kHasExt ? 0 : 4) + (L::kHasBa ? 0 : 2) + (L::kHasG ? 0 : 1));
}
static_assert(layout_id_of<LayoutOnline>() == LayoutId::kOnline);
static_assert(layout_id_of<LayoutFixGBa>() == LayoutId::kFixGBa);
static_assert(layout_id_of<LayoutFixGNoExt>() == LayoutId::kFixGNoExt);
static_assert(layout_id_of<LayoutFixBaNoExt>() == LayoutId::kFixBaNoExt);

// A point the deskew can use: finite coordinates and time.
bool point_finite(const LidarPoint& pt) {
    return std::isfinite(pt.x_m) && std::isfinite(pt.y_m) && std::isfinite(pt.z_m) &&
           std::isfinite(pt.time_s);
}

// Wraps an angle into [0, 2 pi).
double wrap_two_pi(double a) {
    constexpr double kTwoPi = 2.0 * M_PI;
    a = std::fmod(a, kTwoPi);
    return a < 0.0 ? a + kTwoPi : a;
}

double scan_end(const Scan& scan, double scan_period_s) {
    return scan.has_point_time || scan.duration_s > 0.0 ? scan.end_stamp_s()
                                                        : scan.start_stamp_s + scan_period_s;
}

}  // namespace

const char* to_string(ImuStatus status) noexcept {
    switch (status) {
        case ImuStatus::kAccepted:
            return "imu_accepted";
        case ImuStatus::kUsedForInit:
            return "imu_used_for_init";
        case ImuStatus::kRejectedNonFinite:
            return "imu_nonfinite";
        case ImuStatus::kRejectedTimeNotIncreasing:
            return "imu_time_not_increasing_core";
        case ImuStatus::kRejectedBufferFull:
            return "imu_buffer_full";
        case ImuStatus::kRejectedNotUsed:
            return "imu_not_used_lidar_only";
        case ImuStatus::kRejectedOutOfRange:
            return "imu_out_of_range";
    }
    return "imu_unknown_status";
}

const char* to_string(ScanQueueStatus status) noexcept {
    switch (status) {
        case ScanQueueStatus::kQueued:
            return "scan_queued";
        case ScanQueueStatus::kRejectedNotInitialized:
            return "scan_before_init";
        case ScanQueueStatus::kRejectedEmpty:
            return "scan_empty_after_preprocess";
        case ScanQueueStatus::kRejectedNoPointTime:
            return "scan_no_point_time";
        case ScanQueueStatus::kRejectedTimeBackwards:
            return "scan_time_backwards";
        case ScanQueueStatus::kDroppedOldest:
            return "scan_dropped_late";
    }
    return "scan_unknown_status";
}

const char* to_string(ScanStatus status) noexcept {
    switch (status) {
        case ScanStatus::kCorrected:
            return "corrected";
        case ScanStatus::kMapInitialized:
            return "map_initialized";
        case ScanStatus::kRejectedTooFewPoints:
            return "rejected_too_few_points";
        case ScanStatus::kRejectedNonFinite:
            return "rejected_nonfinite";
        case ScanStatus::kRejectedNoPoints:
            return "rejected_no_points";
    }
    return "unknown";
}

Estimator::Estimator(const EstimatorConfig& config, const HealthConfig& health)
    : config_(config),
      noise_(scaled_noise(config)),
      layout_(config.layout),
      uses_imu_(layout_uses_imu(config.layout)),
      map_(config.map),
      matcher_(config.update, config.max_scan_points),
      initializer_(config.init),
      ahrs_(config.ahrs, ahrs_source_of(config.ahrs), config.init.gravity_magnitude_mps2),
      imu_ring_(std::max<std::size_t>(config.imu_buffer_capacity, 16)),
      health_config_(health) {
    if (!parse_switch_trigger(health.switch_trigger, &trigger_)) {
        throw std::invalid_argument("health.switch.trigger: unknown value '" +
                                    health.switch_trigger + "'");
    }
    if (!parse_conditioning(health.switch_conditioning, &conditioning_)) {
        throw std::invalid_argument("health.switch.conditioning: unknown value '" +
                                    health.switch_conditioning + "'");
    }
    switch (layout_) {
        case LayoutId::kOnline:
            filter_.emplace<Iekf<LayoutOnline>>();
            break;
        case LayoutId::kFixG:
            filter_.emplace<Iekf<LayoutFixG>>();
            break;
        case LayoutId::kFixBa:
            filter_.emplace<Iekf<LayoutFixBa>>();
            break;
        case LayoutId::kFixGBa:
            filter_.emplace<Iekf<LayoutFixGBa>>();
            break;
        case LayoutId::kOnlineNoExt:
            filter_.emplace<Iekf<LayoutOnlineNoExt>>();
            break;
        case LayoutId::kFixGNoExt:
            filter_.emplace<Iekf<LayoutFixGNoExt>>();
            break;
        case LayoutId::kFixBaNoExt:
            filter_.emplace<Iekf<LayoutFixBaNoExt>>();
            break;
        case LayoutId::kFixGBaNoExt:
            filter_.emplace<Iekf<LayoutFixGBaNoExt>>();
            break;
        case LayoutId::kLidarOnly:
            filter_.emplace<Iekf<LayoutLidarOnly>>();
            break;
    }
    for (auto& scan : pending_) scan.points.reserve(config.max_scan_points);
    poses_.reserve(imu_ring_.size() + 4);
    points_lidar_.reserve(config.max_scan_points);
    points_world_.reserve(config.max_scan_points);
}

const NavState& Estimator::state() const noexcept {
    return std::visit([](const auto& f) -> const NavState& { return f.state(); }, filter_);
}

Eigen::Matrix<double, 23, 23> Estimator::covariance_full() const noexcept {
    Eigen::Matrix<double, 23, 23> full = Eigen::Matrix<double, 23, 23>::Zero();
    std::visit(
        [&full](const auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            const auto& p = f.covariance();
            // Full-order offsets of each block (DESIGN.md §2 error-state order).
            // lidar_only's angular velocity has none (-1).
            constexpr std::array<int, kNumBlocks> kFull = {0, 3, 6, 9, 12, 15, 18, 21, -1};
            for (int a = 0; a < kNumBlocks; ++a) {
                const Slice sa = L::kSlices[a];
                if (sa.index < 0 || kFull[a] < 0) continue;
                for (int b = 0; b < kNumBlocks; ++b) {
                    const Slice sb = L::kSlices[b];
                    if (sb.index < 0 || kFull[b] < 0) continue;
                    full.block(kFull[a], kFull[b], sa.dof, sb.dof) =
                        p.block(sa.index, sb.index, sa.dof, sb.dof);
                }
            }
        },
        filter_);
    return full;
}

Eigen::Matrix3d Estimator::angular_velocity_covariance() const noexcept {
    return std::visit(
        [](const auto& f) -> Eigen::Matrix3d {
            using L = typename std::decay_t<decltype(f)>::Layout;
            if constexpr (L::kAngVel >= 0) {
                return f.covariance().template block<3, 3>(L::kAngVel, L::kAngVel);
            } else {
                return Eigen::Matrix3d::Zero();
            }
        },
        filter_);
}

ImuSample Estimator::scaled(const ImuSample& s) const noexcept {
    ImuSample out = s;
    out.acc_mps2 *= acc_scale_;
    return out;
}

ImuStatus Estimator::add_imu(const ImuSample& sample) noexcept {
    if (!std::isfinite(sample.stamp_s) || !sample.acc_mps2.allFinite() ||
        !sample.gyr_radps.allFinite()) {
        return ImuStatus::kRejectedNonFinite;
    }
    if (!uses_imu_) return ImuStatus::kRejectedNotUsed;
    // Before the initialiser has detected g units the scale is 1: a g-unit stream is then
    // checked in g, which is looser, never tighter.
    if (!imu_within_range(sample, acc_scale_, config_)) return ImuStatus::kRejectedOutOfRange;
    if (have_last_imu_ && !(sample.stamp_s > last_imu_.stamp_s)) {
        return ImuStatus::kRejectedTimeNotIncreasing;
    }
    if (!have_stream_start_) {
        have_stream_start_ = true;
        stream_start_s_ = sample.stamp_s;
    }
    if (!initialized_) {
        have_last_imu_ = true;
        last_imu_ = sample;
        const InitReport& report = initializer_.add(sample);
        if (report.state != InitState::kCollecting) initialize(report);
        return ImuStatus::kUsedForInit;
    }
    if (imu_count_ == imu_ring_.size()) {
        // Nothing to deskew waits for these samples (a LiDAR absence): propagate the older half
        // now instead of losing IMU. With a scan pending the samples are its deskew record.
        if (pending_count_ > 0) return ImuStatus::kRejectedBufferFull;
        advance_imu(imu_ring_.size() / 2);
    }
    imu_ring_[(imu_head_ + imu_count_) % imu_ring_.size()] = scaled(sample);
    ++imu_count_;
    have_last_imu_ = true;
    last_imu_ = sample;
    return ImuStatus::kAccepted;
}

void Estimator::initialize(const InitReport& report) noexcept {
    acc_scale_ = report.acc_scale;
    // The study's initial gravity error (and coupled b_a) is in x0 already, for every layout.
    InitPerturbation perturbation;
    const NavState x0 = initial_state(report, config_, &perturbation);
    initializer_.record_perturbation(perturbation);
    initial_state_ = x0;
    std::visit(
        [&](auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            f.mutable_state() = x0;
            f.mutable_covariance() =
                initial_covariance<L>(config_, report.state == InitState::kReadyGaveUp);
        },
        filter_);
    state_stamp_s_ = report.stamp_s;
    prop_imu_ = scaled(last_imu_);
    // The AHRS starts from the same window but never from the (possibly perturbed) state.
    ahrs_.reset(report.mean_acc_mps2, report.mean_gyr_radps, prop_imu_);
    initialized_ = true;
}

void Estimator::initialize_without_imu(double stamp_s) noexcept {
    // The world is the body frame at the first scan's end; gravity is neither estimated nor
    // used (its value stays the default, for the outputs only).
    NavState x0;
    x0.gravity_world_mps2 = Eigen::Vector3d(0.0, 0.0, -config_.init.gravity_magnitude_mps2);
    x0.R_imu_lidar = config_.R_imu_lidar;
    x0.t_imu_lidar_m = config_.t_imu_lidar_m;
    initial_state_ = x0;
    std::visit(
        [&](auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            f.mutable_state() = x0;
            f.mutable_covariance() = initial_covariance<L>(config_);
        },
        filter_);
    state_stamp_s_ = stamp_s;
    have_stream_start_ = true;
    stream_start_s_ = stamp_s;
    scan_init_report_ = InitReport{};
    scan_init_report_.state = InitState::kReady;
    scan_init_report_.stamp_s = stamp_s;
    initialized_ = true;
}

ScanQueueStatus Estimator::add_scan(const Scan& scan) noexcept {
    if (!uses_imu_ && !initialized_ && !scan.points.empty() &&
        std::isfinite(scan_end(scan, config_.scan_period_s)) &&
        (scan.has_point_time || config_.deskew_yaw_fallback)) {
        // At the first scan's end: that scan builds the map there, with no motion known yet. Its
        // start would let the prior spread an unknown displacement over the first sweep, which
        // the map (anchored at the end) does not have.
        initialize_without_imu(scan_end(scan, config_.scan_period_s));
    }
    if (!initialized_) return ScanQueueStatus::kRejectedNotInitialized;
    if (scan.points.empty()) return ScanQueueStatus::kRejectedEmpty;
    if (!scan.has_point_time && !config_.deskew_yaw_fallback) {
        return ScanQueueStatus::kRejectedNoPointTime;
    }
    const double end = scan_end(scan, config_.scan_period_s);
    // lidar_only starts its state at the first scan's end: that scan is not behind it.
    const bool behind_state = uses_imu_ ? end <= state_stamp_s_ : end < state_stamp_s_;
    if (!std::isfinite(end) || end <= last_scan_end_s_ || behind_state) {
        return ScanQueueStatus::kRejectedTimeBackwards;
    }
    ScanQueueStatus status = ScanQueueStatus::kQueued;
    if (pending_count_ == kMaxPendingScans) {
        pending_head_ = (pending_head_ + 1) % kMaxPendingScans;
        --pending_count_;
        status = ScanQueueStatus::kDroppedOldest;
    }
    Scan& slot = pending_[(pending_head_ + pending_count_) % kMaxPendingScans];
    slot.start_stamp_s = scan.start_stamp_s;
    slot.duration_s = end - scan.start_stamp_s;
    slot.has_point_time = scan.has_point_time;
    const std::size_t n = std::min(scan.points.size(), config_.max_scan_points);
    slot.points.assign(scan.points.begin(), scan.points.begin() + static_cast<std::ptrdiff_t>(n));
    ++pending_count_;
    last_scan_end_s_ = end;
    return status;
}

bool Estimator::poll(UpdateResult* result, PhaseObserver* observer) noexcept {
    if (pending_count_ == 0) return false;
    // Without IMU there is nothing to wait for.
    if (uses_imu_ &&
        (!have_last_imu_ || last_imu_.stamp_s < pending_[pending_head_].end_stamp_s())) {
        return false;
    }
    process_oldest(result, observer);
    return true;
}

bool Estimator::flush(UpdateResult* result, PhaseObserver* observer) noexcept {
    if (pending_count_ == 0) return false;
    process_oldest(result, observer);
    return true;
}

void Estimator::process_oldest(UpdateResult* result, PhaseObserver* observer) noexcept {
    process(pending_[pending_head_], result, observer);
    pending_head_ = (pending_head_ + 1) % kMaxPendingScans;
    --pending_count_;
}

void Estimator::record_pose(double stamp_s, const ImuStep& step) noexcept {
    if (poses_.size() == poses_.capacity()) return;  // bounded by the IMU ring + 4
    const NavState& x = state();
    PoseRecord r;
    r.stamp_s = stamp_s;
    r.R_world_imu = x.R_world_imu;
    r.pos_world_m = x.pos_world_m;
    r.vel_world_mps = x.vel_world_mps;
    r.acc_world_mps2 = x.R_world_imu * (step.acc_mps2 - x.bias_acc_mps2) + x.gravity_world_mps2;
    r.gyr_imu_radps = step.gyr_radps - x.bias_gyr_radps;
    poses_.push_back(r);
}

void Estimator::step_buffered(double stamp_s, std::size_t max_samples, bool record) noexcept {
    const ImuNoiseConfig& noise = noise_;
    for (std::size_t n = 0; n < max_samples && imu_count_ > 0; ++n) {
        const ImuSample& b = imu_ring_[imu_head_];
        if (b.stamp_s > stamp_s) break;
        const double dt = b.stamp_s - state_stamp_s_;
        if (dt > 0.0) {
            ImuStep step;
            step.gyr_radps = 0.5 * (prop_imu_.gyr_radps + b.gyr_radps);
            step.acc_mps2 = 0.5 * (prop_imu_.acc_mps2 + b.acc_mps2);
            step.dt_s = dt;
            if (record) record_pose(state_stamp_s_, step);
            std::visit([&](auto& f) { f.propagate(step, noise); }, filter_);
            state_stamp_s_ = b.stamp_s;
        }
        ahrs_.update(b);
        prop_imu_ = b;
        imu_head_ = (imu_head_ + 1) % imu_ring_.size();
        --imu_count_;
    }
}

void Estimator::skip_imu_until(double stamp_s) noexcept {
    while (imu_count_ > 0 && imu_ring_[imu_head_].stamp_s <= stamp_s) {
        ahrs_.update(imu_ring_[imu_head_]);  // the AHRS does not depend on the filter's state
        prop_imu_ = imu_ring_[imu_head_];
        state_stamp_s_ = std::max(state_stamp_s_, prop_imu_.stamp_s);
        imu_head_ = (imu_head_ + 1) % imu_ring_.size();
        --imu_count_;
    }
}

void Estimator::advance_imu(std::size_t n) noexcept {
    step_buffered(std::numeric_limits<double>::infinity(), n, false);
}

void Estimator::record_cv_pose() noexcept {
    const NavState& x = state();
    PoseRecord r;
    r.stamp_s = state_stamp_s_;
    r.R_world_imu = x.R_world_imu;
    r.pos_world_m = x.pos_world_m;
    r.vel_world_mps = x.vel_world_mps;
    r.acc_world_mps2.setZero();
    r.gyr_imu_radps = x.angvel_imu_radps;
    poses_.push_back(r);
}

void Estimator::propagate_constant_velocity_to(double stamp_s) noexcept {
    // The deskew's records: the constant-velocity motion from the start record is exact, so
    // one record at each end is all deskew needs.
    poses_.clear();
    record_cv_pose();
    const double dt = stamp_s - state_stamp_s_;
    if (dt > 0.0) {
        const MotionPriorConfig& prior = config_.motion_prior;
        std::visit([&](auto& f) { f.propagate_constant_velocity(dt, prior); }, filter_);
        state_stamp_s_ = stamp_s;
        record_cv_pose();
    }
}

void Estimator::propagate_to(double stamp_s, UpdateResult* result) noexcept {
    if (!uses_imu_) {
        propagate_constant_velocity_to(stamp_s);
        return;
    }
    poses_.clear();
    const ImuNoiseConfig& noise = noise_;
    auto step_filter = [&](const ImuStep& step) {
        std::visit([&](auto& f) { f.propagate(step, noise); }, filter_);
    };
    step_buffered(stamp_s, imu_count_, true);
    // The last part of the interval holds the newest sample (FAST-LIO2 does the same).
    const double dt = stamp_s - state_stamp_s_;
    ImuStep hold;
    hold.gyr_radps = prop_imu_.gyr_radps;
    hold.acc_mps2 = prop_imu_.acc_mps2;
    if (dt > 0.0) {
        if (stamp_s > last_imu_.stamp_s) result->flags |= kFlagImuExtrapolated;
        hold.dt_s = dt;
        record_pose(state_stamp_s_, hold);
        step_filter(hold);
        state_stamp_s_ = stamp_s;
    }
    hold.dt_s = 0.0;
    record_pose(state_stamp_s_, hold);
}

void Estimator::deskew(const Scan& scan, UpdateResult* result) noexcept {
    points_lidar_.clear();
    const PoseRecord& end = poses_.back();
    const Eigen::Matrix3d r_end_t = end.R_world_imu.transpose();
    const bool use_yaw = !scan.has_point_time;
    if (use_yaw) result->flags |= kFlagNoDeskew;
    const YawFallbackConfig& yf = config_.yaw_fallback;
    double yaw0 = yf.fixed_start ? yf.start_deg * M_PI / 180.0 : 0.0;
    if (use_yaw && !yf.fixed_start) {
        for (const auto& p : scan.points) {
            if (std::isfinite(p.x_m) && std::isfinite(p.y_m)) {
                yaw0 = std::atan2(p.y_m, p.x_m);
                break;
            }
        }
    }
    // The motion correction of a point depends on that point alone, so it runs in the fixed
    // chunks of core/parallel.hpp (through the lent executor, if any) into the point's own slot
    // of points_world_ (free until insert_into_map); the finite points are then gathered in
    // input order. Same bits for any thread count.
    struct Pass {
        const Estimator* self;
        const Scan* scan;
        Eigen::Matrix3d r_end_t;
        bool use_yaw;
        double yaw0;
        std::size_t count;
        Eigen::Vector3f* out;  // one slot per scan point
    };
    const std::size_t n = std::min(scan.points.size(), points_world_.capacity());
    points_world_.resize(n);
    Pass pass{this, &scan, r_end_t, use_yaw, yaw0, n, points_world_.data()};
    const ChunkExecutor::ChunkFn deskew_chunk = [](void* context, int chunk) noexcept {
        const Pass& ps = *static_cast<const Pass*>(context);
        const Estimator& e = *ps.self;
        const Scan& sc = *ps.scan;
        const std::vector<PoseRecord>& poses = e.poses_;
        const PoseRecord& end = poses.back();
        const Eigen::Matrix3d& r_il = e.state().R_imu_lidar;
        const Eigen::Vector3d& t_il = e.state().t_imu_lidar_m;
        const YawFallbackConfig& yf = e.config_.yaw_fallback;
        const std::size_t count = ps.count;
        const auto c = static_cast<std::size_t>(chunk);
        const std::size_t begin = count * c / kMatchChunks;
        const std::size_t stop = count * (c + 1) / kMatchChunks;
        for (std::size_t i = begin; i < stop; ++i) {
            const LidarPoint& pt = sc.points[i];
            if (!point_finite(pt)) continue;
            double offset_s = pt.time_s;
            if (ps.use_yaw && !yf.deskew) {
                offset_s = sc.duration_s;  // every point at the scan end: no motion correction
            } else if (ps.use_yaw) {
                // Velodyne-style clockwise sweep: time grows as the azimuth decreases.
                const double yaw = std::atan2(pt.y_m, pt.x_m);
                offset_s = wrap_two_pi(yf.clockwise ? ps.yaw0 - yaw : yaw - ps.yaw0) /
                           (2.0 * M_PI) * e.config_.scan_period_s;
            }
            const double t = sc.start_stamp_s + offset_s;
            // Last record at or before t (the first one extrapolates backwards).
            auto it = std::upper_bound(poses.begin(), poses.end(), t,
                                       [](double v, const PoseRecord& r) { return v < r.stamp_s; });
            const PoseRecord& r = it == poses.begin() ? poses.front() : *(it - 1);
            const double dt = t - r.stamp_s;
            const Eigen::Matrix3d r_t = r.R_world_imu * so3_exp(r.gyr_imu_radps * dt);
            const Eigen::Vector3d p_t =
                r.pos_world_m + r.vel_world_mps * dt + 0.5 * dt * dt * r.acc_world_mps2;
            const Eigen::Vector3d p_lidar(pt.x_m, pt.y_m, pt.z_m);
            const Eigen::Vector3d p_world = r_t * (r_il * p_lidar + t_il) + p_t;
            const Eigen::Vector3d p_imu_end = ps.r_end_t * (p_world - end.pos_world_m);
            ps.out[i] = (r_il.transpose() * (p_imu_end - t_il)).cast<float>();
        }
    };
    run_chunks(executor_, kMatchChunks, deskew_chunk, &pass);
    int nonfinite = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!point_finite(scan.points[i])) {
            ++nonfinite;
            continue;
        }
        points_lidar_.push_back(points_world_[i]);
    }
    if (nonfinite > 0) result->flags |= kFlagNonFinitePointsDropped;
    result->points_used = static_cast<int>(points_lidar_.size());
}

void Estimator::insert_into_map() noexcept {
    const NavState& x = state();
    const Eigen::Matrix3d r_wl = x.R_world_imu * x.R_imu_lidar;
    const Eigen::Vector3d t_wl = x.R_world_imu * x.t_imu_lidar_m + x.pos_world_m;
    points_world_.clear();
    for (const auto& p : points_lidar_) {
        points_world_.push_back((r_wl * p.cast<double>() + t_wl).cast<float>());
    }
    map_.insert(points_world_.data(), points_world_.size());
}

void Estimator::process(const Scan& scan, UpdateResult* result, PhaseObserver* observer) noexcept {
    *result = UpdateResult{};
    result->stamp_s = scan.end_stamp_s();
    result->points_in = static_cast<int>(scan.points.size());
    if (scan.points.size() >= config_.max_scan_points) result->flags |= kFlagPointsTruncated;
    before_frame(scan, result);
    {
        PhaseScope scope(observer, Phase::kPropagate);
        propagate_to(scan.end_stamp_s(), result);
    }
    {
        PhaseScope scope(observer, Phase::kDeskew);
        deskew(scan, result);
    }
    if (points_lidar_.empty()) {
        result->status = ScanStatus::kRejectedNoPoints;
        finish_health(result);
        result->map_points = map_.num_points();
        return;
    }
    if (map_.num_points() == 0) {
        {
            PhaseScope scope(observer, Phase::kMapUpdate);
            insert_into_map();
        }
        result->status = ScanStatus::kMapInitialized;
        result->converged = true;
        finish_health(result);
        result->map_points = map_.num_points();
        return;
    }
    UpdateInputs in;
    in.matcher = &matcher_;
    in.map = &map_;
    in.points_lidar = points_lidar_.data();
    in.count = points_lidar_.size();
    in.config = &config_.update;
    in.proxy = &config_.proxy;
    in.observer = observer;
    in.executor = executor_;
    const bool use_direction = config_.direction_factor.enabled && ahrs_.valid();
    if (use_direction) {
        // d at the scan end: the AHRS stepped through the same samples as the filter.
        direction_.down_imu = ahrs_.down_at(result->stamp_s);
        direction_.sigma_rad = config_.direction_factor.sigma_deg * M_PI / 180.0;
        in.direction = &direction_;
    }
    IekfUpdateResult u;
    double nis = 0.0;
    double direction_before_deg = 0.0;
    double direction_after_deg = 0.0;
    std::visit(
        [&](auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            const NavState x_prior = f.state();
            const Cov<L> p_prior = f.covariance();
            u = f.update(in);
            if (u.applied) {
                // Size of the correction in the metric of the prior: the innovation check.
                const Tangent<L> dx = boxminus<L>(f.state(), x_prior);
                nis = dx.dot(p_prior.ldlt().solve(dx));
                if (use_direction) {
                    direction_before_deg = direction_angle_deg(
                        direction_.down_imu, x_prior.R_world_imu, x_prior.gravity_world_mps2);
                    direction_after_deg = direction_angle_deg(
                        direction_.down_imu, f.state().R_world_imu, f.state().gravity_world_mps2);
                }
            }
        },
        filter_);
    if (use_direction && u.applied) {
        result->direction_applied = true;
        result->direction_residual_before_deg = direction_before_deg;
        result->direction_residual_after_deg = direction_after_deg;
    }
    result->iterations = u.iterations;
    result->effective_points = u.effective_points;
    result->converged = u.converged;
    result->innovation_nis = nis;
    if (!u.converged) result->flags |= kFlagNotConverged;
    if (u.nonfinite) {
        result->status = ScanStatus::kRejectedNonFinite;
    } else if (!u.applied) {
        result->status = ScanStatus::kRejectedTooFewPoints;
    } else {
        result->status = ScanStatus::kCorrected;
    }
    // A diverged correction does not go into the map.
    if (finish_health(result) && result->status == ScanStatus::kCorrected) {
        PhaseScope scope(observer, Phase::kMapUpdate);
        insert_into_map();
    }
    result->map_points = map_.num_points();
}

// --- health monitor ----------------------------------------------------------------------

HealthStatus Estimator::health() const noexcept {
    HealthStatus h;
    h.bits = last_bits_;
    if (!initialized_) h.bits |= kHealthNotInitialized;
    h.current_gap_s = have_last_imu_ ? accounting_.current_gap_s(last_imu_.stamp_s) : 0.0;
    // Without IMU the newest scan is the newest sensor time.
    if (!uses_imu_ && last_scan_end_s_ > -1e299) {
        h.current_gap_s = accounting_.current_gap_s(last_scan_end_s_);
    }
    if (h.current_gap_s > health_config_.warn_gap_s) h.bits |= kHealthCorrectionGap;
    h.level = level_of(h.bits);
    h.layout = layout_;
    h.dim = dim();
    h.switched = switched_;
    h.resets = reset_events_.total();
    h.switch_events = switch_events_.total();
    h.longest_gap_s = accounting_.stats().longest_gap_s;
    h.corrections = accounting_.stats().corrections;
    h.rejections = accounting_.stats().rejections_total;
    return h;
}

void Estimator::before_frame(const Scan& scan, UpdateResult* result) noexcept {
    const double t = scan.start_stamp_s;
    if (!switch_attempted_) {
        bool due = false;
        SwitchCause cause = SwitchCause::kRequest;
        if (switch_requested_) {
            due = true;
        } else if (trigger_ == SwitchTrigger::kAtTime) {
            due = t - stream_start_s_ >= health_config_.switch_at_time_s;
            cause = SwitchCause::kAtTime;
        } else if (trigger_ == SwitchTrigger::kFirstCorrectionGap) {
            due = accounting_.current_gap_s(t) > health_config_.switch_gap_s;
            cause = SwitchCause::kCorrectionGap;
        } else if (trigger_ == SwitchTrigger::kGravityConverged) {
            cause = SwitchCause::kGravityConverged;
            const Eigen::Matrix<double, 23, 23> p = covariance_full();
            const bool has_g = p(21, 21) > 0.0;
            if (has_g &&
                sigma_deg_of(p.block<2, 2>(21, 21)) < health_config_.switch_gravity_sigma_deg) {
                if (gravity_converged_since_s_ < 0.0) gravity_converged_since_s_ = t;
                due = t - gravity_converged_since_s_ >= health_config_.switch_gravity_duration_s;
            } else {
                gravity_converged_since_s_ = -1.0;
            }
        }
        if (due) switch_to_fixed_gravity(t, cause, result);
    }
    // A LiDAR absence beyond the limit: the propagated state is no longer trusted.
    const double anchor = std::max(std::isfinite(accounting_.stats().last_anchor_s)
                                       ? accounting_.stats().last_anchor_s
                                       : -1e300,
                                   last_reset_s_);
    const double gap = t - anchor;
    if (anchor > -1e299 && gap > health_config_.max_correction_gap_s &&
        health_config_.reset_enabled) {
        DivergenceVerdict v;
        v.diverged = true;
        v.reason = DivergenceReason::kCorrectionGap;
        v.value = gap;
        v.limit = health_config_.max_correction_gap_s;
        // The IMU before this frame was propagated from a state that is no longer trusted:
        // the restart begins at the frame, not where the buffered propagation stopped.
        skip_imu_until(t);
        reset_filter(v, result);
    }
}

void Estimator::switch_to_fixed_gravity(double stamp_s, SwitchCause cause,
                                        UpdateResult* result) noexcept {
    switch_attempted_ = true;
    SwitchEvent e;
    e.stamp_s = stamp_s;
    e.since_start_s = stamp_s - stream_start_s_;
    e.cause = cause;
    e.mode = conditioning_;
    e.gap_s = accounting_.current_gap_s(stamp_s);
    e.layout_before = layout_;
    e.layout_after = layout_;
    LayoutId after = layout_;
    std::visit(
        [&](auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            e.gravity_mps2 = f.state().gravity_world_mps2;
            if constexpr (L::kHasG) {
                using Target = Layout<L::kHasExt, L::kHasBa, false>;
                static_assert(L::kGravity == L::kDim - 2, "gravity is the trailing block");
                static_assert(Target::kDim == L::kDim - 2, "the target drops exactly g");
                Cov<Target> p_cond;
                const ConditioningReport<2> rep =
                    condition_on_trailing<L::kDim, 2>(f.covariance(), conditioning_, &p_cond);
                e.p_gg = rep.p_gg;
                e.cross_norm_f = rep.cross_norm_f;
                e.min_eigenvalue = rep.min_eigenvalue;
                e.refusal = rep.refusal;
                if (rep.accepted) {
                    // Every value, g included, carries over; g is a constant from here on.
                    const NavState x = f.state();
                    e.accepted = true;
                    after = layout_id_of<Target>();
                    filter_.template emplace<Iekf<Target>>(x, p_cond);  // `f` is gone now
                }
            } else {
                e.refusal = "the layout does not estimate gravity";
            }
        },
        filter_);
    layout_ = after;
    e.layout_after = after;
    switched_ = e.accepted;
    switch_refused_ = !e.accepted;
    result->switched = e.accepted;
    switch_events_.push(e);
}

void Estimator::reset_filter(const DivergenceVerdict& verdict, UpdateResult* result) noexcept {
    ResetEvent e;
    e.stamp_s = state_stamp_s_;
    e.reason = verdict.reason;
    e.value = verdict.value;
    e.limit = verdict.limit;
    e.map_cleared = health_config_.reset_clear_map;
    e.layout = layout_;
    // Restart from the last pose that passed every check (the initial state before any), with
    // the initial covariance. The layout stays: a switched filter resets in its reduced form
    // with the same fixed g.
    const NavState x = have_healthy_ ? last_healthy_ : initial_state_;
    e.healthy_stamp_s = have_healthy_ ? last_healthy_s_ : stream_start_s_;
    e.pos_world_m = x.pos_world_m;
    std::visit(
        [&](auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            f.mutable_state() = x;
            f.mutable_covariance() = initial_covariance<L>(config_);
        },
        filter_);
    if (health_config_.reset_clear_map) map_.clear();
    low_point_scans_ = 0;
    gravity_converged_since_s_ = -1.0;
    last_reset_s_ = state_stamp_s_;
    reset_events_.push(e);
    ++resets_by_reason_[static_cast<std::size_t>(verdict.reason)];
    result->reset = true;
    result->reset_reason = verdict.reason;
}

bool Estimator::covariance_healthy(bool* finite) const noexcept {
    bool pd = false;
    std::visit(
        [&](const auto& f) {
            using L = typename std::decay_t<decltype(f)>::Layout;
            *finite = f.covariance().allFinite();
            if (*finite) {
                const Eigen::LLT<Cov<L>> llt(f.covariance());
                pd = llt.info() == Eigen::Success;
            }
        },
        filter_);
    return pd;
}

bool Estimator::finish_health(UpdateResult* result) noexcept {
    const double t = result->stamp_s;
    switch (result->status) {
        case ScanStatus::kCorrected:
            result->gap_s = accounting_.on_correction(t, result->converged);
            break;
        case ScanStatus::kMapInitialized:
            result->gap_s = accounting_.on_map_initialized(t);
            break;
        case ScanStatus::kRejectedTooFewPoints:
            result->gap_s = accounting_.on_rejection(t, RejectReason::kTooFewPoints);
            break;
        case ScanStatus::kRejectedNonFinite:
            result->gap_s = accounting_.on_rejection(t, RejectReason::kNonFinite);
            break;
        case ScanStatus::kRejectedNoPoints:
            result->gap_s = accounting_.on_rejection(t, RejectReason::kNoPoints);
            break;
    }
    const bool low = result->status != ScanStatus::kMapInitialized &&
                     result->effective_points < health_config_.min_effective_points;
    low_point_scans_ = low ? low_point_scans_ + 1 : 0;

    HealthSample sample;
    sample.state = &state();
    sample.covariance_pd = covariance_healthy(&sample.covariance_finite);
    sample.low_point_scans = low_point_scans_;
    sample.innovation_nis = result->innovation_nis;
    const DivergenceVerdict verdict = check_divergence(sample, health_config_);
    std::uint32_t bits = 0;
    if (verdict.diverged) {
        bits |= divergence_bit(verdict.reason);
        // Also after a gap reset before this frame: the frame's own IMU can have corrupted
        // that restart (a fuzzed 1e30 m/s^2 sample right after a clock jump did), and a diverged
        // state must not stay live until the next scan. Both resets are counted, and both
        // reasons show in the bits (result->reset_reason becomes this one).
        if (result->reset) bits |= divergence_bit(result->reset_reason);
        if (health_config_.reset_enabled) reset_filter(verdict, result);
    } else if (result->status == ScanStatus::kCorrected ||
               result->status == ScanStatus::kMapInitialized) {
        last_healthy_ = state();
        last_healthy_s_ = state_stamp_s_;
        have_healthy_ = true;
    }
    if (result->reset) bits |= kHealthReset | divergence_bit(result->reset_reason);
    const bool anchored =
        result->status == ScanStatus::kCorrected || result->status == ScanStatus::kMapInitialized;
    if (!anchored && result->gap_s > health_config_.warn_gap_s) bits |= kHealthCorrectionGap;
    if (result->status != ScanStatus::kCorrected) bits |= kHealthRejected;
    if (result->status == ScanStatus::kCorrected && !result->converged) {
        bits |= kHealthNotConverged;
    }
    if (switch_refused_) bits |= kHealthSwitchRefused;
    if (switched_) bits |= kHealthSwitched;
    result->dim = dim();
    result->health_bits = bits;
    result->health_level = level_of(bits);
    last_bits_ = bits;
    return !verdict.diverged;
}

}  // namespace plumb::core
