// The matched 23D -> 21D switch inside the Estimator on the synthetic rig: a switched and an
// online run are bit-identical before the switch, g is bit-exact after it, the dimension is 21,
// the conditioned covariance stays SPD, the event carries the numbers of the conditioning, each
// trigger fires where it should, a refused switch is an event, and nothing allocates.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <functional>

#include "common/counting_new.hpp"
#include "core/synthetic_rig.hpp"
#include "plumb/core/estimator.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

using testing::rig_config;
using testing::SyntheticRig;
constexpr double kT0 = 1.7e9;  // absolute epoch, as real stamps are

struct Stream {
    std::vector<Scan> scans;
    std::vector<ImuSample> imu;
};

const Stream& stream() {
    static const Stream s = [] {
        Stream out;
        SyntheticRig imu_rig(42);
        SyntheticRig scan_rig(43);
        for (int k = 0; k < 140; ++k) {
            out.scans.push_back(scan_rig.scan(0.1 * k));
            out.scans.back().start_stamp_s += kT0;
        }
        for (int i = 0; i <= 14 * 200 + 40; ++i) {
            out.imu.push_back(imu_rig.imu(0.005 * i));
            out.imu.back().stamp_s += kT0;
        }
        return out;
    }();
    return s;
}

struct Step {
    UpdateResult r;
    NavState x;
    Eigen::Matrix<double, 23, 23> p;
};

struct RunLog {
    std::vector<Step> steps;
    long allocations_after_warmup = -1;
    std::vector<SwitchEvent> switches;
};

// Feeds the rig's stream; `keep_scan(k)` false drops scan k (a LiDAR dropout).
RunLog run(const EstimatorConfig& config, const HealthConfig& health,
           const std::function<bool(int)>& keep_scan = nullptr) {
    const Stream& s = stream();
    Estimator est(config, health);
    RunLog out;
    out.steps.reserve(s.scans.size());
    std::size_t next_imu = 0;
    UpdateResult r;
    for (int k = 0; k < static_cast<int>(s.scans.size()); ++k) {
        const Scan& scan = s.scans[static_cast<std::size_t>(k)];
        if (k == 30) g_allocations.store(0);
        while (next_imu < s.imu.size() && s.imu[next_imu].stamp_s <= scan.end_stamp_s() + 0.006) {
            est.add_imu(s.imu[next_imu++]);
        }
        if (keep_scan && !keep_scan(k)) continue;
        est.add_scan(scan);
        while (est.poll(&r)) {
            // Copying into the reserved vector allocates nothing.
            out.steps.push_back(Step{r, est.state(), est.covariance_full()});
        }
    }
    out.allocations_after_warmup = static_cast<long>(g_allocations.load());
    for (const SwitchEvent& e : est.switch_events()) out.switches.push_back(e);
    return out;
}

int first_switched(const RunLog& r) {
    for (std::size_t i = 0; i < r.steps.size(); ++i) {
        if (r.steps[i].r.switched) return static_cast<int>(i);
    }
    return -1;
}

bool bit_identical(const Step& a, const Step& b) {
    return a.x.pos_world_m == b.x.pos_world_m && a.x.R_world_imu == b.x.R_world_imu &&
           a.x.vel_world_mps == b.x.vel_world_mps && a.x.bias_acc_mps2 == b.x.bias_acc_mps2 &&
           a.x.bias_gyr_radps == b.x.bias_gyr_radps &&
           a.x.gravity_world_mps2 == b.x.gravity_world_mps2 && a.p == b.p &&
           a.r.effective_points == b.r.effective_points && a.r.iterations == b.r.iterations;
}

// SPD check of the retained blocks of a full-order covariance.
bool spd(const Eigen::Matrix<double, 23, 23>& full, int dim) {
    if (dim == 21) {
        const Eigen::Matrix<double, 21, 21> p = full.topLeftCorner<21, 21>();
        return p.allFinite() &&
               Eigen::LLT<Eigen::Matrix<double, 21, 21>>(p).info() == Eigen::Success;
    }
    return full.allFinite() &&
           Eigen::LLT<Eigen::Matrix<double, 23, 23>>(full).info() == Eigen::Success;
}

class MatchedSwitch : public ::testing::TestWithParam<ConditioningMode> {};

TEST_P(MatchedSwitch, SameHistoryThenGravityFixedAndCovarianceConditioned) {
    const EstimatorConfig config = rig_config(LayoutId::kOnline);
    const RunLog online = run(config, HealthConfig{});
    HealthConfig h;
    h.switch_trigger = "at_time_s";
    h.switch_at_time_s = 8.0;
    h.switch_conditioning = std::string(conditioning_name(GetParam()));
    const RunLog switched = run(config, h);
    ASSERT_EQ(online.steps.size(), switched.steps.size());
    const int k = first_switched(switched);
    ASSERT_GT(k, 50);
    // The frame of the switch is the first that starts at or after 8 s after the first IMU
    // sample (stream().imu[0] is at kT0): the scan starting at kT0 + 8.0.
    EXPECT_NEAR(switched.steps[static_cast<std::size_t>(k)].r.stamp_s - kT0, 8.1, 1e-3);
    for (int i = 0; i < k; ++i) {
        ASSERT_TRUE(bit_identical(online.steps[static_cast<std::size_t>(i)],
                                  switched.steps[static_cast<std::size_t>(i)]))
            << "scan " << i;
        EXPECT_EQ(switched.steps[static_cast<std::size_t>(i)].r.dim, 23);
    }
    const Step& before = switched.steps[static_cast<std::size_t>(k - 1)];
    ASSERT_EQ(switched.switches.size(), 1U);
    const SwitchEvent& e = switched.switches[0];
    EXPECT_TRUE(e.accepted);
    EXPECT_EQ(e.cause, SwitchCause::kAtTime);
    EXPECT_EQ(e.mode, GetParam());
    EXPECT_EQ(e.layout_before, LayoutId::kOnline);
    EXPECT_EQ(e.layout_after, LayoutId::kFixG);
    EXPECT_NEAR(e.since_start_s, 8.0, 1e-6);
    EXPECT_EQ(e.gravity_mps2, before.x.gravity_world_mps2);
    // The event's numbers are those of the covariance the online run had at that moment.
    const Eigen::Matrix<double, 23, 23>& p = before.p;
    EXPECT_EQ(e.p_gg, (p.block<2, 2>(21, 21)));
    EXPECT_NEAR(e.cross_norm_f, (p.block<21, 2>(0, 21).norm()), 1e-15);
    EXPECT_GT(e.cross_norm_f, 0.0);
    Eigen::Matrix<double, 21, 21> ref = p.topLeftCorner<21, 21>();
    if (GetParam() == ConditioningMode::kConditioned) {
        ref -= p.block<21, 2>(0, 21) * p.block<2, 2>(21, 21).inverse() * p.block<2, 21>(21, 0);
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 21, 21>> eig(ref);
    EXPECT_NEAR(e.min_eigenvalue, eig.eigenvalues()(0), 1e-9 * eig.eigenvalues()(0));
    EXPECT_GT(e.min_eigenvalue, 0.0);
    EXPECT_LT(e.gap_s, 0.05);  // continuous correction: the gap is the frame spacing or less

    int corrected_after = 0;
    for (std::size_t i = static_cast<std::size_t>(k); i < switched.steps.size(); ++i) {
        const Step& s = switched.steps[i];
        EXPECT_EQ(s.r.dim, 21);
        EXPECT_EQ(s.x.gravity_world_mps2, e.gravity_mps2) << "g moved at scan " << i;
        EXPECT_TRUE(spd(s.p, 21)) << "scan " << i;
        EXPECT_EQ((s.p.block<2, 23>(21, 0).norm()), 0.0);
        EXPECT_TRUE(s.r.health_bits & kHealthSwitched);
        EXPECT_FALSE(s.r.reset);
        if (s.r.status == ScanStatus::kCorrected) ++corrected_after;
    }
    EXPECT_EQ(corrected_after, static_cast<int>(switched.steps.size()) - k);
    // The online run's g keeps moving after that point: the switch is not a no-op.
    EXPECT_NE(online.steps.back().x.gravity_world_mps2, e.gravity_mps2);
    // Same history, same geometry: the two runs stay close.
    EXPECT_LT((online.steps.back().x.pos_world_m - switched.steps.back().x.pos_world_m).norm(),
              0.05);
    EXPECT_EQ(switched.allocations_after_warmup, 0) << "the switch allocated";
}

INSTANTIATE_TEST_SUITE_P(Modes, MatchedSwitch,
                         ::testing::Values(ConditioningMode::kConditioned,
                                           ConditioningMode::kMarginal),
                         [](const auto& p) { return std::string(conditioning_name(p.param)); });

TEST(SwitchTrigger, FirstCorrectionGapFiresOnTheFrameAfterADropout) {
    HealthConfig h;
    h.switch_trigger = "first_correction_gap_s";
    h.switch_gap_s = 1.0;
    // Scans 60..74 (6.0 s .. 7.5 s) never arrive: a 1.5 s gap; a 0.5 s one before does not fire.
    const RunLog r = run(rig_config(LayoutId::kOnline), h,
                         [](int k) { return !(k >= 40 && k < 45) && !(k >= 60 && k < 75); });
    ASSERT_EQ(r.switches.size(), 1U);
    const SwitchEvent& e = r.switches[0];
    EXPECT_TRUE(e.accepted);
    EXPECT_EQ(e.cause, SwitchCause::kCorrectionGap);
    EXPECT_NEAR(e.stamp_s - kT0, 7.5, 1e-6);
    EXPECT_NEAR(e.gap_s, 7.5 - 6.0 + 0.1 - 0.1 * 359 / 360, 0.01);
    const int k = first_switched(r);
    ASSERT_GE(k, 0);
    EXPECT_NEAR(r.steps[static_cast<std::size_t>(k)].r.stamp_s - kT0, 7.6, 1e-3);  // scan end
    // The accounting saw the gap as the interval of that frame's correction.
    EXPECT_GT(r.steps[static_cast<std::size_t>(k)].r.gap_s, 1.5);
    EXPECT_EQ(r.steps.back().r.dim, 21);
}

TEST(SwitchTrigger, GravityConvergedWaitsForTheDuration) {
    HealthConfig h;
    h.switch_trigger = "gravity_converged";
    h.switch_gravity_sigma_deg = 5.0;  // met from the first frame on (init sigma ~0.18 deg)
    h.switch_gravity_duration_s = 3.0;
    const RunLog r = run(rig_config(LayoutId::kOnline), h);
    ASSERT_EQ(r.switches.size(), 1U);
    EXPECT_EQ(r.switches[0].cause, SwitchCause::kGravityConverged);
    // First frame at 1.0 s (the init window), so the switch comes 3 s later.
    EXPECT_NEAR(r.switches[0].stamp_s - r.steps.front().r.stamp_s + 0.1, 3.0, 0.1 + 1e-6);
    HealthConfig never = h;
    never.switch_gravity_sigma_deg = 1e-6;  // never reached
    EXPECT_TRUE(run(rig_config(LayoutId::kOnline), never).switches.empty());
}

TEST(SwitchTrigger, NoExtAndFixBaLayoutsSwitchToTheirFixedGravityPartner) {
    HealthConfig h;
    h.switch_trigger = "at_time_s";
    h.switch_at_time_s = 4.0;
    for (auto [from, to] : {std::pair{LayoutId::kOnlineNoExt, LayoutId::kFixGNoExt},
                            std::pair{LayoutId::kFixBa, LayoutId::kFixGBa}}) {
        const RunLog r = run(rig_config(from), h);
        ASSERT_EQ(r.switches.size(), 1U);
        EXPECT_TRUE(r.switches[0].accepted);
        EXPECT_EQ(r.switches[0].layout_after, to);
        EXPECT_EQ(r.steps.back().r.dim, layout_dim(to));
        EXPECT_EQ(r.steps.back().x.gravity_world_mps2, r.switches[0].gravity_mps2);
    }
}

TEST(SwitchTrigger, ALayoutWithoutGravityRefusesAndKeepsRunning) {
    HealthConfig h;
    h.switch_trigger = "at_time_s";
    h.switch_at_time_s = 4.0;
    const RunLog r = run(rig_config(LayoutId::kFixG), h);
    ASSERT_EQ(r.switches.size(), 1U);
    EXPECT_FALSE(r.switches[0].accepted);
    EXPECT_STREQ(r.switches[0].refusal, "the layout does not estimate gravity");
    EXPECT_EQ(r.switches[0].layout_after, LayoutId::kFixG);
    const Step& last = r.steps.back();
    EXPECT_EQ(last.r.status, ScanStatus::kCorrected);
    EXPECT_TRUE(last.r.health_bits & kHealthSwitchRefused);
    EXPECT_FALSE(last.r.health_bits & kHealthSwitched);
    EXPECT_EQ(last.r.health_level, HealthLevel::kWarn);
}

TEST(SwitchTrigger, UnknownChoiceIsRefusedAtConstruction) {
    HealthConfig h;
    h.switch_trigger = "sometimes";
    EXPECT_THROW(Estimator(rig_config(LayoutId::kOnline), h), std::invalid_argument);
    h.switch_trigger = "never";
    h.switch_conditioning = "schur";
    EXPECT_THROW(Estimator(rig_config(LayoutId::kOnline), h), std::invalid_argument);
}

}  // namespace
}  // namespace plumb::core
