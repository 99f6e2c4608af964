// The keyframe smoother in closed loop on short simulated sequences: a LiDAR ray-cast in a box
// room and an IMU synthesised from the same analytic trajectory (with biases). All four
// layouts: no reset, bounded ATE, the solver dimension as the layout says; a static window
// gives the initialiser's b_g and tilt; bad input is counted, never a crash.
#include "plumb/smoother/smoother.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "common/counting_new.hpp"
#include "plumb/core/initializer.hpp"
#include "plumb/core/so3.hpp"
#include "support/room_sim.hpp"

namespace {

using plumb::core::EstimatorConfig;
using plumb::core::ImuSample;
using plumb::core::LayoutId;
using plumb::core::Scan;
using plumb::core::UpdateResult;
using plumb::smoother::Smoother;
using plumb::smoother::SmootherConfig;

using namespace plumb::test_support::room;  // NOLINT: test file

struct RunResult {
    double ate_rmse_m = 0.0;
    int corrected = 0;
    std::uint64_t resets = 0;
    std::uint64_t keyframes = 0;
    std::uint64_t marginalisations = 0;
    int window = 0;
    int dim = 0;
    double max_solve_s = 0.0;
    Eigen::Vector3d bias_gyr = Eigen::Vector3d::Zero();
};

// Feeds `sm` the truth's IMU at 200 Hz for `duration_s` (`edit(t, &sample)` may change a sample
// before it goes in) and a scan every 0.1 s, calling `after(t)` after each sample: the tests poll
// there.
template <class Edit, class After>
void drive(Smoother& sm, const Trajectory& tr, std::mt19937* rng, double duration_s, Edit edit,
           After after) {
    int next_scan = 1;
    for (int k = 0; k * 0.005 <= duration_s + 1e-9; ++k) {
        const double t = 0.005 * k;
        ImuSample s = imu_at(tr, t, rng);
        edit(t, &s);
        sm.add_imu(s);
        if (t + 1e-9 >= 0.1 * next_scan) {
            sm.add_scan(scan_at(tr, 0.1 * next_scan));
            ++next_scan;
        }
        after(t);
    }
}
template <class After>
void drive(Smoother& sm, const Trajectory& tr, std::mt19937* rng, double duration_s, After after) {
    drive(
        sm, tr, rng, duration_s, [](double, ImuSample*) {}, after);
}

RunResult run(LayoutId layout, double duration_s, const Trajectory& tr,
              const SmootherConfig& sc = SmootherConfig{}) {
    EstimatorConfig ec;
    ec.layout = layout;
    ec.max_scan_points = 10000;
    Smoother sm(ec, sc);
    std::mt19937 rng(7);
    RunResult out;
    double sq = 0.0;
    UpdateResult r;
    drive(sm, tr, &rng, duration_s, [&](double) {
        while (sm.poll(&r)) {
            if (r.status == plumb::core::ScanStatus::kCorrected) {
                ++out.corrected;
                // The smoother's world: gravity-aligned, yaw 0 and p 0 at initialisation,
                // which the truth also has at rest (rpy0 zero yaw, p = 0).
                sq += (sm.state().pos_world_m - tr.pos(r.stamp_s)).squaredNorm();
            }
            out.max_solve_s = std::max(out.max_solve_s, sm.stats().last_solve_s);
        }
    });
    out.ate_rmse_m = out.corrected > 0 ? std::sqrt(sq / out.corrected) : 1e9;
    out.resets = sm.resets();
    out.keyframes = sm.stats().keyframes;
    out.marginalisations = sm.stats().marginalisations;
    out.window = sm.window_size();
    out.dim = sm.solver_dim();
    out.bias_gyr = sm.state().bias_gyr_radps;
    return out;
}

struct LayoutCase {
    LayoutId layout;
    int per_keyframe;  // tangent dof of one keyframe
    int gravity;       // dof of the shared gravity direction
};

class SmootherLayouts : public ::testing::TestWithParam<LayoutCase> {};

TEST_P(SmootherLayouts, ClosedLoopOnASimulatedDriveStaysBounded) {
    SmootherConfig sc;
    sc.window_keyframes = 5;  // several marginalisations in 5 s
    sc.keyframe_dist_m = 0.5;
    const RunResult res = run(GetParam().layout, 5.0, Trajectory{}, sc);
    EXPECT_EQ(res.resets, 0U);
    EXPECT_GE(res.corrected, 30);
    EXPECT_GE(res.keyframes, 7U);
    EXPECT_GE(res.marginalisations, 2U);
    EXPECT_EQ(res.window, 5);
    EXPECT_EQ(res.dim, res.window * GetParam().per_keyframe + GetParam().gravity);
    EXPECT_LT(res.ate_rmse_m, 0.10) << "ATE RMSE " << res.ate_rmse_m << " m";
    std::printf("layout %d: ATE %.4f m, %llu keyframes, max solve %.2f ms\n",
                static_cast<int>(GetParam().layout), res.ate_rmse_m,
                static_cast<unsigned long long>(res.keyframes), 1e3 * res.max_solve_s);
}

INSTANTIATE_TEST_SUITE_P(AllFour, SmootherLayouts,
                         ::testing::Values(LayoutCase{LayoutId::kFixG, 15, 0},
                                           LayoutCase{LayoutId::kFixGBa, 12, 0},
                                           LayoutCase{LayoutId::kOnline, 15, 2},
                                           LayoutCase{LayoutId::kFixBa, 12, 2}),
                         [](const ::testing::TestParamInfo<LayoutCase>& param_info) {
                             switch (param_info.param.layout) {
                                 case LayoutId::kFixG:
                                     return std::string("fix_g");
                                 case LayoutId::kFixGBa:
                                     return std::string("fix_g_ba");
                                 case LayoutId::kOnline:
                                     return std::string("online");
                                 case LayoutId::kFixBa:
                                     return std::string("fix_ba");
                                 default:
                                     return std::string("other");
                             }
                         });

TEST(Smoother, StaticWindowGivesTheInitialisersGyroBiasAndTilt) {
    Trajectory tr;
    tr.moving = false;
    tr.rpy0 = Eigen::Vector3d(0.05, -0.03, 0.0);  // a tilted mount at rest
    const RunResult res = run(LayoutId::kFixG, 3.0, tr);
    EXPECT_EQ(res.resets, 0U);
    EXPECT_GE(res.corrected, 15);
    // The initialiser on the same first second of samples.
    plumb::core::Initializer init(plumb::core::InitConfig{});
    std::mt19937 rng(7);
    plumb::core::InitReport rep;
    for (int k = 0; rep.state == plumb::core::InitState::kCollecting; ++k) {
        rep = init.add(imu_at(tr, 0.005 * k, &rng));
    }
    EXPECT_LT((res.bias_gyr - rep.mean_gyr_radps).norm(), 1e-3);
    EXPECT_LT((res.bias_gyr - kBiasGyr).norm(), 1.5e-3);
}

TEST(Smoother, StaticTiltMatchesTheTruth) {
    Trajectory tr;
    tr.moving = false;
    tr.rpy0 = Eigen::Vector3d(0.05, -0.03, 0.0);
    EstimatorConfig ec;
    ec.layout = LayoutId::kOnline;
    ec.max_scan_points = 10000;
    Smoother sm(ec, SmootherConfig{});
    std::mt19937 rng(3);
    UpdateResult r;
    for (int k = 0; k <= 600; ++k) {
        const double t = 0.005 * k;
        sm.add_imu(imu_at(tr, t, &rng));
        if (k % 20 == 0 && k > 0) sm.add_scan(scan_at(tr, t));
        while (sm.poll(&r)) {
        }
    }
    ASSERT_TRUE(sm.initialized());
    // Tilt: the angle between the estimated and true body up directions.
    const Eigen::Vector3d up_est =
        sm.state().R_world_imu.transpose() * (-sm.state().gravity_world_mps2.normalized());
    const Eigen::Vector3d up_true = tr.rot(0.0).transpose() * Eigen::Vector3d::UnitZ();
    const double tilt_err = std::acos(std::min(1.0, up_est.dot(up_true)));
    EXPECT_LT(tilt_err, 0.01) << tilt_err;  // the acc bias 0.05 m/s^2 alone tilts ~5 mrad
}

TEST(Smoother, BadInputIsCountedNotACrash) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kFixG;
    ec.max_scan_points = 10000;
    Smoother sm(ec, SmootherConfig{});
    Trajectory tr;
    std::mt19937 rng(5);
    UpdateResult r;
    int polled = 0;
    bool saw_gap_reset = false;
    for (int k = 0; k <= 900; ++k) {
        const double t = 0.005 * k;
        if (k >= 500 && k < 760) continue;  // a 1.3 s IMU gap
        ImuSample s = imu_at(tr, t, &rng);
        if (k == 300) s.acc_mps2.x() = std::nan("");
        EXPECT_NE(sm.add_imu(s), plumb::core::ImuStatus::kRejectedBufferFull);
        if (k == 305) {
            ImuSample huge = s;
            huge.stamp_s += 0.001;
            huge.acc_mps2.z() = 1e30;  // beyond imu_max_acc_mps2: refused, the stream goes on
            EXPECT_EQ(sm.add_imu(huge), plumb::core::ImuStatus::kRejectedOutOfRange);
        }
        if (k == 310) {
            ImuSample back = s;
            back.stamp_s -= 0.5;
            EXPECT_EQ(sm.add_imu(back), plumb::core::ImuStatus::kRejectedTimeNotIncreasing);
        }
        if (k % 20 == 0 && k > 0) {
            Scan scan = scan_at(tr, t);
            for (std::size_t i = 0; i < scan.points.size(); i += 7) scan.points[i].x_m = NAN;
            sm.add_scan(scan);
            if (k == 400) {
                Scan old = scan_at(tr, t - 1.0);
                EXPECT_EQ(sm.add_scan(old), plumb::core::ScanQueueStatus::kRejectedTimeBackwards);
            }
        }
        while (sm.poll(&r)) {
            ++polled;
            EXPECT_TRUE(sm.state().pos_world_m.allFinite());
            if (r.reset) {
                EXPECT_EQ(r.reset_reason, plumb::core::DivergenceReason::kCorrectionGap);
                saw_gap_reset = true;
            }
        }
    }
    while (sm.flush(&r)) ++polled;
    EXPECT_GT(polled, 20);
    EXPECT_TRUE(saw_gap_reset);
    EXPECT_GE(sm.stats().imu_rejected, 3U);
    EXPECT_GE(sm.stats().scans_rejected, 1U);
    EXPECT_GT(sm.stats().points_nonfinite, 1000U);
    EXPECT_EQ(sm.stats().resets[static_cast<int>(plumb::smoother::SmootherReset::kImuGap)], 1U);
}

// The truth's world velocity (central difference of the analytic position).
Eigen::Vector3d true_vel(const Trajectory& tr, double t) {
    const double h = 1e-4;
    return (tr.pos(t + h) - tr.pos(t - h)) / (2.0 * h);
}

// A divergence reset on a moving platform restarts from the velocity the LiDAR measured, not
// from rest (a restart at v = 0 while moving diverged again: 98 resets in a row on a simulated
// vehicle drive). At 3 s a 0.04 s burst of 2000 m/s^2 on the accelerometer's x axis (inside
// the sensor range, so accepted) takes the window's velocity past LIO-SAM's 30 m/s.
TEST(Smoother, ResetRestartsFromTheMeasuredVelocityNotFromRest) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kFixG;
    ec.max_scan_points = 10000;
    Smoother sm(ec, SmootherConfig{});
    Trajectory tr;
    std::mt19937 rng(11);
    UpdateResult r;
    int resets = 0;
    double worst_restart_err = 0.0, slowest_truth = 1e9;
    const auto burst = [](double t, ImuSample* s) {
        if (t >= 3.0 && t < 3.04) s->acc_mps2.x() += 2000.0;
    };
    drive(sm, tr, &rng, 6.0, burst, [&](double) {
        while (sm.poll(&r)) {
            if (!r.reset) continue;
            ++resets;
            const Eigen::Vector3d v_true = true_vel(tr, r.stamp_s);
            worst_restart_err =
                std::max(worst_restart_err, (sm.state().vel_world_mps - v_true).norm());
            slowest_truth = std::min(slowest_truth, v_true.norm());
        }
    });
    std::printf("%d resets; restart velocity error at most %.3f m/s (truth at least %.2f m/s)\n",
                resets, worst_restart_err, slowest_truth);
    ASSERT_GE(resets, 1);
    EXPECT_GT(slowest_truth, 1.0);  // the platform moves at every reset: v = 0 would be off by it
    // The restart velocity is the registrations' finite difference over 0.15-0.35 s before the
    // burst, so it lags the truth's acceleration (at most 1.9 m/s^2 here) by up to ~0.3 m/s.
    EXPECT_LT(worst_restart_err, 0.5);
}

// A start in motion (the initialiser gives up waiting for rest after 1 s, at ~1.7 m/s): the
// moving-start anchor (the filter's: sigma 10 m/s on v, 0.01 m/s^2 on b_a) lets the first
// keyframes find the velocity instead of putting the error into b_a; no reset, bounded error.
// The speed is compared: the world is tilted by the accelerating window's ~10 deg tilt error,
// which a velocity vector would show.
TEST(Smoother, MovingStartFindsItsVelocityWithoutReset) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kFixG;
    ec.max_scan_points = 10000;
    ec.init.give_up_s = 1.0;
    Smoother sm(ec, SmootherConfig{});
    Trajectory tr;
    tr.t0 = 0.0;  // accelerating from the first sample
    std::mt19937 rng(13);
    UpdateResult r;
    double last_vel_err = 1e9, max_ba = 0.0;
    drive(sm, tr, &rng, 5.0, [&](double) {
        while (sm.poll(&r)) {
            if (r.status != plumb::core::ScanStatus::kCorrected) continue;
            last_vel_err =
                std::abs(sm.state().vel_world_mps.norm() - true_vel(tr, r.stamp_s).norm());
            max_ba = std::max(max_ba, sm.state().bias_acc_mps2.norm());
        }
    });
    ASSERT_TRUE(sm.initialized());
    EXPECT_EQ(sm.init_report().state, plumb::core::InitState::kReadyGaveUp);
    std::printf("speed error at the end %.3f m/s, |b_a| at most %.3f m/s^2\n", last_vel_err,
                max_ba);
    EXPECT_EQ(sm.resets(), 0U);
    // The accelerating window leaves a ~10 deg tilt error that fixed g keeps as a model error
    // (1.7 m/s^2 of gravity seen as horizontal), which bounds the speed's accuracy here.
    EXPECT_LT(last_vel_err, 1.0);
    EXPECT_LT(max_ba, 0.3);
}

// Memory and allocations stay bounded on a longer drive: the window holds its size, and the
// allocations per keyframe (Ceres builds its problem per solve, the factors are new objects)
// do not grow with the drive's length.
TEST(Smoother, AllocationsPerKeyframeDoNotGrowWithTheDrive) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kOnline;
    ec.max_scan_points = 10000;
    SmootherConfig sc;
    sc.window_keyframes = 5;
    sc.keyframe_dist_m = 0.3;
    Smoother sm(ec, sc);
    Trajectory tr;
    std::mt19937 rng(9);
    UpdateResult r;
    std::vector<double> per_keyframe;
    std::size_t max_scan_allocs = 0;
    drive(sm, tr, &rng, 9.0, [&](double) {
        for (;;) {
            const std::uint64_t kf = sm.stats().keyframes;
            const std::size_t a0 = plumb::test_support::g_allocations.load();
            if (!sm.poll(&r)) break;
            const std::size_t n = plumb::test_support::g_allocations.load() - a0;
            if (sm.stats().keyframes != kf) per_keyframe.push_back(static_cast<double>(n));
            max_scan_allocs = std::max(max_scan_allocs, n);
        }
        EXPECT_LE(sm.window_size(), 5);
    });
    ASSERT_GE(per_keyframe.size(), 18U);
    const std::size_t third = per_keyframe.size() / 3;
    double mid = 0.0, last = 0.0;
    for (std::size_t i = third; i < 2 * third; ++i) mid += per_keyframe[i];
    for (std::size_t i = per_keyframe.size() - third; i < per_keyframe.size(); ++i) {
        last += per_keyframe[i];
    }
    std::printf("allocations per keyframe: middle third %.0f, last third %.0f; max per scan %zu\n",
                mid / third, last / third, max_scan_allocs);
    EXPECT_GT(mid, 0.0);  // the counter sees the solver's allocations
    EXPECT_LT(last, 1.5 * mid);
    EXPECT_EQ(sm.resets(), 0U);
}

// The study's gravity-direction factor in the smoother: applied at each keyframe against the same
// AHRS as the filter's, its residual angle (degrees) small after the solve, the drive still
// bounded, for a layout with and one without online gravity.
TEST(Smoother, DirectionFactorIsAppliedAndItsResidualLoggedInDegrees) {
    for (LayoutId layout : {LayoutId::kOnline, LayoutId::kFixG}) {
        EstimatorConfig ec;
        ec.layout = layout;
        ec.max_scan_points = 10000;
        ec.direction_factor.enabled = true;
        ec.direction_factor.sigma_deg = 2.0;
        SmootherConfig sc;
        sc.window_keyframes = 5;
        sc.keyframe_dist_m = 0.5;
        Smoother sm(ec, sc);
        Trajectory tr;
        std::mt19937 rng(7);
        UpdateResult r;
        int applied = 0;
        double max_deg = 0.0;
        double sq = 0.0;
        int corrected = 0;
        drive(sm, tr, &rng, 5.0, [&](double) {
            while (sm.poll(&r)) {
                if (r.status == plumb::core::ScanStatus::kCorrected) {
                    ++corrected;
                    sq += (sm.state().pos_world_m - tr.pos(r.stamp_s)).squaredNorm();
                }
                if (r.direction_applied) {
                    ++applied;
                    ASSERT_TRUE(std::isfinite(r.direction_residual_after_deg));
                    max_deg = std::max(max_deg, r.direction_residual_after_deg);
                }
            }
        });
        const double ate = std::sqrt(sq / std::max(1, corrected));
        std::printf(
            "direction factor, layout %d: %d keyframes with it, max residual %.3f deg, "
            "ATE %.4f m\n",
            static_cast<int>(layout), applied, max_deg, ate);
        EXPECT_GE(applied, 7);
        EXPECT_LT(max_deg, 1.0);
        EXPECT_GT(max_deg, 0.0);
        EXPECT_EQ(sm.resets(), 0U);
        EXPECT_LT(ate, 0.10);
    }
}

// Two runs over the same input give bit-identical states (design.md section 11), as long as
// the solver's wall-clock limit does not bind: it is lifted here so a loaded machine cannot cut
// an iteration short in one run only.
TEST(Smoother, ReplaysAreBitIdenticalWhenTheTimeLimitDoesNotBind) {
    SmootherConfig sc;
    sc.window_keyframes = 4;
    sc.keyframe_dist_m = 0.5;
    sc.max_solve_time_s = 100.0;
    std::vector<Eigen::Vector3d> runs[2];
    for (auto& positions : runs) {
        EstimatorConfig ec;
        ec.layout = LayoutId::kOnline;
        ec.max_scan_points = 10000;
        Smoother sm(ec, sc);
        Trajectory tr;
        std::mt19937 rng(21);
        UpdateResult r;
        drive(sm, tr, &rng, 4.0, [&](double) {
            while (sm.poll(&r)) positions.push_back(sm.state().pos_world_m);
        });
        EXPECT_GE(sm.stats().marginalisations, 1U);
    }
    ASSERT_EQ(runs[0].size(), runs[1].size());
    ASSERT_GE(runs[0].size(), 25U);
    for (std::size_t i = 0; i < runs[0].size(); ++i) {
        EXPECT_EQ(runs[0][i], runs[1][i]) << "scan " << i;
    }
}

// The IMU-rate output between scans: the newest estimate propagated through every sample that
// came after it, at the newest sample's stamp, close to the truth there.
TEST(Smoother, ImuRateOutputFollowsTheTruthBetweenScans) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kFixG;
    ec.max_scan_points = 10000;
    Smoother sm(ec, SmootherConfig{});
    Trajectory tr;
    std::mt19937 rng(13);
    UpdateResult r;
    int checked = 0;
    double max_err = 0.0;
    drive(sm, tr, &rng, 4.0, [&](double t) {
        while (sm.poll(&r)) {
        }
        if (sm.initialized() && t > 2.0) {
            EXPECT_DOUBLE_EQ(sm.imu_state_stamp_s(), t);
            max_err = std::max(max_err, (sm.imu_state().pos_world_m - tr.pos(t)).norm());
            ++checked;
        }
    });
    EXPECT_GT(checked, 300);
    EXPECT_LT(max_err, 0.15) << max_err;
}

TEST(Smoother, RefusesTheImuFreeLayout) {
    EstimatorConfig ec;
    ec.layout = LayoutId::kLidarOnly;
    EXPECT_THROW(Smoother(ec, SmootherConfig{}), std::invalid_argument);
    ec.layout = LayoutId::kFixG;
    SmootherConfig sc;
    sc.window_keyframes = 1;
    EXPECT_THROW(Smoother(ec, sc), std::invalid_argument);
}

}  // namespace
