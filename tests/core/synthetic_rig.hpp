// A small synthetic LiDAR-inertial rig for closed-loop core tests: a room with boxes, a smooth
// trajectory with a static start, an IMU derived from it, and a 16-ring spinning LiDAR with
// per-point time. Self-contained so that core tests depend on the core only.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "plumb/core/config.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/types.hpp"

namespace plumb::core::testing {

struct Box {
    Eigen::Vector3d lo, hi;
};

class SyntheticRig {
  public:
    static constexpr double kGravity = 9.809;
    static constexpr double kStaticS = 2.0;

    explicit SyntheticRig(unsigned seed = 42, bool noise = true) : rng_(seed), noise_(noise) {
        // A hall whose ceiling the +15 deg ring reaches (z is then seen from above and below).
        room_ = {{-25.0, -20.0, 0.0}, {25.0, 20.0, 5.0}};
        boxes_ = {
            {{-8.0, -6.0, 0.0}, {-5.0, -2.0, 3.0}},    {{6.0, 4.0, 0.0}, {9.0, 8.0, 5.0}},
            {{-2.0, 8.0, 0.0}, {2.0, 10.0, 2.0}},      {{10.0, -12.0, 0.0}, {14.0, -9.0, 6.0}},
            {{-15.0, 10.0, 2.5}, {-11.0, 13.0, 4.0}},  {{15.0, 8.0, 0.0}, {17.0, 10.0, 1.2}},
            {{-18.0, -14.0, 0.0}, {-15.0, -11.0, 1.5}}};
        R_imu_lidar = (Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(-1.5 * M_PI / 180, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(1.0 * M_PI / 180, Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
        t_imu_lidar = Eigen::Vector3d(0.25, -0.05, 0.18);
    }

    // Quintic smoothstep: 0 before the static window ends, 1 two seconds later.
    static double blend(double t) {
        const double s = std::clamp((t - kStaticS) / 2.0, 0.0, 1.0);
        return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    }

    Eigen::Vector3d position(double t) const {
        const double u = t - kStaticS;
        const Eigen::Vector3d f(4.0 * std::sin(0.25 * u), 3.0 * std::sin(0.35 * u),
                                0.3 * std::sin(0.6 * u));
        return Eigen::Vector3d(0.0, 0.0, 1.5) + blend(t) * f;
    }

    Eigen::Matrix3d rotation(double t) const {
        const double u = t - kStaticS;
        const double w = blend(t);
        return (Eigen::AngleAxisd(w * 0.6 * std::sin(0.2 * u), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(w * 0.04 * std::sin(0.5 * u), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(w * 0.05 * std::sin(0.7 * u), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    }

    ImuSample imu(double t) {
        constexpr double h = 1e-3;
        const Eigen::Vector3d acc_world =
            (position(t + h) - 2.0 * position(t) + position(t - h)) / (h * h);
        const Eigen::Vector3d w_body =
            so3_log(rotation(t - h).transpose() * rotation(t + h)) / (2.0 * h);
        ImuSample s;
        s.stamp_s = t;
        s.gyr_radps = w_body + bias_gyr;
        s.acc_mps2 =
            rotation(t).transpose() * (acc_world - Eigen::Vector3d(0, 0, -kGravity)) + bias_acc;
        if (noise_) {
            for (int i = 0; i < 3; ++i) {
                s.gyr_radps(i) += gyr_sigma * normal_(rng_);
                s.acc_mps2(i) += acc_sigma * normal_(rng_);
            }
        }
        return s;
    }

    // One sweep of 0.1 s starting at t0: 16 rings x `columns` azimuths, clockwise.
    Scan scan(double t0, int columns = 360) {
        Scan out;
        out.start_stamp_s = t0;
        out.has_point_time = true;
        out.points.reserve(static_cast<std::size_t>(16 * columns));
        for (int c = 0; c < columns; ++c) {
            const double dt = 0.1 * c / columns;
            const double t = t0 + dt;
            const Eigen::Matrix3d r_wl = rotation(t) * R_imu_lidar;
            const Eigen::Vector3d o_w = rotation(t) * t_imu_lidar + position(t);
            const double az = -2.0 * M_PI * c / columns;
            for (int ring = 0; ring < 16; ++ring) {
                const double el = (-15.0 + 2.0 * ring) * M_PI / 180.0;
                const Eigen::Vector3d d_l(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                          std::sin(el));
                double range = cast(o_w, r_wl * d_l);
                if (!(range > 0.5 && range < 60.0)) continue;
                if (noise_) range += range_sigma * normal_(rng_);
                const Eigen::Vector3d p = d_l * range;
                LidarPoint pt;
                pt.x_m = static_cast<float>(p.x());
                pt.y_m = static_cast<float>(p.y());
                pt.z_m = static_cast<float>(p.z());
                pt.time_s = static_cast<float>(dt);
                pt.ring = static_cast<std::uint16_t>(ring);
                out.points.push_back(pt);
                out.duration_s = std::max(out.duration_s, dt);
            }
        }
        return out;
    }

    // Distance along a ray to the first surface (room walls from inside, boxes from outside).
    double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
        double best = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 3; ++a) {
            if (std::abs(d(a)) < 1e-12) continue;
            const double tw = ((d(a) > 0 ? room_.hi(a) : room_.lo(a)) - o(a)) / d(a);
            if (tw > 0) best = std::min(best, tw);
        }
        for (const Box& b : boxes_) {
            double tmin = 0.0;
            double tmax = best;
            bool hit = true;
            for (int a = 0; a < 3 && hit; ++a) {
                if (std::abs(d(a)) < 1e-12) {
                    hit = o(a) >= b.lo(a) && o(a) <= b.hi(a);
                    continue;
                }
                double t1 = (b.lo(a) - o(a)) / d(a);
                double t2 = (b.hi(a) - o(a)) / d(a);
                if (t1 > t2) std::swap(t1, t2);
                tmin = std::max(tmin, t1);
                tmax = std::min(tmax, t2);
                hit = tmin <= tmax;
            }
            if (hit && tmin > 0) best = std::min(best, tmin);
        }
        return best;
    }

    Eigen::Matrix3d R_imu_lidar;
    Eigen::Vector3d t_imu_lidar;
    Eigen::Vector3d bias_gyr{0.002, -0.003, 0.0015};
    Eigen::Vector3d bias_acc{0.03, -0.02, 0.04};
    double gyr_sigma = 0.002;
    double acc_sigma = 0.02;
    double range_sigma = 0.01;

  private:
    Box room_;
    std::vector<Box> boxes_;
    std::mt19937 rng_;
    std::normal_distribution<double> normal_{0.0, 1.0};
    bool noise_;
};

// The estimator config the closed-loop tests run `rig` with: its extrinsic, and buffers sized for
// its 16 x 500-point sweeps and its small room.
inline EstimatorConfig rig_config(const SyntheticRig& rig, LayoutId layout) {
    EstimatorConfig c;
    c.layout = layout;
    c.R_imu_lidar = rig.R_imu_lidar;
    c.t_imu_lidar_m = rig.t_imu_lidar;
    c.max_scan_points = 8000;
    c.map.capacity_voxels = 40000;
    return c;
}
inline EstimatorConfig rig_config(LayoutId layout) { return rig_config(SyntheticRig(), layout); }

}  // namespace plumb::core::testing
