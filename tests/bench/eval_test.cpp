#include "plumb/bench/eval.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/bench/json.hpp"
#include "support/bench_cli.hpp"

namespace plumb::bench {
namespace {

using io::StampedPose;
using io::Trajectory;

const std::string kTestdata = PLUMB_SHARED_TESTDATA;
const std::string kTrajectories = kTestdata + "/trajectories/";

bool testdata_present() { return std::filesystem::is_directory(kTrajectories); }

// The README table of ../shared/testdata/trajectories (evo 1.36.5 and TUM evaluate_ate.py,
// nearest association within 0.01 s, rigid fit on all pairs), printed to 6 decimals.
struct Reference {
    const char* gt;
    const char* est;
    std::size_t pairs;
    double rmse_m;
    double mean_m;
    double max_m;
};
constexpr Reference kReferences[] = {
    {"freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt", 785, 0.013470, 0.012024,
     0.034760},
    {"fr2_desk_groundtruth.txt", "fr2_desk_ORB.txt", 2174, 0.008119, 0.007492, 0.024300},
};
// Half a unit in the table's last printed digit.
constexpr double kTableTolerance_m = 0.5e-6 + 1e-12;

EvalOptions evo_options() {
    EvalOptions o;
    o.association = AssociationMode::kNearest;
    o.alignment = AlignmentMode::kAll;
    o.max_diff_s = 0.01;
    return o;
}

Trajectory load(const std::string& name) {
    auto t = io::read_trajectory(kTrajectories + name, io::TrajectoryFormat::kTum);
    EXPECT_TRUE(t.ok()) << t.error();
    return t.ok() ? *t : Trajectory{};
}

TEST(Eval, ReproducesTheTumAndEvoTable) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    for (const Reference& ref : kReferences) {
        const EvalResult r = evaluate(load(ref.gt), load(ref.est), evo_options());
        ASSERT_TRUE(r.ok()) << r.message;
        EXPECT_EQ(r.pairs, ref.pairs) << ref.gt;
        EXPECT_EQ(r.align_poses, ref.pairs);
        EXPECT_NEAR(r.ate_rmse_m, ref.rmse_m, kTableTolerance_m) << ref.gt;
        EXPECT_NEAR(r.ate_mean_m, ref.mean_m, kTableTolerance_m) << ref.gt;
        EXPECT_NEAR(r.ate_max_m, ref.max_m, kTableTolerance_m) << ref.gt;
        EXPECT_LE(r.ate_mean_m, r.ate_rmse_m);
        EXPECT_LE(r.ate_median_m, r.ate_max_m);
        EXPECT_LE(r.rmse_z_m, r.ate_rmse_m);
    }
}

// An independent implementation of the TUM tools' algorithm (associate.py's greedy one-to-one
// pairing, then the SVD fit of evaluate_ate.py) in numpy, printing full precision, so the
// comparison can be far tighter than the table's six decimals.
constexpr const char* kReferenceScript = R"PY(
import sys
import numpy as np
def load(path):
    rows = []
    for line in open(path):
        line = line.strip()
        if line and not line.startswith('#'):
            rows.append([float(v) for v in line.replace(',', ' ').split()])
    return np.array(rows)
gt, est = load(sys.argv[1]), load(sys.argv[2])
g = gt[:, 0]
cand = []
for j, b in enumerate(est[:, 0]):
    for i in range(np.searchsorted(g, b - 0.01), np.searchsorted(g, b + 0.01, 'right')):
        if abs(g[i] - b) < 0.01:
            cand.append((abs(g[i] - b), i, j))
cand.sort()
used_gt, used_est, pairs = set(), set(), []
for d, i, j in cand:
    if i not in used_gt and j not in used_est:
        used_gt.add(i); used_est.add(j); pairs.append((i, j))
pairs.sort()
y = gt[[p[0] for p in pairs], 1:4].T
x = est[[p[1] for p in pairs], 1:4].T
mx, my = x.mean(1, keepdims=True), y.mean(1, keepdims=True)
u, s, vt = np.linalg.svd((y - my) @ (x - mx).T)
S = np.eye(3)
if np.linalg.det(u) * np.linalg.det(vt) < 0: S[2, 2] = -1
R = u @ S @ vt
e = R @ x + (my - R @ mx) - y
n = np.linalg.norm(e, axis=0)
print(len(pairs), repr(float(np.sqrt((n ** 2).mean()))), repr(float(n.mean())),
      repr(float(n.max())), repr(float(np.sqrt((e[2] ** 2).mean()))))
)PY";

TEST(Eval, MatchesIndependentNumpyReferenceToFullPrecision) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    if (std::system((std::string(PLUMB_PYTHON) + " -c 'import numpy' 2>/dev/null").c_str()) != 0) {
        GTEST_SKIP() << PLUMB_PYTHON << " with numpy is not available";
    }
    const std::string script = (std::filesystem::temp_directory_path() /
                                ("plumb_eval_reference_" + std::to_string(::getpid()) + ".py"))
                                   .string();
    std::ofstream(script) << kReferenceScript;
    for (const Reference& ref : kReferences) {
        const std::string command = std::string(PLUMB_PYTHON) + " " + script + " " + kTrajectories +
                                    ref.gt + " " + kTrajectories + ref.est;
        std::FILE* pipe = popen(command.c_str(), "r");
        ASSERT_NE(pipe, nullptr);
        std::size_t pairs = 0;
        double rmse = 0.0, mean = 0.0, max = 0.0, rmse_z = 0.0;
        const int got =
            std::fscanf(pipe, "%zu %lf %lf %lf %lf", &pairs, &rmse, &mean, &max, &rmse_z);
        pclose(pipe);
        ASSERT_EQ(got, 5) << command;
        const EvalResult r = evaluate(load(ref.gt), load(ref.est), evo_options());
        ASSERT_TRUE(r.ok()) << r.message;
        EXPECT_EQ(r.pairs, pairs);
        // The brief asks for 1e-6 relative; both sides are double SVD fits and agree far closer.
        EXPECT_NEAR(r.ate_rmse_m, rmse, 1e-9 * rmse) << ref.gt;
        EXPECT_NEAR(r.ate_mean_m, mean, 1e-9 * mean) << ref.gt;
        EXPECT_NEAR(r.ate_max_m, max, 1e-9 * max) << ref.gt;
        EXPECT_NEAR(r.rmse_z_m, rmse_z, 1e-9 * rmse_z) << ref.gt;
    }
    std::remove(script.c_str());
}

// A smooth 3-D path: a rising helix, 20 Hz, with the body yawing along it.
Trajectory helix(std::size_t n, double dt_s = 0.05) {
    Trajectory t;
    for (std::size_t i = 0; i < n; ++i) {
        const double s = static_cast<double>(i) * dt_s;
        StampedPose p;
        p.stamp_s = 100.0 + s;
        p.pos_m = Eigen::Vector3d(8.0 * std::cos(0.3 * s), 5.0 * std::sin(0.3 * s), 0.2 * s);
        p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * s, Eigen::Vector3d::UnitZ()));
        t.push_back(p);
    }
    return t;
}

RigidTransform known_transform() {
    RigidTransform T;
    T.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
    T.t = Eigen::Vector3d(5.0, -3.0, 2.0);
    return T;
}

// The estimate in its own frame: est = T^-1 * gt, so T_gt_est = T.
Trajectory in_estimate_frame(const Trajectory& gt, const RigidTransform& T_gt_est, double sigma_m,
                             unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, sigma_m);
    Trajectory est = gt;
    const Eigen::Quaterniond q_est_gt(T_gt_est.R.transpose());
    for (StampedPose& p : est) {
        p.pos_m = T_gt_est.R.transpose() * (p.pos_m - T_gt_est.t);
        if (sigma_m > 0.0) p.pos_m += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        p.q = q_est_gt * p.q;
    }
    return est;
}

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return Eigen::AngleAxisd(a.transpose() * b).angle();
}

TEST(Eval, RecoversAKnownRigidTransformExactly) {
    const Trajectory gt = helix(400);
    const RigidTransform T = known_transform();
    EvalOptions o;
    o.alignment = AlignmentMode::kAll;
    const EvalResult r = evaluate(gt, in_estimate_frame(gt, T, 0.0, 1), o);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.pairs, 400U);
    EXPECT_LT(rotation_angle(r.T_gt_est.R, T.R), 1e-12);
    EXPECT_LT((r.T_gt_est.t - T.t).norm(), 1e-11);
    EXPECT_LT(r.ate_rmse_m, 1e-11);
    EXPECT_NEAR(r.T_gt_est.R.determinant(), 1.0, 1e-12);
}

TEST(Eval, RecoversAKnownRigidTransformUnderNoise) {
    const Trajectory gt = helix(2000);
    const RigidTransform T = known_transform();
    constexpr double kSigma_m = 0.02;
    EvalOptions o;
    o.alignment = AlignmentMode::kAll;
    const EvalResult r = evaluate(gt, in_estimate_frame(gt, T, kSigma_m, 42), o);
    ASSERT_TRUE(r.ok()) << r.message;
    // 2000 points over a ~16 m wide helix: the fit is good to a few milliradians/millimetres.
    EXPECT_LT(rotation_angle(r.T_gt_est.R, T.R), 2e-3);
    EXPECT_LT((r.T_gt_est.t - T.t).norm(), 5e-3);
    // Isotropic noise: the residual RMSE is sigma * sqrt(3) (less the 6 fitted dof).
    EXPECT_NEAR(r.ate_rmse_m, kSigma_m * std::sqrt(3.0), 0.05 * kSigma_m * std::sqrt(3.0));
    // One axis of it.
    EXPECT_NEAR(r.rmse_z_m, kSigma_m, 0.08 * kSigma_m);
}

TEST(Eval, UmeyamaNeverReturnsAReflection) {
    // Coplanar points: the cross-covariance is rank 2 and the unconstrained SVD solution may be
    // a reflection; the fix must give the proper rotation.
    std::vector<Eigen::Vector3d> src;
    for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 4; ++j) src.emplace_back(1.0 * i, 0.5 * j + 0.1 * i * i, 0.0);
    }
    for (double angle : {0.4, 2.0, 3.1}) {
        const Eigen::Matrix3d R =
            Eigen::AngleAxisd(angle, Eigen::Vector3d(1.0, 1.0, 0.2).normalized())
                .toRotationMatrix();
        const Eigen::Vector3d t(-1.0, 4.0, 0.5);
        std::vector<Eigen::Vector3d> dst;
        for (const auto& p : src) dst.push_back(R * p + t);
        const RigidTransform T = umeyama_rigid(src, dst, src.size());
        EXPECT_NEAR(T.R.determinant(), 1.0, 1e-12) << angle;
        EXPECT_LT(rotation_angle(T.R, R), 1e-10) << angle;
        EXPECT_LT((T.t - t).norm(), 1e-10) << angle;
    }
    // A mirrored point set has no rotation onto it; the result is still a rotation.
    std::vector<Eigen::Vector3d> cloud = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
    std::vector<Eigen::Vector3d> flipped;
    for (const auto& p : cloud) flipped.emplace_back(p.x(), p.y(), -p.z());
    EXPECT_NEAR(umeyama_rigid(cloud, flipped, cloud.size()).R.determinant(), 1.0, 1e-12);
}

TEST(Eval, UmeyamaAgreesWithEigen) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-10.0, 10.0);
    std::vector<Eigen::Vector3d> src;
    std::vector<Eigen::Vector3d> dst;
    Eigen::Matrix3Xd a(3, 50);
    Eigen::Matrix3Xd b(3, 50);
    const RigidTransform T = known_transform();
    for (int i = 0; i < 50; ++i) {
        src.emplace_back(u(rng), u(rng), u(rng));
        dst.push_back(T.apply(src.back()) + 0.1 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
        a.col(i) = src.back();
        b.col(i) = dst.back();
    }
    const Eigen::Matrix4d eigen = Eigen::umeyama(a, b, false);
    const RigidTransform ours = umeyama_rigid(src, dst, src.size());
    EXPECT_LT((ours.R - eigen.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((ours.t - eigen.topRightCorner<3, 1>()).cwiseAbs().maxCoeff(), 1e-12);
}

// A straight line along x at speed v, stamps every dt; values chosen exactly representable so
// the crossing indices are exact.
Trajectory line(std::size_t n, double dt_s, double step_m) {
    Trajectory t;
    for (std::size_t i = 0; i < n; ++i) {
        StampedPose p;
        p.stamp_s = 50.0 + dt_s * static_cast<double>(i);
        p.pos_m = Eigen::Vector3d(step_m * static_cast<double>(i), 0.0, 0.0);
        t.push_back(p);
    }
    return t;
}

TEST(Eval, PrefixEndsAtTheLaterOfTimeAndLength) {
    // Slow: 10 s at index 80, 30 m at index 480 -> length decides.
    EXPECT_EQ(prefix_pose_count(line(1000, 0.125, 0.0625), 10.0, 30.0, 10), 481U);
    // Fast: 30 m at index 30, 10 s at index 80 -> time decides.
    EXPECT_EQ(prefix_pose_count(line(1000, 0.125, 1.0), 10.0, 30.0, 10), 81U);
    // Both early (10 s at 5, 30 m at 2): at least 10 poses.
    EXPECT_EQ(prefix_pose_count(line(100, 2.0, 16.0), 10.0, 30.0, 10), 10U);
    // Never 30 m: the whole trajectory.
    EXPECT_EQ(prefix_pose_count(line(300, 0.125, 0.0625), 10.0, 30.0, 10), 300U);
    // Clamped to the count.
    EXPECT_EQ(prefix_pose_count(line(5, 2.0, 16.0), 10.0, 30.0, 10), 5U);
    EXPECT_EQ(prefix_pose_count(Trajectory{}, 10.0, 30.0, 10), 0U);
}

TEST(Eval, PrefixAlignmentFitsOnlyThePrefix) {
    // The estimate equals GT (in another frame) through the prefix and a little beyond, then
    // drifts sideways: a fit on the prefix leaves the start error-free and charges the drift to
    // the rest; a fit on all poses spreads the error over both.
    const Trajectory gt = helix(1000);  // about 2 m/s: 30 m is reached after 10 s
    const std::size_t prefix = prefix_pose_count(gt, 10.0, 30.0, 10);
    ASSERT_GT(prefix, 201U);  // 10 s is index 200: length decides
    ASSERT_LT(prefix, 500U);
    const RigidTransform T = known_transform();
    Trajectory est = in_estimate_frame(gt, T, 0.0, 1);
    const std::size_t drift_start = prefix + 20;
    for (std::size_t i = drift_start; i < est.size(); ++i) {
        const double d_m = 0.01 * static_cast<double>(i - drift_start);
        est[i].pos_m += T.R.transpose() * Eigen::Vector3d(0.0, 0.0, d_m);
    }
    EvalOptions o;  // defaults: interpolate, prefix
    const EvalResult fit_prefix = evaluate(gt, est, o);
    ASSERT_TRUE(fit_prefix.ok()) << fit_prefix.message;
    EXPECT_EQ(fit_prefix.pairs, 1000U);
    EXPECT_EQ(fit_prefix.align_poses, prefix);
    for (std::size_t i = 0; i <= drift_start; ++i) EXPECT_LT(fit_prefix.errors_m[i], 1e-9) << i;
    const double last_drift_m = 0.01 * static_cast<double>(999 - drift_start);
    EXPECT_NEAR(fit_prefix.errors_m[999], last_drift_m, 1e-9);
    EXPECT_NEAR(fit_prefix.ate_max_m, last_drift_m, 1e-9);
    EXPECT_LT(rotation_angle(fit_prefix.T_gt_est.R, T.R), 1e-10);

    o.alignment = AlignmentMode::kAll;
    const EvalResult fit_all = evaluate(gt, est, o);
    ASSERT_TRUE(fit_all.ok());
    EXPECT_EQ(fit_all.align_poses, 1000U);
    EXPECT_GT(fit_all.errors_m[0], 0.05);
    EXPECT_LT(fit_all.ate_rmse_m, fit_prefix.ate_rmse_m);
}

TEST(Eval, InterpolatesPositionLinearlyAndRotationBySlerp) {
    // GT at 10 Hz with constant velocity and constant yaw rate: both interpolants are exact.
    Trajectory gt;
    const Eigen::Vector3d v_mps(1.0, -2.0, 0.5);
    constexpr double kYawRate_radps = 0.8;
    for (int i = 0; i <= 50; ++i) {
        StampedPose p;
        p.stamp_s = 0.1 * i;
        p.pos_m = v_mps * p.stamp_s;
        p.q = Eigen::AngleAxisd(kYawRate_radps * p.stamp_s, Eigen::Vector3d::UnitZ());
        gt.push_back(p);
    }
    for (double stamp_s : {0.0, 0.03, 0.1, 1.2345, 4.99, 5.0}) {
        StampedPose out;
        ASSERT_TRUE(interpolate_pose(gt, stamp_s, 0.1, &out)) << stamp_s;
        EXPECT_DOUBLE_EQ(out.stamp_s, stamp_s);
        EXPECT_LT((out.pos_m - v_mps * stamp_s).norm(), 1e-12) << stamp_s;
        const Eigen::Quaterniond expected(
            Eigen::AngleAxisd(kYawRate_radps * stamp_s, Eigen::Vector3d::UnitZ()));
        EXPECT_LT(out.q.angularDistance(expected), 1e-12) << stamp_s;
    }
    StampedPose out;
    EXPECT_FALSE(interpolate_pose(gt, -0.01, 0.1, &out));  // before the span
    EXPECT_FALSE(interpolate_pose(gt, 5.01, 0.1, &out));   // after it
    // A gap wider than the bracket limit is not bridged.
    EXPECT_FALSE(interpolate_pose(gt, 0.05, 0.04, &out));
    EXPECT_TRUE(interpolate_pose(gt, 0.05, 0.05, &out));
}

TEST(Eval, InterpolatedAssociationSkipsStampsOutsideGt) {
    const Trajectory gt = line(101, 0.01, 0.01);  // 50.00 .. 51.00 s at 100 Hz
    Trajectory est;
    for (int i = -5; i < 120; ++i) {
        StampedPose p;
        p.stamp_s = 50.0 + 0.0101 * i;  // 33 Hz-ish offsets against the GT grid
        p.pos_m = Eigen::Vector3d(p.stamp_s - 50.0, 0.0, 0.0);
        est.push_back(p);
    }
    EvalOptions o;
    o.alignment = AlignmentMode::kNone;
    const EvalResult r = evaluate(gt, est, o);
    ASSERT_TRUE(r.ok()) << r.message;
    // Stamps in [50, 51]: i = 0 .. 99 (i = 99 -> 50.9999).
    EXPECT_EQ(r.pairs, 100U);
    EXPECT_EQ(r.unmatched_est, 25U);
    EXPECT_LT(r.ate_max_m, 1e-9);  // GT is linear in time, so interpolation is exact
    EXPECT_NEAR(r.duration_s, 0.0101 * 99, 1e-9);
}

TEST(Eval, NearestAssociationIsOneToOne) {
    const Trajectory gt = line(5, 1.0, 1.0);  // 50, 51, 52, 53, 54 s
    Trajectory est;
    for (double stamp_s : {50.004, 51.002, 51.006, 52.5, 53.0, 54.0}) {
        StampedPose p;
        p.stamp_s = stamp_s;
        est.push_back(p);
    }
    EvalOptions o;
    o.association = AssociationMode::kNearest;
    o.max_diff_s = 0.01;
    const AssociatedPoses pairs = associate(gt, est, o);
    // 51.002 wins GT 51 over 51.006; 52.5 is too far from any GT stamp.
    ASSERT_EQ(pairs.size(), 4U);
    EXPECT_DOUBLE_EQ(pairs.est[0].stamp_s, 50.004);
    EXPECT_DOUBLE_EQ(pairs.gt[0].stamp_s, 50.0);
    EXPECT_DOUBLE_EQ(pairs.est[1].stamp_s, 51.002);
    EXPECT_DOUBLE_EQ(pairs.gt[1].stamp_s, 51.0);
    EXPECT_DOUBLE_EQ(pairs.est[2].stamp_s, 53.0);
    EXPECT_DOUBLE_EQ(pairs.est[3].stamp_s, 54.0);
    EXPECT_DOUBLE_EQ(pairs.gt[3].stamp_s, 54.0);
}

TEST(Eval, IndexAssociationPairsByPosition) {
    const Trajectory gt = line(5, 1.0, 1.0);
    Trajectory est = line(7, 0.5, 1.0);  // other stamps: index pairing ignores them
    est[2].pos_m.y() = 0.3;
    EvalOptions o;
    o.association = AssociationMode::kIndex;
    o.alignment = AlignmentMode::kNone;
    const EvalResult r = evaluate(gt, est, o);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.pairs, 5U);
    EXPECT_EQ(r.unmatched_est, 2U);
    EXPECT_DOUBLE_EQ(r.ate_max_m, 0.3);
    EXPECT_DOUBLE_EQ(r.ate_median_m, 0.0);
    EXPECT_NEAR(r.ate_rmse_m, std::sqrt(0.09 / 5.0), 1e-15);
}

TEST(Eval, MetricsOnAKnownOffset) {
    // A constant offset (0.3, 0, 0.4) without alignment: every error is 0.5 m, z part 0.4 m.
    Trajectory gt;
    const Eigen::Vector3d corners[] = {{0, 0, 0}, {3, 0, 0}, {3, 4, 0}, {0, 4, 0}, {0, 0, 0}};
    for (int i = 0; i < 5; ++i) {
        StampedPose p;
        p.stamp_s = 10.0 + i;
        p.pos_m = corners[i];
        gt.push_back(p);
    }
    Trajectory est = gt;
    for (StampedPose& p : est) p.pos_m += Eigen::Vector3d(0.3, 0.0, 0.4);
    est[4].pos_m.z() += 0.2;  // 0.3, 0, 0.6 -> |e| = sqrt(0.45)
    EvalOptions o;
    o.alignment = AlignmentMode::kNone;
    const EvalResult r = evaluate(gt, est, o);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.align_poses, 0U);
    EXPECT_NEAR(r.ate_median_m, 0.5, 1e-15);
    EXPECT_NEAR(r.ate_max_m, std::sqrt(0.45), 1e-15);
    EXPECT_NEAR(r.ate_mean_m, (4 * 0.5 + std::sqrt(0.45)) / 5.0, 1e-15);
    EXPECT_NEAR(r.ate_rmse_m, std::sqrt((4 * 0.25 + 0.45) / 5.0), 1e-15);
    EXPECT_NEAR(r.rmse_z_m, std::sqrt((4 * 0.16 + 0.36) / 5.0), 1e-15);
    EXPECT_NEAR(r.gt_path_length_m, 14.0, 1e-12);
    EXPECT_NEAR(r.est_path_length_m, 3 + 4 + 3 + std::sqrt(16 + 0.04), 1e-12);
    EXPECT_DOUBLE_EQ(r.duration_s, 4.0);
    // Even count: the median is the mean of the middle two.
    est.pop_back();
    gt.pop_back();
    est[3].pos_m = gt[3].pos_m;  // errors 0.5, 0.5, 0.5, 0
    EXPECT_NEAR(evaluate(gt, est, o).ate_median_m, 0.5, 1e-15);
    est[2].pos_m = gt[2].pos_m;  // 0.5, 0.5, 0, 0
    EXPECT_NEAR(evaluate(gt, est, o).ate_median_m, 0.25, 1e-15);
}

TEST(Eval, TooFewPairsAndBadOptionsAreReported) {
    const Trajectory gt = line(100, 0.1, 0.1);
    Trajectory est = gt;
    for (StampedPose& p : est) p.stamp_s += 1000.0;  // another time base
    const EvalResult r = evaluate(gt, est, EvalOptions{});
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.status, EvalStatus::kTooFewPairs);
    EXPECT_EQ(r.pairs, 0U);
    EXPECT_EQ(r.unmatched_est, 100U);
    EXPECT_TRUE(std::isnan(r.ate_rmse_m));
    EXPECT_NE(r.message.find("only 0 associated poses (need 3)"), std::string::npos) << r.message;

    EXPECT_EQ(evaluate(Trajectory{}, Trajectory{}, EvalOptions{}).status, EvalStatus::kTooFewPairs);

    EvalOptions bad;
    bad.max_diff_s = -1.0;
    EXPECT_EQ(evaluate(gt, gt, bad).status, EvalStatus::kBadOptions);
    bad.max_diff_s = std::nan("");
    EXPECT_EQ(evaluate(gt, gt, bad).status, EvalStatus::kBadOptions);
}

TEST(Eval, ModeNames) {
    EXPECT_EQ(*parse_association_mode("index"), AssociationMode::kIndex);
    EXPECT_EQ(*parse_alignment_mode("none"), AlignmentMode::kNone);
    EXPECT_STREQ(to_string(AssociationMode::kInterpolate), "interpolate");
    EXPECT_STREQ(to_string(AlignmentMode::kPrefix), "prefix");
    EXPECT_FALSE(parse_association_mode("closest").ok());
    EXPECT_FALSE(parse_alignment_mode("sim3").ok());
}

// ---- `plumb eval` ----

using CommandRun = test::CliRun;

CommandRun run_eval(std::vector<std::string> args) {
    args.insert(args.begin(), "eval");
    return test::run_plumb(args);
}

TEST(EvalCommand, JsonReproducesTheTable) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    for (const Reference& ref : kReferences) {
        const CommandRun run =
            run_eval({"--gt", kTrajectories + ref.gt, "--est", kTrajectories + ref.est, "--align",
                      "all", "--assoc", "nearest", "--max-diff-s=0.01", "--json"});
        ASSERT_EQ(run.rc, 0) << run.err;
        const auto json = parse_json(run.out);
        ASSERT_TRUE(json.ok()) << json.error() << "\n" << run.out;
        for (const char* key :
             {"pairs", "rmse_z_m", "ate_rmse_m", "ate_mean_m", "ate_max_m", "gt_path_length_m",
              "est_path_length_m", "align_poses", "duration_s"}) {
            const JsonValue* v = json->find(key);
            ASSERT_NE(v, nullptr) << key;
            EXPECT_TRUE(v->is_number()) << key;
        }
        EXPECT_EQ(json->find("pairs")->number, static_cast<double>(ref.pairs));
        EXPECT_NEAR(json->find("ate_rmse_m")->number, ref.rmse_m, kTableTolerance_m);
        EXPECT_NEAR(json->find("ate_mean_m")->number, ref.mean_m, kTableTolerance_m);
        EXPECT_NEAR(json->find("ate_max_m")->number, ref.max_m, kTableTolerance_m);
        EXPECT_EQ(json->find("alignment")->string, "all");
        EXPECT_EQ(json->find("assoc")->string, "nearest");
        // The JSON carries full precision: it equals the library's number bit for bit.
        const EvalResult r = evaluate(load(ref.gt), load(ref.est), evo_options());
        EXPECT_EQ(json->find("ate_rmse_m")->number, r.ate_rmse_m);
        EXPECT_EQ(json->find("gt_path_length_m")->number, r.gt_path_length_m);
    }
}

TEST(EvalCommand, TableOutputAndDefaults) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    const CommandRun run = run_eval({"--gt", kTrajectories + "freiburg1_xyz-groundtruth.txt",
                                     "--est", kTrajectories + "freiburg1_xyz-rgbdslam.txt"});
    ASSERT_EQ(run.rc, 0) << run.err;
    EXPECT_NE(run.out.find("association  interpolate"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("alignment    prefix"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("ATE RMSE [m]"), std::string::npos);
    EXPECT_NE(run.out.find("RMSE z [m]"), std::string::npos);
}

TEST(EvalCommand, ErrorsAndUsage) {
    EXPECT_EQ(run_eval({"--help"}).rc, 0);
    EXPECT_NE(run_eval({"--help"}).out.find("usage: plumb eval"), std::string::npos);
    EXPECT_EQ(run_eval({"--gt", "a.txt"}).rc, 2);
    EXPECT_EQ(run_eval({"--gt", "a", "--est", "b", "--align", "sim3"}).rc, 2);
    EXPECT_EQ(run_eval({"--gt", "a", "--est", "b", "--max-diff-s", "-1"}).rc, 2);
    EXPECT_EQ(run_eval({"--gt", "a", "--est", "b", "--bogus"}).rc, 2);

    const CommandRun missing = run_eval({"--gt", "/nonexistent/gt.txt", "--est", "/nonexistent/e"});
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.err.find("/nonexistent/gt.txt: cannot open for reading"), std::string::npos)
        << missing.err;

    // Readable files in different time bases: too few pairs is a failure with a reason.
    const std::string dir = std::filesystem::temp_directory_path().string();
    const std::string gt_path = dir + "/plumb_eval_cmd_gt_" + std::to_string(::getpid());
    const std::string est_path = dir + "/plumb_eval_cmd_est_" + std::to_string(::getpid());
    Trajectory gt = line(50, 0.1, 0.1);
    Trajectory est = gt;
    for (StampedPose& p : est) p.stamp_s += 500.0;
    ASSERT_TRUE(io::write_tum(gt_path, gt).ok());
    ASSERT_TRUE(io::write_tum(est_path, est).ok());
    const CommandRun few = run_eval({"--gt", gt_path, "--est", est_path, "--json"});
    EXPECT_EQ(few.rc, 1);
    EXPECT_TRUE(few.out.empty()) << few.out;
    EXPECT_NE(few.err.find("only 0 associated poses"), std::string::npos) << few.err;
    std::remove(gt_path.c_str());
    std::remove(est_path.c_str());
}

TEST(EvalCommand, KittiFilesPairByIndex) {
    const std::string dir = std::filesystem::temp_directory_path().string();
    const std::string gt_path = dir + "/plumb_eval_kitti_gt_" + std::to_string(::getpid());
    const std::string est_path = dir + "/plumb_eval_kitti_est_" + std::to_string(::getpid());
    const Trajectory gt = helix(120);
    ASSERT_TRUE(io::write_trajectory(gt_path, gt, io::TrajectoryFormat::kKitti).ok());
    ASSERT_TRUE(io::write_trajectory(est_path, in_estimate_frame(gt, known_transform(), 0.0, 1),
                                     io::TrajectoryFormat::kKitti)
                    .ok());
    const CommandRun run =
        run_eval({"--gt", gt_path, "--est", est_path, "--format", "kitti", "--json"});
    ASSERT_EQ(run.rc, 0) << run.err;
    const auto json = parse_json(run.out);
    ASSERT_TRUE(json.ok()) << json.error();
    EXPECT_EQ(json->find("assoc")->string, "index");
    EXPECT_EQ(json->find("pairs")->number, 120.0);
    // %.9g files: the frames agree to printing precision.
    EXPECT_LT(json->find("ate_rmse_m")->number, 1e-6);
    std::remove(gt_path.c_str());
    std::remove(est_path.c_str());
}

}  // namespace
}  // namespace plumb::bench

namespace plumb::bench {
namespace {

// A straight prefix leaves the rotation about the line undetermined: the spread ratio says so.
TEST(EvalConditioning, SpreadRatioFlagsCollinearAlignmentPoses) {
    io::Trajectory line;
    io::Trajectory circle;
    for (int i = 0; i < 200; ++i) {
        const double t = 0.1 * i;
        io::StampedPose p;
        p.stamp_s = t;
        p.pos_m = Eigen::Vector3d(5.0 * t, 0.0, 0.001 * std::sin(t));
        line.push_back(p);
        p.pos_m = Eigen::Vector3d(10.0 * std::cos(0.3 * t), 10.0 * std::sin(0.3 * t), 0.0);
        circle.push_back(p);
    }
    EvalOptions opt;
    opt.alignment = AlignmentMode::kAll;
    const EvalResult a = evaluate(line, line, opt);
    ASSERT_TRUE(a.ok()) << a.message;
    EXPECT_LT(a.align_spread_ratio, 1e-3);
    const EvalResult b = evaluate(circle, circle, opt);
    ASSERT_TRUE(b.ok()) << b.message;
    EXPECT_NEAR(b.align_spread_ratio, 1.0, 0.1);
}

}  // namespace
}  // namespace plumb::bench
