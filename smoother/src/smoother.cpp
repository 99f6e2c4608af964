// The keyframe fixed-lag smoother (smoother.hpp). The window's factors are owned here and the
// Ceres problem is rebuilt for each keyframe solve (a window of ~10 keyframes: building it costs
// microseconds, and no factor has to be removed from a live problem).
#include "plumb/smoother/smoother.hpp"

#include <ceres/cost_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "plumb/core/ahrs.hpp"
#include "plumb/core/direction_factor.hpp"
#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/imu_range.hpp"
#include "plumb/core/initializer.hpp"
#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/voxel_map.hpp"
#include "plumb/smoother/factors.hpp"
#include "plumb/smoother/preintegration.hpp"

namespace plumb::smoother {

using core::NavState;

const char* to_string(SmootherReset reason) noexcept {
    switch (reason) {
        case SmootherReset::kSpeed:
            return "speed";
        case SmootherReset::kBias:
            return "bias";
        case SmootherReset::kNonFinite:
            return "non_finite";
        case SmootherReset::kImuGap:
            return "imu_gap";
    }
    return "unknown";
}

namespace {

struct Keyframe {
    double stamp_s = 0.0;
    std::array<double, 7> pose{};  // p, q (x y z w)
    std::array<double, 3> vel{};
    std::array<double, 3> bg{};
    std::array<double, 3> ba{};
    // Factors that arrive with this keyframe (to the previous one); empty for the first.
    FactorPtr imu;
    FactorPtr lidar;
    FactorPtr direction;
    // The registered pose of this keyframe's scan (the relative measurement's ends).
    Eigen::Matrix3d R_reg = Eigen::Matrix3d::Identity();
    Eigen::Vector3d p_reg = Eigen::Vector3d::Zero();
};

void set_pose(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, std::array<double, 7>* out) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(R).normalized();
    *out = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
}
Eigen::Vector3d pose_p(const std::array<double, 7>& a) { return {a[0], a[1], a[2]}; }
Eigen::Matrix3d pose_R(const std::array<double, 7>& a) {
    return Eigen::Quaterniond(a[6], a[3], a[4], a[5]).normalized().toRotationMatrix();
}
Eigen::Vector3d vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
std::array<double, 3> arr(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

struct Smoother::Impl {
    core::EstimatorConfig ecfg;
    SmootherConfig cfg;
    bool has_ba = true;
    bool has_g = true;
    double g_norm = 9.809;

    core::Initializer initializer;
    core::Ahrs ahrs;
    core::VoxelMap map;
    core::PointToPlane matcher;
    bool initialized = false;
    bool map_started = false;
    double acc_scale = 1.0;

    // IMU buffer, oldest first (bounded by imu_buffer_capacity).
    std::deque<core::ImuSample> imu;
    bool have_last_imu = false;
    core::ImuSample last_imu;

    // Pending scans.
    std::deque<core::Scan> pending;
    double last_scan_end_s = -1e300;

    // Propagation: the newest estimate stepped through the IMU up to prop_stamp.
    NavState prop;
    double prop_stamp_s = 0.0;
    core::ImuSample prop_imu;  // the sample the propagation last stepped from
    NavState imu_out;          // high-rate output (prop stepped through buffered samples)
    double imu_out_stamp_s = 0.0;
    Preintegration pre;                   // since the newest keyframe
    double last_real_imu_s = 0.0;         // newest measured sample the propagation consumed
    double gap_reported_from_s = -1e300;  // a gap starting here was already reported

    NavState state;
    double state_stamp_s = 0.0;
    bool moving_start = false;  // the initialiser gave up waiting for rest

    // The newest registered positions (world), oldest first: the velocity a reset restarts
    // with is their finite difference, a LiDAR measurement independent of the state that
    // failed its check.
    struct Registered {
        double stamp_s;
        Eigen::Vector3d pos_world_m;
    };
    static constexpr std::size_t kRegisteredKept = 16;
    std::array<Registered, kRegisteredKept> registered{};
    std::size_t registered_head = 0;  // next slot to write
    std::size_t registered_count = 0;
    // The newest keyframe state that passed the divergence check (b_g of a restart).
    NavState last_healthy;
    bool have_healthy = false;

    // Window.
    std::deque<Keyframe> window;
    std::array<double, 3> g_dir{0.0, 0.0, -1.0};
    MarginalPrior prior;
    FactorPtr prior_factor;
    ManifoldPtr pose_manifold;
    ManifoldPtr sphere_manifold;
    int solver_dim = 0;

    SmootherStats stats;

    // Health, as the filter books it.
    core::HealthConfig hcfg;
    core::CorrectionAccounting accounting;
    core::EventLog<core::ResetEvent, 32> reset_events;
    std::array<std::uint64_t, core::kNumDivergenceReasons> resets_by_reason{};
    std::uint32_t last_bits = 0;
    Eigen::Matrix<double, 6, 6> pose_cov = Eigen::Matrix<double, 6, 6>::Zero();

    std::vector<Eigen::Vector3f> points;  // deskewed, LiDAR frame at scan end
    std::vector<Eigen::Vector3f> world;   // the same in the world, for the map insert

    Impl(const core::EstimatorConfig& e, const SmootherConfig& c, const core::HealthConfig& h)
        : ecfg(e),
          cfg(c),
          initializer(e.init),
          map(e.map),
          matcher(e.update, e.max_scan_points),
          hcfg(h) {
        switch (e.layout) {
            case core::LayoutId::kOnline:
            case core::LayoutId::kOnlineNoExt:
                break;
            case core::LayoutId::kFixG:
            case core::LayoutId::kFixGNoExt:
                has_g = false;
                break;
            case core::LayoutId::kFixBa:
            case core::LayoutId::kFixBaNoExt:
                has_ba = false;
                break;
            case core::LayoutId::kFixGBa:
            case core::LayoutId::kFixGBaNoExt:
                has_g = false;
                has_ba = false;
                break;
            default:
                throw std::invalid_argument(
                    "estimator.layout: the smoother needs an IMU layout (online, fix_g, fix_ba, "
                    "fix_g_ba)");
        }
        if (c.window_keyframes < 2) {
            throw std::invalid_argument("smoother.window_keyframes must be at least 2");
        }
        core::AhrsSource source = core::AhrsSource::kAuto;
        if (!core::parse_ahrs_source(e.ahrs.source, &source)) {
            throw std::invalid_argument("estimator.ahrs.source: unknown source");
        }
        g_norm = e.init.gravity_magnitude_mps2;
        ahrs = core::Ahrs(e.ahrs, source, g_norm);
        pre = Preintegration(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), noise());
        points.reserve(e.max_scan_points);
        world.reserve(e.max_scan_points);
        pose_manifold = make_manifold(BlockKind::kPose);
        sphere_manifold = make_manifold(BlockKind::kGravityDir);
    }

    core::ImuNoiseConfig noise() const {
        core::ImuNoiseConfig n = ecfg.noise;
        n.gyr_cov *= ecfg.imu_noise_scale;
        n.acc_cov *= ecfg.imu_noise_scale;
        n.b_gyr_cov *= ecfg.bias_walk_scale;
        n.b_acc_cov *= ecfg.bias_walk_scale;
        return n;
    }

    core::ImuSample scaled(const core::ImuSample& s) const {
        core::ImuSample o = s;
        o.acc_mps2 *= acc_scale;
        return o;
    }

    void initialize(const core::InitReport& report) {
        acc_scale = report.acc_scale;
        core::InitPerturbation perturbation;
        const NavState x0 = core::initial_state(report, ecfg, &perturbation);
        initializer.record_perturbation(perturbation);
        prop = x0;
        prop_stamp_s = report.stamp_s;
        prop_imu = scaled(last_imu);
        last_real_imu_s = report.stamp_s;
        imu_out = x0;
        imu_out_stamp_s = report.stamp_s;
        state = x0;
        state_stamp_s = report.stamp_s;
        moving_start = report.state == core::InitState::kReadyGaveUp;
        g_dir = arr(x0.gravity_world_mps2.normalized());
        pre = Preintegration(x0.bias_gyr_radps, x0.bias_acc_mps2, noise());
        ahrs.reset(report.mean_acc_mps2, report.mean_gyr_radps, prop_imu);
        initialized = true;
    }

    // One midpoint step of the propagation (and the preintegration) from prop_imu to `s`.
    void step_to(const core::ImuSample& s, bool integrate_pre) {
        const double dt = s.stamp_s - prop_stamp_s;
        if (!(dt > 0.0)) {
            prop_imu = s;
            return;
        }
        const core::ImuStep u{0.5 * (prop_imu.gyr_radps + s.gyr_radps),
                              0.5 * (prop_imu.acc_mps2 + s.acc_mps2), dt};
        core::propagate_mean(u, &prop);
        if (integrate_pre) pre.integrate(u.gyr_radps, u.acc_mps2, dt);
        prop_stamp_s = s.stamp_s;
        prop_imu = s;
    }

    // The IMU sample at stamp_s, linearly interpolated between buffered neighbours (held at the
    // last sample beyond them).
    core::ImuSample sample_at(const core::ImuSample& a, const core::ImuSample& b,
                              double stamp_s) const {
        core::ImuSample o = b;
        const double span = b.stamp_s - a.stamp_s;
        const double w = span > 0.0 ? std::clamp((stamp_s - a.stamp_s) / span, 0.0, 1.0) : 1.0;
        o.gyr_radps = a.gyr_radps + w * (b.gyr_radps - a.gyr_radps);
        o.acc_mps2 = a.acc_mps2 + w * (b.acc_mps2 - a.acc_mps2);
        o.stamp_s = stamp_s;
        return o;
    }

    // Propagates prop (and pre) to stamp_s, consuming buffered samples; records the state at
    // `start_s` (the scan start) in *at_start. Returns the largest IMU gap met.
    double propagate_to(double stamp_s, double start_s, NavState* at_start) {
        double max_gap = 0.0;
        auto note_gap = [&](double t) {
            // Gaps between real samples (held steps across a gap do not hide it); each gap
            // is reported once.
            const double g = t - last_real_imu_s;
            if (last_real_imu_s > gap_reported_from_s) max_gap = std::max(max_gap, g);
        };
        bool have_start = false;
        if (start_s <= prop_stamp_s) {
            *at_start = prop;
            have_start = true;
        }
        while (!imu.empty() && imu.front().stamp_s <= stamp_s) {
            const core::ImuSample s = scaled(imu.front());
            imu.pop_front();
            note_gap(s.stamp_s);
            last_real_imu_s = s.stamp_s;
            if (!have_start && s.stamp_s >= start_s) {
                step_to(sample_at(prop_imu, s, start_s), true);
                *at_start = prop;
                have_start = true;
            }
            step_to(s, true);
        }
        if (prop_stamp_s < stamp_s) {
            // The scan end lies after the last sample: the last sample held to it.
            core::ImuSample hold = prop_imu;
            hold.stamp_s = stamp_s;
            if (!imu.empty()) hold = sample_at(prop_imu, scaled(imu.front()), stamp_s);
            note_gap(stamp_s);
            if (!have_start) {
                step_to(sample_at(prop_imu, hold, start_s), true);
                *at_start = prop;
                have_start = true;
            }
            step_to(hold, true);
        }
        if (!have_start) *at_start = prop;
        return max_gap;
    }

    // Deskews every finite point to the scan end with the pose interpolated between the
    // states at the scan start and end (constant rate over one sweep).
    void deskew(const core::Scan& scan, const NavState& x_start, const NavState& x_end) {
        points.clear();
        const double dur = scan.duration_s;
        const Eigen::Vector3d w =
            core::so3_log(x_start.R_world_imu.transpose() * x_end.R_world_imu);
        const Eigen::Vector3d dp = x_end.pos_world_m - x_start.pos_world_m;
        const Eigen::Matrix3d R_e_T = x_end.R_world_imu.transpose();
        const Eigen::Matrix3d R_il = x_end.R_imu_lidar;
        const Eigen::Vector3d t_il = x_end.t_imu_lidar_m;
        for (const auto& pt : scan.points) {
            if (points.size() >= ecfg.max_scan_points) break;
            const Eigen::Vector3d p_l(pt.x_m, pt.y_m, pt.z_m);
            if (!p_l.allFinite() || !std::isfinite(pt.time_s)) {
                ++stats.points_nonfinite;
                continue;
            }
            const double a =
                (dur > 0.0 && scan.has_point_time) ? std::clamp(pt.time_s / dur, 0.0, 1.0) : 1.0;
            const Eigen::Matrix3d R_t = x_start.R_world_imu * core::so3_exp(a * w);
            const Eigen::Vector3d p_t = x_start.pos_world_m + a * dp;
            const Eigen::Vector3d p_w = R_t * (R_il * p_l + t_il) + p_t;
            const Eigen::Vector3d p_i_end = R_e_T * (p_w - x_end.pos_world_m);
            points.push_back((R_il.transpose() * (p_i_end - t_il)).cast<float>());
        }
    }

    void insert_scan(const NavState& x) {
        const std::vector<Eigen::Vector3f>& pts = points;
        world.clear();
        const Eigen::Matrix3d R_wl = x.R_world_imu * x.R_imu_lidar;
        const Eigen::Vector3d t_wl = x.R_world_imu * x.t_imu_lidar_m + x.pos_world_m;
        for (const auto& p : pts) world.push_back((R_wl * p.cast<double>() + t_wl).cast<float>());
        map.insert(world.data(), world.size());
    }

    // Scan-to-map Gauss-Newton on (p, theta) from x_pred; the Hessian of the last iterate.
    bool register_scan(const NavState& x_pred, NavState* x_out,
                       Eigen::Matrix<double, 6, 6>* hessian, int* effective) {
        NavState x = x_pred;
        Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
        *effective = 0;
        for (int it = 0; it < std::max(1, cfg.registration_iterations); ++it) {
            matcher.search(x, points.data(), points.size(), map);
            core::NormalEquations ne;
            matcher.accumulate(x, false, &ne);
            *effective = ne.effective;
            if (ne.effective < ecfg.update.min_effective_points) return false;
            h = ne.hth.topLeftCorner<6, 6>();
            Eigen::Matrix<double, 6, 6> a = h;
            Eigen::Matrix<double, 6, 1> rhs = ne.htz.head<6>();
            Eigen::Matrix<double, 6, 1> e;
            e.head<3>() = x.pos_world_m - x_pred.pos_world_m;
            e.tail<3>() = core::so3_log(x_pred.R_world_imu.transpose() * x.R_world_imu);
            for (int i = 0; i < 3; ++i) {
                a(i, i) += cfg.registration_prior_pos_info;
                a(3 + i, 3 + i) += cfg.registration_prior_rot_info;
                rhs(i) -= cfg.registration_prior_pos_info * e(i);
                rhs(3 + i) -= cfg.registration_prior_rot_info * e(3 + i);
            }
            const Eigen::Matrix<double, 6, 1> dx = a.ldlt().solve(rhs);
            if (!dx.allFinite()) return false;
            x.pos_world_m += dx.head<3>();
            x.R_world_imu = x.R_world_imu * core::so3_exp(dx.tail<3>());
            if (dx.norm() < ecfg.update.converge_limit) break;
        }
        *x_out = x;
        *hessian = h;
        return true;
    }

    // --- window ---

    // Sigmas of the window's anchor. A start that never came to rest (the initialiser gave up)
    // and every reset restart on a platform that may be moving: their velocity is a guess, so
    // it gets the filter's moving-start prior (estimator.init_moving_vel_cov, sigma 10 m/s) and
    // b_a the filter's tight moving-start prior (init_moving_bias_acc_cov, sigma 0.01 m/s^2), so
    // the first keyframes put the velocity error into v and not into b_a (as the filter does,
    // and LIO-SAM with its 1e4 m/s velocity and 1e-3 bias priors).
    struct AnchorSigmas {
        double vel_mps;
        double bias_acc_mps2;
    };
    AnchorSigmas anchor_sigmas(bool moving) const {
        if (!moving) return {cfg.anchor_vel_sigma_mps, cfg.anchor_bias_acc_sigma_mps2};
        return {std::sqrt(ecfg.init_moving_vel_cov), std::sqrt(ecfg.init_moving_bias_acc_cov)};
    }

    void anchor_prior(const Keyframe& kf, bool moving) {
        const AnchorSigmas sig = anchor_sigmas(moving);
        prior.kinds = {BlockKind::kPose, BlockKind::kVector3, BlockKind::kVector3,
                       BlockKind::kVector3, BlockKind::kGravityDir};
        prior.x_lin = {Eigen::Map<const Eigen::VectorXd>(kf.pose.data(), 7),
                       Eigen::Map<const Eigen::VectorXd>(kf.vel.data(), 3),
                       Eigen::Map<const Eigen::VectorXd>(kf.bg.data(), 3),
                       Eigen::Map<const Eigen::VectorXd>(kf.ba.data(), 3),
                       Eigen::Map<const Eigen::VectorXd>(g_dir.data(), 3)};
        Eigen::VectorXd s(17);
        s.segment<3>(0).setConstant(1.0 / cfg.anchor_pos_sigma_m);
        s.segment<3>(3).setConstant(1.0 / cfg.anchor_rot_sigma_rad);
        s.segment<3>(6).setConstant(1.0 / sig.vel_mps);
        s.segment<3>(9).setConstant(1.0 / cfg.anchor_bias_gyr_sigma_radps);
        s.segment<3>(12).setConstant(has_ba ? 1.0 / sig.bias_acc_mps2 : 0.0);
        s.segment<2>(15).setConstant(has_g ? 1.0 / cfg.anchor_gravity_sigma_rad : 0.0);
        prior.sqrt_info = s.asDiagonal();
        prior.r0 = Eigen::VectorXd::Zero(17);
        prior_factor = make_marginal_prior_factor(prior);
    }

    void start_window(const NavState& x, double stamp_s, bool moving) {
        window.clear();
        Keyframe kf;
        kf.stamp_s = stamp_s;
        set_pose(x.pos_world_m, x.R_world_imu, &kf.pose);
        kf.vel = arr(x.vel_world_mps);
        kf.bg = arr(x.bias_gyr_radps);
        kf.ba = arr(x.bias_acc_mps2);  // the constant of fix_ba layouts: b_a0 (or the study's b_a1)
        kf.R_reg = x.R_world_imu;
        kf.p_reg = x.pos_world_m;
        g_dir = arr(x.gravity_world_mps2.normalized());
        anchor_prior(kf, moving);
        window.push_back(std::move(kf));
        pre.reset(x.bias_gyr_radps, x.bias_acc_mps2);
        ++stats.keyframes;
    }

    // Adds the window's blocks and factors to `problem`; returns the tangent dof that vary.
    int build(ceres::Problem* problem) {
        int dim = 0;
        for (auto& kf : window) {
            problem->AddParameterBlock(kf.pose.data(), 7, pose_manifold.get());
            problem->AddParameterBlock(kf.vel.data(), 3);
            problem->AddParameterBlock(kf.bg.data(), 3);
            problem->AddParameterBlock(kf.ba.data(), 3);
            dim += 12;
            if (has_ba) {
                dim += 3;
            } else {
                problem->SetParameterBlockConstant(kf.ba.data());
            }
        }
        problem->AddParameterBlock(g_dir.data(), 3, sphere_manifold.get());
        if (has_g) {
            dim += 2;
        } else {
            problem->SetParameterBlockConstant(g_dir.data());
        }
        Keyframe& k0 = window.front();
        problem->AddResidualBlock(prior_factor.get(), nullptr, k0.pose.data(), k0.vel.data(),
                                  k0.bg.data(), k0.ba.data(), g_dir.data());
        for (std::size_t i = 1; i < window.size(); ++i) {
            Keyframe& a = window[i - 1];
            Keyframe& b = window[i];
            problem->AddResidualBlock(b.imu.get(), nullptr, a.pose.data(), a.vel.data(),
                                      a.bg.data(), a.ba.data(), b.pose.data(), b.vel.data(),
                                      b.bg.data(), b.ba.data(), g_dir.data());
            problem->AddResidualBlock(b.lidar.get(), nullptr, a.pose.data(), b.pose.data());
        }
        for (auto& kf : window) {
            if (kf.direction) {
                problem->AddResidualBlock(kf.direction.get(), nullptr, kf.pose.data(),
                                          g_dir.data());
            }
        }
        return dim;
    }

    void solve() {
        ceres::Problem::Options po;
        po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        ceres::Problem problem(po);
        solver_dim = build(&problem);
        ceres::Solver::Options so;
        so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
        so.max_num_iterations = cfg.max_iterations;
        so.max_solver_time_in_seconds = cfg.max_solve_time_s;
        so.num_threads = 1;
        so.minimizer_progress_to_stdout = false;
        so.logging_type = ceres::SILENT;
        ceres::Solver::Summary summary;
        ceres::Solve(so, &problem, &summary);
        ++stats.solves;
        if (summary.termination_type == ceres::NO_CONVERGENCE) ++stats.solves_hit_limit;
        stats.last_solve_s = summary.total_time_in_seconds;
        stats.last_solve_iterations = static_cast<int>(summary.iterations.size());
    }

    // Schur complement of the oldest keyframe's blocks out of the linearised factors that touch
    // it, into a prior on the next keyframe and the gravity direction.
    void marginalise() {
        Keyframe& k0 = window[0];
        Keyframe& k1 = window[1];
        // Tangent offsets: k0 pose 0, vel 6, bg 9, ba 12; k1 pose 15, vel 21, bg 24, ba 27;
        // g 30 (2). Constant blocks get no columns (active flags).
        constexpr int kN = 32;
        Eigen::Matrix<double, kN, kN> H = Eigen::Matrix<double, kN, kN>::Zero();
        Eigen::Matrix<double, kN, 1> b = Eigen::Matrix<double, kN, 1>::Zero();
        const double* k0b[4] = {k0.pose.data(), k0.vel.data(), k0.bg.data(), k0.ba.data()};
        const double* k1b[4] = {k1.pose.data(), k1.vel.data(), k1.bg.data(), k1.ba.data()};
        const int k0o[4] = {0, 6, 9, 12};
        const int k1o[4] = {15, 21, 24, 27};
        auto add = [&](const ceres::CostFunction& f, const std::vector<const double*>& blocks,
                       const std::vector<BlockKind>& kinds, const std::vector<int>& offsets) {
            FactorEvaluation e;
            if (!evaluate_factor(f, blocks, kinds, &e)) return;
            const int m = static_cast<int>(e.residual.size());
            Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, kN);
            for (std::size_t i = 0; i < blocks.size(); ++i) {
                J.middleCols(offsets[i], e.jacobians[i].cols()) = e.jacobians[i];
            }
            H += J.transpose() * J;
            b += J.transpose() * e.residual;
        };
        const std::vector<BlockKind> kinds5 = {BlockKind::kPose, BlockKind::kVector3,
                                               BlockKind::kVector3, BlockKind::kVector3,
                                               BlockKind::kGravityDir};
        add(*prior_factor, {k0b[0], k0b[1], k0b[2], k0b[3], g_dir.data()}, kinds5,
            {0, 6, 9, 12, 30});
        add(*k1.imu, {k0b[0], k0b[1], k0b[2], k0b[3], k1b[0], k1b[1], k1b[2], k1b[3], g_dir.data()},
            {BlockKind::kPose, BlockKind::kVector3, BlockKind::kVector3, BlockKind::kVector3,
             BlockKind::kPose, BlockKind::kVector3, BlockKind::kVector3, BlockKind::kVector3,
             BlockKind::kGravityDir},
            {k0o[0], k0o[1], k0o[2], k0o[3], k1o[0], k1o[1], k1o[2], k1o[3], 30});
        add(*k1.lidar, {k0b[0], k1b[0]}, {BlockKind::kPose, BlockKind::kPose}, {0, 15});
        if (k0.direction) {
            add(*k0.direction, {k0b[0], g_dir.data()}, {BlockKind::kPose, BlockKind::kGravityDir},
                {0, 30});
        }
        // Constant blocks leave their rows and columns out of the elimination.
        std::array<bool, kN> active;
        active.fill(true);
        if (!has_ba) {
            for (int i = 0; i < 3; ++i) active[12 + i] = active[27 + i] = false;
        }
        if (!has_g) active[30] = active[31] = false;
        std::vector<int> mi, ri;
        for (int i = 0; i < 15; ++i) {
            if (active[i]) mi.push_back(i);
        }
        for (int i = 15; i < kN; ++i) {
            if (active[i]) ri.push_back(i);
        }
        const int nm = static_cast<int>(mi.size());
        const int nr = static_cast<int>(ri.size());
        Eigen::MatrixXd Hmm(nm, nm), Hmr(nm, nr), Hrr(nr, nr);
        Eigen::VectorXd bm(nm), br(nr);
        for (int i = 0; i < nm; ++i) {
            bm(i) = b(mi[i]);
            for (int j = 0; j < nm; ++j) Hmm(i, j) = H(mi[i], mi[j]);
            for (int j = 0; j < nr; ++j) Hmr(i, j) = H(mi[i], ri[j]);
        }
        for (int i = 0; i < nr; ++i) {
            br(i) = b(ri[i]);
            for (int j = 0; j < nr; ++j) Hrr(i, j) = H(ri[i], ri[j]);
        }
        // Pseudo-inverse of Hmm (eigenvalues below 1e-8 of the largest dropped).
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(0.5 * (Hmm + Hmm.transpose()));
        const double cut_m = 1e-8 * std::max(1.0, em.eigenvalues().maxCoeff());
        Eigen::VectorXd inv_m = em.eigenvalues();
        for (int i = 0; i < nm; ++i) inv_m(i) = inv_m(i) > cut_m ? 1.0 / inv_m(i) : 0.0;
        const Eigen::MatrixXd Hmm_inv =
            em.eigenvectors() * inv_m.asDiagonal() * em.eigenvectors().transpose();
        const Eigen::MatrixXd Hs = Hrr - Hmr.transpose() * Hmm_inv * Hmr;
        const Eigen::VectorXd bs = br - Hmr.transpose() * Hmm_inv * bm;
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Hs + Hs.transpose()));
        const double cut = 1e-8 * std::max(1.0, es.eigenvalues().maxCoeff());
        Eigen::VectorXd sq = es.eigenvalues();
        Eigen::VectorXd isq = sq;
        for (int i = 0; i < nr; ++i) {
            const bool keep = sq(i) > cut;
            sq(i) = keep ? std::sqrt(sq(i)) : 0.0;
            isq(i) = keep ? 1.0 / sq(i) : 0.0;
        }
        const Eigen::MatrixXd S = sq.asDiagonal() * es.eigenvectors().transpose();
        const Eigen::VectorXd r0 = isq.asDiagonal() * es.eigenvectors().transpose() * bs;
        MarginalPrior next;
        next.kinds = kinds5;
        next.x_lin = {Eigen::Map<const Eigen::VectorXd>(k1.pose.data(), 7),
                      Eigen::Map<const Eigen::VectorXd>(k1.vel.data(), 3),
                      Eigen::Map<const Eigen::VectorXd>(k1.bg.data(), 3),
                      Eigen::Map<const Eigen::VectorXd>(k1.ba.data(), 3),
                      Eigen::Map<const Eigen::VectorXd>(g_dir.data(), 3)};
        next.sqrt_info = Eigen::MatrixXd::Zero(17, 17);
        next.r0 = Eigen::VectorXd::Zero(17);
        for (int i = 0; i < nr; ++i) {
            next.r0(i) = r0(i);
            for (int j = 0; j < nr; ++j) next.sqrt_info(i, ri[j] - 15) = S(i, j);
        }
        if (!next.sqrt_info.allFinite() || !next.r0.allFinite()) return;  // keep the old prior
        prior = std::move(next);
        prior_factor = make_marginal_prior_factor(prior);
        window.pop_front();
        ++stats.marginalisations;
    }

    NavState keyframe_state(const Keyframe& kf) const {
        NavState x = prop;
        x.pos_world_m = pose_p(kf.pose);
        x.R_world_imu = pose_R(kf.pose);
        x.vel_world_mps = vec(kf.vel);
        x.bias_gyr_radps = vec(kf.bg);
        x.bias_acc_mps2 = vec(kf.ba);
        x.gravity_world_mps2 = vec(g_dir).normalized() * g_norm;
        return x;
    }

    bool diverged(const NavState& x, SmootherReset* why) const {
        if (!x.pos_world_m.allFinite() || !x.vel_world_mps.allFinite() ||
            !x.R_world_imu.allFinite() || !x.bias_gyr_radps.allFinite() ||
            !x.bias_acc_mps2.allFinite()) {
            *why = SmootherReset::kNonFinite;
            return true;
        }
        if (x.vel_world_mps.norm() > cfg.max_speed_mps) {
            *why = SmootherReset::kSpeed;
            return true;
        }
        if (x.bias_gyr_radps.norm() > cfg.max_bias_norm ||
            x.bias_acc_mps2.norm() > cfg.max_bias_norm) {
            *why = SmootherReset::kBias;
            return true;
        }
        return false;
    }

    // The filter's reason for a smoother reset, with the offending value and its limit.
    void reason_of(SmootherReset why, const NavState& x, double gap_s,
                   core::DivergenceReason* reason, double* value, double* limit) const {
        *value = 0.0;
        *limit = 0.0;
        switch (why) {
            case SmootherReset::kSpeed:
                *reason = core::DivergenceReason::kSpeed;
                *value = x.vel_world_mps.norm();
                *limit = cfg.max_speed_mps;
                return;
            case SmootherReset::kBias: {
                const bool acc = x.bias_acc_mps2.norm() > cfg.max_bias_norm;
                *reason = acc ? core::DivergenceReason::kBiasAcc : core::DivergenceReason::kBiasGyr;
                *value = acc ? x.bias_acc_mps2.norm() : x.bias_gyr_radps.norm();
                *limit = cfg.max_bias_norm;
                return;
            }
            case SmootherReset::kNonFinite:
                *reason = core::DivergenceReason::kNonFinite;
                return;
            case SmootherReset::kImuGap:
                *reason = core::DivergenceReason::kCorrectionGap;
                *value = gap_s;
                *limit = cfg.max_imu_gap_s;
                return;
        }
    }

    void note_registered(double stamp_s, const Eigen::Vector3d& p) {
        registered[registered_head] = {stamp_s, p};
        registered_head = (registered_head + 1) % kRegisteredKept;
        registered_count = std::min(registered_count + 1, kRegisteredKept);
    }

    // World velocity from the registered positions before the current scan (whose registration
    // started from the state that is failing its check and may be off): the newest of them
    // against the oldest kept within 0.35 s of it, at least 0.15 s apart (one scan's
    // registration noise is not divided by 0.1 s; a longer span lags an accelerating
    // platform). False when there are no two such registrations.
    bool lidar_velocity(double current_stamp_s, Eigen::Vector3d* v) const {
        std::size_t k_newest = 1;  // registrations back from the newest
        while (
            k_newest <= registered_count &&
            registered[(registered_head + kRegisteredKept - k_newest) % kRegisteredKept].stamp_s >=
                current_stamp_s) {
            ++k_newest;
        }
        if (k_newest + 1 > registered_count) return false;
        const Registered& newest =
            registered[(registered_head + kRegisteredKept - k_newest) % kRegisteredKept];
        for (std::size_t k = registered_count; k > k_newest; --k) {
            const Registered& old =
                registered[(registered_head + kRegisteredKept - k) % kRegisteredKept];
            const double dt = newest.stamp_s - old.stamp_s;
            if (dt > 0.35) continue;
            if (!(dt >= 0.15)) return false;
            *v = (newest.pos_world_m - old.pos_world_m) / dt;
            return v->allFinite() && v->norm() <= cfg.max_speed_mps;
        }
        return false;
    }

    // `bad` is the state that failed the check (or the state at an IMU gap).
    void reset(SmootherReset why, const NavState& bad, double gap_s, const NavState& at,
               double stamp_s, core::UpdateResult* r) {
        ++stats.resets[static_cast<int>(why)];
        core::ResetEvent e;
        reason_of(why, bad, gap_s, &e.reason, &e.value, &e.limit);
        ++resets_by_reason[static_cast<std::size_t>(e.reason)];
        e.stamp_s = stamp_s;
        e.map_cleared = false;
        e.healthy_stamp_s = state_stamp_s;
        e.pos_world_m = at.pos_world_m.allFinite() ? at.pos_world_m : state.pos_world_m;
        e.layout = ecfg.layout;
        reset_events.push(e);
        r->reset_reason = e.reason;
        // The restart state: the pose at `at` (the registration), the velocity the LiDAR
        // measured (not v = 0: the platform is usually moving when a drive diverges), b_g of the
        // last healthy keyframe (well observed), b_a back to its initial value b_a0, as LIO-SAM
        // restarts its biases at zero; the anchor is the moving-start one (loose v, tight b_a).
        NavState x = at;
        if (!x.pos_world_m.allFinite() || !x.R_world_imu.allFinite()) x = state;
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        if (lidar_velocity(stamp_s, &v)) {
            x.vel_world_mps = v;
        } else if (have_healthy && last_healthy.vel_world_mps.allFinite() &&
                   last_healthy.vel_world_mps.norm() <= cfg.max_speed_mps) {
            x.vel_world_mps = last_healthy.vel_world_mps;
        } else {
            x.vel_world_mps.setZero();
        }
        x.bias_gyr_radps = have_healthy ? last_healthy.bias_gyr_radps : x.bias_gyr_radps;
        if (!x.bias_gyr_radps.allFinite() || x.bias_gyr_radps.norm() > cfg.max_bias_norm) {
            x.bias_gyr_radps.setZero();
        }
        x.bias_acc_mps2 = ecfg.bias_acc0_mps2;
        start_window(x, stamp_s, true);
        prop = x;
        prop_stamp_s = stamp_s;
        r->reset = true;
    }

    // One scan, then the filter's health bookkeeping of it.
    void process(const core::Scan& scan, core::UpdateResult* r, core::PhaseObserver* obs) {
        process_scan(scan, r, obs);
        finish_health(r);
    }

    void finish_health(core::UpdateResult* r) {
        const double t = r->stamp_s;
        switch (r->status) {
            case core::ScanStatus::kCorrected:
                r->gap_s = accounting.on_correction(t, r->converged);
                break;
            case core::ScanStatus::kMapInitialized:
                r->gap_s = accounting.on_map_initialized(t);
                break;
            case core::ScanStatus::kRejectedTooFewPoints:
                r->gap_s = accounting.on_rejection(t, core::RejectReason::kTooFewPoints);
                break;
            case core::ScanStatus::kRejectedNonFinite:
                r->gap_s = accounting.on_rejection(t, core::RejectReason::kNonFinite);
                break;
            case core::ScanStatus::kRejectedNoPoints:
                r->gap_s = accounting.on_rejection(t, core::RejectReason::kNoPoints);
                break;
        }
        std::uint32_t bits = 0;
        if (r->reset) bits |= core::kHealthReset | core::divergence_bit(r->reset_reason);
        const bool anchored = r->status == core::ScanStatus::kCorrected ||
                              r->status == core::ScanStatus::kMapInitialized;
        if (!anchored && r->gap_s > hcfg.warn_gap_s) bits |= core::kHealthCorrectionGap;
        if (r->status != core::ScanStatus::kCorrected) bits |= core::kHealthRejected;
        if (r->status == core::ScanStatus::kCorrected && !r->converged) {
            bits |= core::kHealthNotConverged;
        }
        r->dim = state_dim();
        r->health_bits = bits;
        r->health_level = core::level_of(bits);
        last_bits = bits;
    }

    int state_dim() const { return 12 + (has_ba ? 3 : 0) + (has_g ? 2 : 0); }

    // The pose covariance of a registration: the LiDAR factor's information (world position,
    // body rotation), inverted.
    void set_pose_covariance(const Eigen::Matrix<double, 6, 6>& hess) {
        const Eigen::Matrix<double, 6, 6> info = hess * cfg.lidar_info_scale;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> ei(0.5 *
                                                                      (info + info.transpose()));
        const Eigen::Matrix<double, 6, 1> ev =
            ei.eigenvalues().cwiseMax(1e-6).cwiseMin(cfg.lidar_info_max);
        pose_cov =
            ei.eigenvectors() * ev.cwiseInverse().asDiagonal() * ei.eigenvectors().transpose();
    }

    void process_scan(const core::Scan& scan, core::UpdateResult* r, core::PhaseObserver* obs) {
        ++stats.scans;
        *r = core::UpdateResult{};
        r->stamp_s = scan.end_stamp_s();
        r->points_in = static_cast<int>(scan.points.size());
        NavState x_start;
        double gap = 0.0;
        {
            core::PhaseScope scope(obs, core::Phase::kPropagate);
            gap = propagate_to(scan.end_stamp_s(), scan.start_stamp_s, &x_start);
        }
        {
            core::PhaseScope scope(obs, core::Phase::kDeskew);
            deskew(scan, x_start, prop);
        }
        r->points_used = static_cast<int>(points.size());
        if (points.empty()) {
            r->status = core::ScanStatus::kRejectedNoPoints;
            ++stats.scans_rejected;
            return;
        }
        if (!map_started) {
            core::PhaseScope scope(obs, core::Phase::kMapUpdate);
            insert_scan(prop);
            map_started = true;
            start_window(prop, scan.end_stamp_s(), moving_start);
            state = prop;
            state_stamp_s = scan.end_stamp_s();
            r->status = core::ScanStatus::kMapInitialized;
            r->map_points = map.num_points();
            return;
        }
        if (gap > cfg.max_imu_gap_s) {
            // Too long without IMU: the preintegration would not mean anything.
            gap_reported_from_s = last_real_imu_s;
            reset(SmootherReset::kImuGap, prop, gap, prop, scan.end_stamp_s(), r);
        }
        NavState x_reg;
        Eigen::Matrix<double, 6, 6> hess;
        int effective = 0;
        bool registered = false;
        {
            core::PhaseScope scope(obs, core::Phase::kMatch);
            registered = register_scan(prop, &x_reg, &hess, &effective);
        }
        if (!registered) {
            r->effective_points = effective;
            r->status = core::ScanStatus::kRejectedTooFewPoints;
            ++stats.scans_rejected;
            state = prop;
            state_stamp_s = scan.end_stamp_s();
            return;
        }
        r->effective_points = effective;
        note_registered(scan.end_stamp_s(), x_reg.pos_world_m);
        set_pose_covariance(hess);
        const Keyframe& last = window.back();
        const Eigen::Matrix3d dR = last.R_reg.transpose() * x_reg.R_world_imu;
        const Eigen::Vector3d dp = last.R_reg.transpose() * (x_reg.pos_world_m - last.p_reg);
        const bool is_keyframe = dp.norm() > cfg.keyframe_dist_m ||
                                 core::so3_log(dR).norm() > cfg.keyframe_angle_rad ||
                                 scan.end_stamp_s() - last.stamp_s >= cfg.keyframe_max_interval_s;
        if (!is_keyframe) {
            // Between keyframes: the IMU-propagated state corrected by the registration.
            prop.pos_world_m = x_reg.pos_world_m;
            prop.R_world_imu = x_reg.R_world_imu;
            state = prop;
            state_stamp_s = scan.end_stamp_s();
            r->status = core::ScanStatus::kCorrected;
            r->converged = true;
            r->map_points = map.num_points();
            return;
        }
        Keyframe kf;
        kf.stamp_s = scan.end_stamp_s();
        set_pose(x_reg.pos_world_m, x_reg.R_world_imu, &kf.pose);
        kf.vel = arr(prop.vel_world_mps);
        kf.bg = last.bg;
        kf.ba = last.ba;
        kf.R_reg = x_reg.R_world_imu;
        kf.p_reg = x_reg.pos_world_m;
        kf.imu = make_imu_factor(pre, g_norm);
        // Information of the relative pose in frame i: the registration's Hessian of keyframe
        // j (world position, body rotation) with the position rows turned into frame i.
        Eigen::Matrix<double, 6, 6> rot = Eigen::Matrix<double, 6, 6>::Identity();
        rot.topLeftCorner<3, 3>() = last.R_reg;
        Eigen::Matrix<double, 6, 6> info = rot.transpose() * hess * rot * cfg.lidar_info_scale;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> ei(0.5 *
                                                                      (info + info.transpose()));
        const Eigen::Matrix<double, 6, 1> ev =
            ei.eigenvalues().cwiseMax(1e-6).cwiseMin(cfg.lidar_info_max);
        info = ei.eigenvectors() * ev.asDiagonal() * ei.eigenvectors().transpose();
        kf.lidar = make_relative_pose_factor(dR, dp, info);
        const bool use_direction = ecfg.direction_factor.enabled && ahrs.valid();
        if (use_direction) {
            kf.direction = make_direction_factor(ahrs.down_at(kf.stamp_s),
                                                 ecfg.direction_factor.sigma_deg * M_PI / 180.0);
        }
        window.push_back(std::move(kf));
        ++stats.keyframes;
        {
            core::PhaseScope scope(obs, core::Phase::kSolve);
            if (static_cast<int>(window.size()) > cfg.window_keyframes) marginalise();
            solve();
        }
        const Keyframe& newest = window.back();
        NavState x = keyframe_state(newest);
        // LIO-SAM's split: the pose of the scan (output and map) is its scan-to-map
        // registration; the window supplies velocity, biases and gravity. The window's own pose
        // estimate balances the LiDAR factors against the IMU, so any IMU model error (a tilt
        // from a moving initialisation under fixed g) moves it off the registration; scans
        // inserted there smeared the map (effective points fell from ~2000 to ~400 on
        // vehicle_campus_vlp16_dynamic) and the registration degraded with it.
        x.pos_world_m = x_reg.pos_world_m;
        x.R_world_imu = x_reg.R_world_imu;
        SmootherReset why;
        if (diverged(x, &why)) {
            reset(why, x, 0.0, x_reg, scan.end_stamp_s(), r);
            x = prop;
        } else {
            prop = x;
            prop_stamp_s = scan.end_stamp_s();
            pre.reset(x.bias_gyr_radps, x.bias_acc_mps2);
            last_healthy = x;
            have_healthy = true;
        }
        if (use_direction) {
            stats.last_direction_residual_deg = core::direction_angle_deg(
                ahrs.down_at(scan.end_stamp_s()), x.R_world_imu, x.gravity_world_mps2);
            r->direction_residual_after_deg = stats.last_direction_residual_deg;
            r->direction_applied = true;
        }
        {
            core::PhaseScope scope(obs, core::Phase::kMapUpdate);
            insert_scan(x);
        }
        state = x;
        state_stamp_s = scan.end_stamp_s();
        r->status = core::ScanStatus::kCorrected;
        r->converged = true;
        r->iterations = stats.last_solve_iterations;
        r->map_points = map.num_points();
    }

    // High-rate output: imu_out stepped through the buffered samples after prop.
    void update_imu_out() {
        imu_out = prop;
        imu_out_stamp_s = prop_stamp_s;
        core::ImuSample from = prop_imu;
        for (const auto& raw : imu) {
            const core::ImuSample s = scaled(raw);
            const double dt = s.stamp_s - imu_out_stamp_s;
            if (dt > 0.0) {
                core::propagate_mean(
                    {0.5 * (from.gyr_radps + s.gyr_radps), 0.5 * (from.acc_mps2 + s.acc_mps2), dt},
                    &imu_out);
                imu_out_stamp_s = s.stamp_s;
            }
            from = s;
        }
    }
};

Smoother::Smoother(const core::EstimatorConfig& estimator, const SmootherConfig& config,
                   const core::HealthConfig& health)
    : impl_(std::make_unique<Impl>(estimator, config, health)) {}
Smoother::~Smoother() = default;

core::ImuStatus Smoother::add_imu(const core::ImuSample& sample) noexcept {
    Impl& m = *impl_;
    if (!std::isfinite(sample.stamp_s) || !sample.acc_mps2.allFinite() ||
        !sample.gyr_radps.allFinite()) {
        ++m.stats.imu_rejected;
        return core::ImuStatus::kRejectedNonFinite;
    }
    // The filter's sensor-range check (core/imu_range.hpp), on the scaled axes.
    if (!core::imu_within_range(sample, m.acc_scale, m.ecfg)) {
        ++m.stats.imu_rejected;
        return core::ImuStatus::kRejectedOutOfRange;
    }
    if (m.have_last_imu && sample.stamp_s <= m.last_imu.stamp_s) {
        ++m.stats.imu_rejected;
        return core::ImuStatus::kRejectedTimeNotIncreasing;
    }
    m.have_last_imu = true;
    m.last_imu = sample;
    if (!m.initialized) {
        const core::InitReport& rep = m.initializer.add(sample);
        if (rep.state != core::InitState::kCollecting) m.initialize(rep);
        return core::ImuStatus::kUsedForInit;
    }
    if (m.imu.size() >= m.ecfg.imu_buffer_capacity) return core::ImuStatus::kRejectedBufferFull;
    m.imu.push_back(sample);
    m.ahrs.update(m.scaled(sample));
    // High-rate output: one more midpoint step from the last output.
    const core::ImuSample s = m.scaled(sample);
    const double dt = s.stamp_s - m.imu_out_stamp_s;
    if (dt > 0.0 && dt < m.cfg.max_imu_gap_s) {
        const core::ImuSample f =
            m.imu.size() >= 2 ? m.scaled(m.imu[m.imu.size() - 2]) : m.prop_imu;
        core::propagate_mean(
            {0.5 * (f.gyr_radps + s.gyr_radps), 0.5 * (f.acc_mps2 + s.acc_mps2), dt}, &m.imu_out);
    }
    m.imu_out_stamp_s = s.stamp_s;
    return core::ImuStatus::kAccepted;
}

core::ScanQueueStatus Smoother::add_scan(const core::Scan& scan) noexcept {
    Impl& m = *impl_;
    if (!m.initialized) return core::ScanQueueStatus::kRejectedNotInitialized;
    if (scan.points.empty()) {
        ++m.stats.scans_rejected;
        return core::ScanQueueStatus::kRejectedEmpty;
    }
    if (!std::isfinite(scan.start_stamp_s) || !std::isfinite(scan.duration_s) ||
        scan.end_stamp_s() <= m.last_scan_end_s || scan.end_stamp_s() <= m.prop_stamp_s) {
        ++m.stats.scans_rejected;
        return core::ScanQueueStatus::kRejectedTimeBackwards;
    }
    m.last_scan_end_s = scan.end_stamp_s();
    core::ScanQueueStatus st = core::ScanQueueStatus::kQueued;
    if (m.pending.size() >= 4) {
        m.pending.pop_front();
        st = core::ScanQueueStatus::kDroppedOldest;
    }
    m.pending.push_back(scan);
    return st;
}

bool Smoother::poll(core::UpdateResult* result, core::PhaseObserver* observer) noexcept {
    Impl& m = *impl_;
    if (m.pending.empty() || !m.have_last_imu ||
        m.last_imu.stamp_s < m.pending.front().end_stamp_s()) {
        return false;
    }
    m.process(m.pending.front(), result, observer);
    m.pending.pop_front();
    m.update_imu_out();
    return true;
}

bool Smoother::flush(core::UpdateResult* result, core::PhaseObserver* observer) noexcept {
    Impl& m = *impl_;
    if (m.pending.empty()) return false;
    m.process(m.pending.front(), result, observer);
    m.pending.pop_front();
    m.update_imu_out();
    return true;
}

bool Smoother::initialized() const noexcept { return impl_->initialized; }
const core::NavState& Smoother::state() const noexcept { return impl_->state; }
double Smoother::state_stamp_s() const noexcept { return impl_->state_stamp_s; }
const core::NavState& Smoother::imu_state() const noexcept { return impl_->imu_out; }
double Smoother::imu_state_stamp_s() const noexcept { return impl_->imu_out_stamp_s; }
const SmootherStats& Smoother::stats() const noexcept { return impl_->stats; }
std::uint64_t Smoother::resets() const noexcept {
    std::uint64_t n = 0;
    for (auto v : impl_->stats.resets) n += v;
    return n;
}
int Smoother::window_size() const noexcept { return static_cast<int>(impl_->window.size()); }
int Smoother::solver_dim() const noexcept { return impl_->solver_dim; }
const core::InitReport& Smoother::init_report() const noexcept {
    return impl_->initializer.report();
}
const core::VoxelMap& Smoother::map() const noexcept { return impl_->map; }
const core::Ahrs& Smoother::ahrs() const noexcept { return impl_->ahrs; }
core::LayoutId Smoother::layout() const noexcept { return impl_->ecfg.layout; }
int Smoother::state_dim() const noexcept { return impl_->state_dim(); }
const std::vector<Eigen::Vector3f>& Smoother::last_scan_lidar() const noexcept {
    return impl_->points;
}
const Eigen::Matrix<double, 6, 6>& Smoother::pose_covariance() const noexcept {
    return impl_->pose_cov;
}
const core::HealthConfig& Smoother::health_config() const noexcept { return impl_->hcfg; }
const core::CorrectionStats& Smoother::corrections() const noexcept {
    return impl_->accounting.stats();
}
core::HealthStatus Smoother::health() const noexcept {
    const Impl& m = *impl_;
    core::HealthStatus h;
    h.bits = m.last_bits;
    if (!m.initialized) h.bits |= core::kHealthNotInitialized;
    h.current_gap_s = m.have_last_imu ? m.accounting.current_gap_s(m.last_imu.stamp_s) : 0.0;
    if (h.current_gap_s > m.hcfg.warn_gap_s) h.bits |= core::kHealthCorrectionGap;
    h.level = core::level_of(h.bits);
    h.layout = m.ecfg.layout;
    h.dim = m.state_dim();
    h.switched = false;
    h.resets = m.reset_events.total();
    h.switch_events = 0;
    h.longest_gap_s = m.accounting.stats().longest_gap_s;
    h.corrections = m.accounting.stats().corrections;
    h.rejections = m.accounting.stats().rejections_total;
    return h;
}
const core::EventLog<core::ResetEvent, 32>& Smoother::reset_events() const noexcept {
    return impl_->reset_events;
}
const std::array<std::uint64_t, core::kNumDivergenceReasons>& Smoother::resets_by_reason()
    const noexcept {
    return impl_->resets_by_reason;
}

}  // namespace plumb::smoother
