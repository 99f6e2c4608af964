#include "plumb/io/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <utility>

namespace plumb::sim {
namespace {

// Poses are evaluated exactly at knots every 0.5 ms of a sweep and interpolated per ray: the
// interpolation error (a dt^2 / 8) stays below a micrometre, far under the range noise.
constexpr int kKnotsPerSweep = 200;

}  // namespace

io::Status validate(const SimSpec& spec) {
    if (!(spec.duration_s > 0.0 && spec.duration_s <= 7200.0)) {
        return io::Error{"duration " + std::to_string(spec.duration_s) +
                         " s out of range (0, 7200]"};
    }
    if (spec.imu_rate_hz != 200 && spec.imu_rate_hz != 400) {
        return io::Error{"IMU rate " + std::to_string(spec.imu_rate_hz) + " Hz: use 200 or 400"};
    }
    if (!(spec.gravity_mps2 > 0.0 && spec.gravity_mps2 <= 30.0)) {
        return io::Error{"gravity " + std::to_string(spec.gravity_mps2) +
                         " m/s^2 out of range (0, 30]"};
    }
    if (!(spec.noise_scale >= 0.0 && spec.noise_scale <= 100.0)) {
        return io::Error{"noise scale " + std::to_string(spec.noise_scale) +
                         " out of range [0, 100]"};
    }
    if (!(spec.dropout_fraction >= 0.0 && spec.dropout_fraction < 1.0)) {
        return io::Error{"dropout fraction " + std::to_string(spec.dropout_fraction) +
                         " out of range [0, 1)"};
    }
    return io::Ok{};
}

std::string sequence_name(const SimSpec& spec) {
    return std::string(to_string(spec.motion)) + "_" + to_string(spec.scene) + "_" +
           to_string(spec.lidar) + "_" + to_string(spec.start);
}

io::Expected<std::unique_ptr<Simulator>> Simulator::create(const SimSpec& spec) {
    const io::Status ok = validate(spec);
    if (!ok) return io::Error{ok.error()};
    Trajectory trajectory(spec.motion, spec.start, spec.seed, spec.duration_s);
    // The path and the scene cover the distance ridden, with a margin for the last stencils.
    const double length_m = trajectory.arc_length(spec.duration_s + 1.0) + 10.0;
    auto world = build_world(spec.scene, spec.motion, spec.seed, length_m);
    if (!world) return io::Error{world.error()};
    trajectory.set_path(world->path, world->scene.ground());
    return std::unique_ptr<Simulator>(
        new Simulator(spec, std::move(*world), std::move(trajectory)));
}

Simulator::Simulator(const SimSpec& spec, World world, Trajectory trajectory)
    : spec_(spec),
      rig_(lidar_rig(spec.lidar)),
      world_(std::move(world)),
      trajectory_(std::move(trajectory)),
      imu_rng_(spec.seed, RngStream::kImuNoise),
      range_rng_(spec.seed, RngStream::kRangeNoise) {
    imu_period_ns_ = 1'000'000'000LL / spec_.imu_rate_hz;
    scan_period_ns_ = std::llround(rig_.scan_period_s * 1e9);
    imu_count_ =
        static_cast<std::int64_t>(std::floor(spec_.duration_s * spec_.imu_rate_hz + 1e-9)) + 1;
    scan_count_ =
        static_cast<std::int64_t>(std::floor(spec_.duration_s / rig_.scan_period_s + 1e-9));
    if (spec_.imu_initial_biases) {
        gyr_bias_ = noise_.gyr_bias0_radps;
        acc_bias_ = noise_.acc_bias0_mps2;
    }
    summary_.duration_s = spec_.duration_s;
    knot_p_.resize(kKnotsPerSweep + 1);
    knot_q_.resize(kKnotsPerSweep + 1);
    rays_.reserve(static_cast<std::size_t>(rig_.rings * rig_.columns));
}

std::string Simulator::describe() const {
    return "sim " + sequence_name(spec_) + " seed " + std::to_string(spec_.seed) + ", " +
           std::to_string(spec_.duration_s) + " s, IMU " + std::to_string(spec_.imu_rate_hz) +
           " Hz on " + rig_.imu_topic + ", LiDAR on " + rig_.lidar_topic;
}

Eigen::Isometry3d Simulator::T_world_imu(double stamp_s) const {
    Eigen::Vector3d p;
    Eigen::Matrix3d r;
    trajectory_.pose(stamp_s - kEpoch_s, &p, &r);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = r;
    t.translation() = p;
    return t;
}

Eigen::Isometry3d Simulator::T_imu_lidar() const {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = rig_.R_imu_lidar;
    t.translation() = rig_.t_imu_lidar_m;
    return t;
}

core::ImuSample Simulator::ideal_imu(double t_s) const {
    const Kinematics k = trajectory_.kinematics(t_s);
    core::ImuSample s;
    s.stamp_s = kEpoch_s + t_s;
    s.gyr_radps = k.w_body_radps;
    // Specific force: what an accelerometer at rest on the ground reads is +|g| up.
    s.acc_mps2 = k.q_world_body.conjugate() * (k.a_world_mps2 - gravity_world());
    return s;
}

bool Simulator::next(io::SourceEvent* event) {
    if (gt_pending_) {
        event->kind = io::EventKind::kGroundTruth;
        event->ground_truth = pending_gt_;
        gt_pending_ = false;
        ++summary_.ground_truth_poses;
        return true;
    }
    const bool imu_left = next_imu_ < imu_count_;
    const bool scan_left = next_scan_ < scan_count_;
    if (!imu_left && !scan_left) return false;
    // A sweep is delivered when it ends; the IMU sample at that very instant comes first, so a
    // consumer always has IMU up to the scan end.
    if (imu_left &&
        (!scan_left || next_imu_ * imu_period_ns_ <= (next_scan_ + 1) * scan_period_ns_)) {
        fill_imu(next_imu_++, event);
        return true;
    }
    // Thread CPU time: the figure that matters on a shared machine, and what a core spends.
    timespec t0{};
    timespec t1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    fill_scan(next_scan_++, event);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    summary_.scan_sim_ms_total += 1e3 * static_cast<double>(t1.tv_sec - t0.tv_sec) +
                                  1e-6 * static_cast<double>(t1.tv_nsec - t0.tv_nsec);
    return true;
}

void Simulator::fill_imu(std::int64_t i, io::SourceEvent* event) {
    const std::int64_t offset_ns = i * imu_period_ns_;
    const double t = static_cast<double>(offset_ns) * 1e-9;
    const double dt = static_cast<double>(imu_period_ns_) * 1e-9;
    const Kinematics k = trajectory_.kinematics(t);
    const double rate = spec_.imu_rate_hz;
    const double sg = noise_.gyr_white_radps_rthz * std::sqrt(rate) * spec_.noise_scale;
    const double sa = noise_.acc_white_mps2_rthz * std::sqrt(rate) * spec_.noise_scale;
    const double wg = noise_.gyr_walk_radps2_rthz * std::sqrt(dt) * spec_.noise_scale;
    const double wa = noise_.acc_walk_mps3_rthz * std::sqrt(dt) * spec_.noise_scale;
    auto normal3 = [this]() {
        const double x = imu_rng_.normal();
        const double y = imu_rng_.normal();
        const double z = imu_rng_.normal();
        return Eigen::Vector3d(x, y, z);
    };
    const Eigen::Vector3d f = k.q_world_body.conjugate() * (k.a_world_mps2 - gravity_world());
    Eigen::Vector3d gyr = k.w_body_radps + gyr_bias_ + sg * normal3();
    Eigen::Vector3d acc = f + acc_bias_ + sa * normal3();
    gyr_bias_ += wg * normal3();
    acc_bias_ += wa * normal3();
    if (spec_.imu_g_units) acc /= spec_.gravity_mps2;

    const std::int64_t stamp_ns = kEpochNs + offset_ns;
    last_stamp_ns_ = stamp_ns;
    event->kind = io::EventKind::kImu;
    event->imu.stamp_s = static_cast<double>(stamp_ns) * 1e-9;
    event->imu.gyr_radps = gyr;
    event->imu.acc_mps2 = acc;
    event->imu_orientation_valid = false;
    event->imu_orientation = Eigen::Quaterniond::Identity();
    pending_gt_.stamp_s = event->imu.stamp_s;
    pending_gt_.pos_world_m = k.p_world_m;
    pending_gt_.q_world_body = k.q_world_body;
    gt_pending_ = true;

    if (i > 0) summary_.path_length_m += (k.p_world_m - last_p_).norm();
    if (i == 0) z_min_ = z_max_ = k.p_world_m.z();
    z_min_ = std::min(z_min_, k.p_world_m.z());
    z_max_ = std::max(z_max_, k.p_world_m.z());
    summary_.height_span_m = z_max_ - z_min_;
    last_p_ = k.p_world_m;
    const double cruise_from_s =
        spec_.start == StartKind::kStatic
            ? Trajectory::kStillPeriod_s + motion_params(spec_.motion).ramp_s
            : 0.0;
    if (t >= cruise_from_s) {
        const double v = k.v_world_mps.norm();
        summary_.speed_min_mps = have_speed_ ? std::min(summary_.speed_min_mps, v) : v;
        have_speed_ = true;
        summary_.speed_max_mps = std::max(summary_.speed_max_mps, v);
    }
    ++summary_.imu_samples;
}

void Simulator::fill_scan(std::int64_t j, io::SourceEvent* event) {
    const std::int64_t offset_ns = j * scan_period_ns_;
    const double t0 = static_cast<double>(offset_ns) * 1e-9;
    const double knot_dt = rig_.scan_period_s / kKnotsPerSweep;
    for (int m = 0; m <= kKnotsPerSweep; ++m) {
        Eigen::Vector3d p;
        Eigen::Matrix3d r;
        trajectory_.pose(t0 + m * knot_dt, &p, &r);
        knot_p_[static_cast<std::size_t>(m)] = p + r * rig_.t_imu_lidar_m;
        knot_q_[static_cast<std::size_t>(m)] = Eigen::Quaterniond(r * rig_.R_imu_lidar);
    }
    sweep_rays(rig_, j, &rays_);

    core::Scan& scan = event->scan;
    scan.points.clear();
    scan.points.reserve(rays_.size());
    scan.start_stamp_s = static_cast<double>(kEpochNs + offset_ns) * 1e-9;
    scan.has_point_time = true;
    last_stamp_ns_ = kEpochNs + offset_ns;
    const double sigma = rig_.range_sigma_m * spec_.noise_scale;
    float max_time = 0.0F;
    std::int64_t dropped = 0;
    RayHit hit;
    // Rays of one firing share a time (all rings of a spinning column; the six Livox lines), so
    // the pose is interpolated once per firing. Normalised lerp between knots 0.5 ms apart
    // differs from slerp by O(angle^3), about 1e-10 rad here.
    float pose_time = -1.0F;
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    Eigen::Matrix3d R_world_lidar = Eigen::Matrix3d::Identity();
    for (const LidarRay& ray : rays_) {
        if (ray.time_s != pose_time) {
            pose_time = ray.time_s;
            const double u = ray.time_s / knot_dt;
            const int m = std::min(kKnotsPerSweep - 1, static_cast<int>(u));
            const double f = u - m;
            const auto mi = static_cast<std::size_t>(m);
            origin = (1.0 - f) * knot_p_[mi] + f * knot_p_[mi + 1];
            Eigen::Quaterniond q1 = knot_q_[mi + 1];
            if (knot_q_[mi].dot(q1) < 0.0) q1.coeffs() = -q1.coeffs();
            R_world_lidar = Eigen::Quaterniond((1.0 - f) * knot_q_[mi].coeffs() + f * q1.coeffs())
                                .normalized()
                                .toRotationMatrix();
        }
        const Eigen::Vector3d dir_world = R_world_lidar * ray.dir;
        if (!world_.scene.cast(origin, dir_world, rig_.max_range_m, &hit)) continue;
        if (hit.range_m < rig_.min_range_m) continue;
        if (range_rng_.uniform() < spec_.dropout_fraction) {
            ++dropped;
            continue;
        }
        const double range = hit.range_m + sigma * range_rng_.normal();
        if (range < rig_.min_range_m || range > rig_.max_range_m) continue;
        const Eigen::Vector3d p = ray.dir * range;
        core::LidarPoint pt;
        pt.x_m = static_cast<float>(p.x());
        pt.y_m = static_cast<float>(p.y());
        pt.z_m = static_cast<float>(p.z());
        // Lambertian-like return strength: surface reflectivity times incidence.
        const double incidence = std::abs(hit.normal.dot(dir_world));
        pt.intensity = static_cast<float>(std::round(
            std::clamp(255.0 * hit.reflectivity * (0.25 + 0.75 * incidence), 0.0, 255.0)));
        pt.time_s = ray.time_s;
        pt.ring = ray.ring;
        scan.points.push_back(pt);
        max_time = std::max(max_time, ray.time_s);
    }
    scan.duration_s = max_time;
    event->kind = io::EventKind::kScan;

    const auto n = static_cast<std::int64_t>(scan.points.size());
    summary_.points_min = summary_.scans == 0 ? n : std::min(summary_.points_min, n);
    summary_.points_max = std::max(summary_.points_max, n);
    summary_.points += n;
    summary_.rays += static_cast<std::int64_t>(rays_.size());
    summary_.dropped_returns += dropped;
    ++summary_.scans;
}

std::vector<SuiteEntry> core_suite(std::uint64_t seed) {
    struct Row {
        MotionKind motion;
        SceneKind scene;
        LidarKind lidar;
        StartKind start;
        double duration_s;
    };
    using M = MotionKind;
    using S = SceneKind;
    using L = LidarKind;
    using T = StartKind;
    // Lengths from ~35 m (quadruped in the hall) to ~3 km (vehicle across the city).
    const Row rows[] = {
        {M::kVehicle, S::kUrban, L::kVlp16, T::kStatic, 300.0},
        {M::kVehicle, S::kUrban, L::kOs1_64, T::kDynamic, 150.0},
        {M::kVehicle, S::kUrban, L::kAvia, T::kStatic, 120.0},
        {M::kVehicle, S::kCampus, L::kVlp16, T::kDynamic, 180.0},
        {M::kVehicle, S::kCampus, L::kOs1_64, T::kStatic, 100.0},
        {M::kHandheld, S::kHall, L::kVlp16, T::kStatic, 90.0},
        {M::kHandheld, S::kCorridor, L::kVlp16, T::kDynamic, 60.0},
        {M::kHandheld, S::kCampus, L::kAvia, T::kDynamic, 120.0},
        {M::kHandheld, S::kUrban, L::kOs1_64, T::kStatic, 150.0},
        {M::kHandheld, S::kHall, L::kAvia, T::kStatic, 60.0},
        {M::kQuadruped, S::kHall, L::kOs1_64, T::kDynamic, 35.0},
        {M::kQuadruped, S::kCampus, L::kVlp16, T::kStatic, 120.0},
        {M::kQuadruped, S::kCorridor, L::kAvia, T::kStatic, 60.0},
        {M::kQuadruped, S::kUrban, L::kVlp16, T::kDynamic, 90.0},
    };
    std::vector<SuiteEntry> out;
    std::uint64_t k = 0;
    for (const Row& r : rows) {
        SuiteEntry e;
        e.spec.motion = r.motion;
        e.spec.scene = r.scene;
        e.spec.lidar = r.lidar;
        e.spec.start = r.start;
        e.spec.duration_s = r.duration_s;
        // Each sequence its own seed, derived from the suite's, so they share no noise.
        e.spec.seed = seed * 1000 + k++;
        e.name = sequence_name(e.spec);
        out.push_back(e);
    }
    return out;
}

}  // namespace plumb::sim
