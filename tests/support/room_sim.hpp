// A simulated drive for the smoother's tests and timing bench: an analytic trajectory (static,
// then each axis as A (1 - cos(w t))), the IMU it implies (with constant biases and white
// noise), and a spinning LiDAR ray-cast in a box room with a pillar. Header-only, test support.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "plumb/core/so3.hpp"
#include "plumb/core/types.hpp"

namespace plumb::test_support::room {

using plumb::core::ImuSample;
using plumb::core::Scan;

inline constexpr double kG = 9.809;

struct Pose {
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
};

// Static until t0, then each axis moves as A (1 - cos(w tau)): velocity starts at zero.
struct Trajectory {
    double t0 = 1.2;
    bool moving = true;
    Eigen::Vector3d rpy0 = Eigen::Vector3d::Zero();

    Eigen::Vector3d pos(double t) const {
        const double u = moving ? std::max(0.0, t - t0) : 0.0;
        return {3.0 * (1.0 - std::cos(0.8 * u)), 1.5 * (1.0 - std::cos(0.6 * u)),
                0.2 * (1.0 - std::cos(1.1 * u))};
    }
    Eigen::Vector3d acc(double t) const {
        const double u = moving ? std::max(0.0, t - t0) : 0.0;
        if (moving && t < t0) return Eigen::Vector3d::Zero();
        if (!moving) return Eigen::Vector3d::Zero();
        return {3.0 * 0.64 * std::cos(0.8 * u), 1.5 * 0.36 * std::cos(0.6 * u),
                0.2 * 1.21 * std::cos(1.1 * u)};
    }
    Eigen::Matrix3d rot(double t) const {
        const double u = moving ? std::max(0.0, t - t0) : 0.0;
        const double yaw = rpy0.z() + 0.6 * (1.0 - std::cos(0.7 * u));
        const double pitch = rpy0.y() + 0.05 * (1.0 - std::cos(1.3 * u));
        const double roll = rpy0.x() + 0.04 * (1.0 - std::cos(0.9 * u));
        return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    }
};

inline const Eigen::Vector3d kBiasGyr(0.008, -0.005, 0.006);
inline const Eigen::Vector3d kBiasAcc(0.04, -0.03, 0.02);

inline ImuSample imu_at(const Trajectory& tr, double t, std::mt19937* rng) {
    const double h = 1e-5;
    ImuSample s;
    s.stamp_s = t;
    const Eigen::Matrix3d R = tr.rot(t);
    s.gyr_radps = plumb::core::so3_log(tr.rot(t - h).transpose() * tr.rot(t + h)) / (2.0 * h);
    s.acc_mps2 = R.transpose() * (tr.acc(t) - Eigen::Vector3d(0.0, 0.0, -kG));
    std::normal_distribution<double> n(0.0, 1.0);
    for (int i = 0; i < 3; ++i) {
        s.gyr_radps(i) += kBiasGyr(i) + 0.002 * n(*rng);
        s.acc_mps2(i) += kBiasAcc(i) + 0.02 * n(*rng);
    }
    return s;
}

// A spinning LiDAR's beam pattern: rings evenly spread over [el_min, el_max], az_steps per turn,
// every every_n-th return kept (FAST-LIO2's point_filter_num).
struct Beams {
    int rings = 16;
    double el_min_deg = -15.0;
    double el_max_deg = 15.0;
    int az_steps = 180;
    int every_n = 1;
};

// Ray-cast against the box [-10,10]x[-8,8]x[-1.5,4] plus a 1 m pillar at (4, 3),
// instantaneous at the stamp (points carry time 0, duration 0).
inline Scan scan_at(const Trajectory& tr, double t, const Beams& beams = Beams{}) {
    Scan scan;
    scan.start_stamp_s = t;
    scan.duration_s = 0.0;
    const Eigen::Matrix3d R = tr.rot(t);
    const Eigen::Vector3d o = tr.pos(t);
    const Eigen::Vector3d lo(-10.0, -8.0, -1.5), hi(10.0, 8.0, 4.0);
    int index = 0;
    for (int ring = 0; ring < beams.rings; ++ring) {
        const double el = (beams.el_min_deg + (beams.el_max_deg - beams.el_min_deg) * ring /
                                                  std::max(1, beams.rings - 1)) *
                          M_PI / 180.0;
        for (int a = 0; a < beams.az_steps; ++a) {
            if (index++ % beams.every_n != 0) continue;
            const double az = 2.0 * M_PI * a / beams.az_steps;
            const Eigen::Vector3d d_l(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                      std::sin(el));
            const Eigen::Vector3d d = R * d_l;
            double best = 1e9;
            for (int i = 0; i < 3; ++i) {
                if (std::abs(d(i)) < 1e-9) continue;
                const double tt = ((d(i) > 0 ? hi(i) : lo(i)) - o(i)) / d(i);
                if (tt > 0) best = std::min(best, tt);
            }
            // Pillar: the square [3.5,4.5]x[2.5,3.5], full height.
            for (int i = 0; i < 2; ++i) {
                if (std::abs(d(i)) < 1e-9) continue;
                for (double face : {i == 0 ? 3.5 : 2.5, i == 0 ? 4.5 : 3.5}) {
                    const double tt = (face - o(i)) / d(i);
                    if (tt <= 0 || tt >= best) continue;
                    const Eigen::Vector3d q = o + tt * d;
                    const int j = 1 - i;
                    const double lo_j = j == 0 ? 3.5 : 2.5;
                    if (q(j) >= lo_j && q(j) <= lo_j + 1.0) best = tt;
                }
            }
            if (best > 50.0) continue;
            const Eigen::Vector3d p_l = d_l * best;
            plumb::core::LidarPoint pt;
            pt.x_m = static_cast<float>(p_l.x());
            pt.y_m = static_cast<float>(p_l.y());
            pt.z_m = static_cast<float>(p_l.z());
            pt.ring = static_cast<std::uint16_t>(ring);
            scan.points.push_back(pt);
        }
    }
    return scan;
}

}  // namespace plumb::test_support::room
