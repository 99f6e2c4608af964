// Propagation on a real 237 s handheld IMU recording against its reference trajectory
// (../shared/testdata/real/imu_trajectory, koide3/gtsam_points test data): 1 s windows of gyro
// integration from the reference attitude, and gravity alignment of a static-looking window.
// The reference comes from an offline estimator, not independent ground truth; its README
// gives about 0.6 deg over 1 s windows and a world-frame specific force near (0, 0, 9.809).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/so3.hpp"

namespace plumb::core {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

struct ImuRow {
    double t_s;
    Eigen::Vector3d acc_mps2;
    Eigen::Vector3d gyr_radps;
};

struct Pose {
    double t_s;
    Eigen::Vector3d pos_world_m;
    Eigen::Quaterniond q_world_imu;
};

std::vector<std::vector<double>> read_rows(const std::string& path) {
    std::vector<std::vector<double>> rows;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::stringstream ss(line);
        std::vector<double> row;
        double v = 0.0;
        while (ss >> v) row.push_back(v);
        rows.push_back(row);
    }
    return rows;
}

class RealImuTrajectory : public ::testing::Test {
  protected:
    void SetUp() override {
        const std::string dir = std::string(PLUMB_SHARED_TESTDATA) + "/real/imu_trajectory";
        if (!std::ifstream(dir + "/imu.txt").good() || !std::ifstream(dir + "/traj.txt").good()) {
            GTEST_SKIP() << "real IMU recording not found at " << dir
                         << " (../shared/testdata is absent)";
        }
        for (const auto& r : read_rows(dir + "/imu.txt")) {
            ASSERT_EQ(r.size(), 7U);
            imu_.push_back({r[0], {r[1], r[2], r[3]}, {r[4], r[5], r[6]}});
        }
        for (const auto& r : read_rows(dir + "/traj.txt")) {
            ASSERT_EQ(r.size(), 8U);
            poses_.push_back({r[0],
                              {r[1], r[2], r[3]},
                              Eigen::Quaterniond(r[7], r[4], r[5], r[6]).normalized()});
        }
        ASSERT_GT(imu_.size(), 23000U);  // 100 Hz for 237 s
        ASSERT_EQ(poses_.size(), 2380U);
    }

    // Index of the first IMU sample at or after t.
    std::size_t imu_index(double t_s) const {
        return static_cast<std::size_t>(
            std::lower_bound(imu_.begin(), imu_.end(), t_s,
                             [](const ImuRow& r, double t) { return r.t_s < t; }) -
            imu_.begin());
    }

    // Rotation error (deg) after integrating the gyro from pose a to pose b with core's
    // propagate_mean (zero bias: the recording comes without one), the IMU held piecewise
    // constant and the partial steps at both ends clipped to the window.
    double window_rotation_error_deg(const Pose& a, const Pose& b) const {
        NavState x;
        x.R_world_imu = a.q_world_imu.toRotationMatrix();
        x.gravity_world_mps2 = Eigen::Vector3d(0.0, 0.0, -9.809);
        std::size_t i = imu_index(a.t_s);
        if (i > 0) --i;  // the sample that holds at a.t_s
        double t = a.t_s;
        while (t < b.t_s && i < imu_.size()) {
            const double next_s = i + 1 < imu_.size() ? std::min(imu_[i + 1].t_s, b.t_s) : b.t_s;
            ImuStep u;
            u.gyr_radps = imu_[i].gyr_radps;
            u.acc_mps2 = imu_[i].acc_mps2;
            u.dt_s = next_s - t;
            if (u.dt_s > 0.0) propagate_mean(u, &x);
            t = next_s;
            ++i;
        }
        const Eigen::Matrix3d R_ref = b.q_world_imu.toRotationMatrix();
        return so3_log(R_ref.transpose() * x.R_world_imu).norm() * kRadToDeg;
    }

    std::vector<ImuRow> imu_;
    std::vector<Pose> poses_;
};

TEST_F(RealImuTrajectory, OneSecondGyroWindowsStayUnderOneDegree) {
    std::vector<double> errors;
    std::vector<double> motion;  // the reference's own rotation over each window, deg
    // Every 1 s window between reference poses 10 apart (10 Hz), non-overlapping.
    for (std::size_t k = 0; k + 10 < poses_.size(); k += 10) {
        const Pose& a = poses_[k];
        const Pose& b = poses_[k + 10];
        if (a.t_s < imu_.front().t_s || b.t_s > imu_.back().t_s) continue;
        ASSERT_NEAR(b.t_s - a.t_s, 1.0, 1e-3) << "pose " << k;
        errors.push_back(window_rotation_error_deg(a, b));
        motion.push_back(
            so3_log(a.q_world_imu.toRotationMatrix().transpose() * b.q_world_imu.toRotationMatrix())
                .norm() *
            kRadToDeg);
    }
    ASSERT_GT(errors.size(), 230U);
    std::vector<double> sorted = errors;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double max = sorted.back();
    std::sort(motion.begin(), motion.end());
    const double motion_median = motion[motion.size() / 2];
    std::printf(
        "real IMU, %zu windows of 1 s: rotation error median %.3f deg, max %.3f deg (the "
        "reference turns by a median %.2f deg, max %.2f deg per window)\n",
        errors.size(), median, max, motion_median, motion.back());
    for (std::size_t w = 0; w < errors.size(); ++w) {
        EXPECT_LT(errors[w], 1.0) << "window " << w;
    }
    // Integration that ignored the gyro would be off by the motion itself: the windows do turn,
    // and the error is a small fraction of it.
    EXPECT_GT(motion_median, 10.0 * median);
}

TEST_F(RealImuTrajectory, StaticLookingWindowAlignsWithGravity) {
    // The 1 s window (on the 10 Hz grid) with the smallest gyro spread: the most static-looking.
    std::size_t best = 0;
    double best_gyr = 1e9;
    for (std::size_t k = 0; k + 10 < poses_.size(); ++k) {
        const std::size_t i0 = imu_index(poses_[k].t_s);
        const std::size_t i1 = imu_index(poses_[k + 10].t_s);
        if (i1 <= i0 + 50 || i1 >= imu_.size()) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (std::size_t i = i0; i < i1; ++i) sum += imu_[i].gyr_radps.cwiseAbs();
        const double mean_abs_gyr = sum.norm() / static_cast<double>(i1 - i0);
        if (mean_abs_gyr < best_gyr) {
            best_gyr = mean_abs_gyr;
            best = k;
        }
    }
    const std::size_t i0 = imu_index(poses_[best].t_s);
    const std::size_t i1 = imu_index(poses_[best + 10].t_s);
    Eigen::Vector3d mean_acc_imu = Eigen::Vector3d::Zero();
    Eigen::Vector3d mean_acc_world = Eigen::Vector3d::Zero();
    for (std::size_t i = i0; i < i1; ++i) {
        // Reference attitude at the sample: slerp between the two 10 Hz poses around it.
        const double t = imu_[i].t_s;
        std::size_t k = best;
        while (k + 1 < poses_.size() && poses_[k + 1].t_s < t) ++k;
        const double s =
            std::clamp((t - poses_[k].t_s) / (poses_[k + 1].t_s - poses_[k].t_s), 0.0, 1.0);
        const Eigen::Quaterniond q = poses_[k].q_world_imu.slerp(s, poses_[k + 1].q_world_imu);
        mean_acc_imu += imu_[i].acc_mps2;
        mean_acc_world += q * imu_[i].acc_mps2;
    }
    mean_acc_imu /= static_cast<double>(i1 - i0);
    mean_acc_world /= static_cast<double>(i1 - i0);
    // At rest the specific force is -g: straight up in the reference's gravity-aligned world.
    const double tilt_deg =
        std::acos(std::clamp(mean_acc_world.normalized().z(), -1.0, 1.0)) * kRadToDeg;
    std::printf(
        "real IMU, most static window at %.1f s (mean |gyro| %.4f rad/s): world specific force "
        "(%.3f, %.3f, %.3f) m/s^2, |a| %.3f, %.3f deg from vertical\n",
        poses_[best].t_s - poses_.front().t_s, best_gyr, mean_acc_world.x(), mean_acc_world.y(),
        mean_acc_world.z(), mean_acc_imu.norm(), tilt_deg);
    EXPECT_LT(best_gyr, 0.05);  // it does look static
    EXPECT_NEAR(mean_acc_imu.norm(), 9.809, 0.1);
    EXPECT_LT(tilt_deg, 1.0);
    // The window is not trivially aligned in the IMU frame: the reference attitude matters.
    EXPECT_GT(std::acos(std::clamp(mean_acc_imu.normalized().z(), -1.0, 1.0)) * kRadToDeg, 5.0);
}

}  // namespace
}  // namespace plumb::core
