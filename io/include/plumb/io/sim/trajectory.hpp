// Smooth analytic trajectories of the simulated IMU frame. A planar route (straight legs joined
// by turns whose heading follows a quintic smooth step, so curvature is continuous) is ridden at a
// time law s(t) from a smooth speed profile; height and tilt come from the ground shape, and the
// motion adds suspension vibration, gait bobbing and sway or trot. The pose is C2 in time, so the
// IMU derived from it is continuous and consistent with it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/sim/scene.hpp"

namespace plumb::sim {

enum class MotionKind { kVehicle, kHandheld, kQuadruped };
enum class StartKind { kStatic, kDynamic };

const char* to_string(MotionKind m);
const char* to_string(StartKind s);
io::Expected<MotionKind> parse_motion(const std::string& name);
io::Expected<StartKind> parse_start(const std::string& name);

// Quintic smooth step 6u^5 - 15u^4 + 10u^3 on [0, 1], clamped outside: C2 at both ends.
double smooth_step(double u);

// A planar path parametrised by arc length s. Heading is piecewise: constant on straight legs,
// h0 + dh * smooth_step((s - s0) / w) on turns. Beyond its planned length (and before s = 0) it
// continues straight.
class PlanarPath {
  public:
    // `waypoints`: corners of a closed loop (>= 3, ridden repeatedly from the middle of the
    // first leg, or from start_before_corner_m before its end when that is in (0, leg]) or, when
    // closed is false, exactly 2 points of a straight line (from the first). Turns take
    // turn_m_per_rad of arc per radian of heading change and must fit between corners. The path
    // is planned until at least min_length_m.
    static io::Expected<PlanarPath> create(const std::vector<Eigen::Vector2d>& waypoints,
                                           bool closed, double turn_m_per_rad, double min_length_m,
                                           double start_before_corner_m = -1.0);

    double heading(double s_m) const;
    Eigen::Vector2d position(double s_m) const;
    double planned_length() const { return length_m_; }
    // Points every step_m along [0, length_m] (for clearance checks when placing objects).
    std::vector<Eigen::Vector2d> sample(double length_m, double step_m) const;

  private:
    struct Piece {
        double s0 = 0.0;
        double s1 = 0.0;
        double h0 = 0.0;
        double dh = 0.0;  // 0: straight
        Eigen::Vector2d p0 = Eigen::Vector2d::Zero();
        std::size_t node0 = 0;  // first integration node of a turn
    };
    std::size_t find_piece(double s_m) const;
    double piece_heading(const Piece& pc, double s_m) const;
    Eigen::Vector2d integrate(const Piece& pc, double s_from, const Eigen::Vector2d& p_from,
                              double s_to) const;

    std::vector<Piece> pieces_;
    std::vector<Eigen::Vector2d> nodes_;  // positions at node spacing inside turns
    double length_m_ = 0.0;
    static constexpr double kNodeStep_m = 0.5;
};

// Per-motion parameters (DESIGN.md §6 ranges).
struct MotionParams {
    double speed_mean_mps = 10.0;
    double speed_wave_mps[2] = {3.3, 1.2};
    double speed_period_s[2] = {53.0, 17.0};
    double ramp_s = 6.0;           // static start: smooth acceleration after the still period
    double mount_height_m = 1.8;   // IMU above the ground
    double turn_m_per_rad = 45.0;  // arc length of turns per radian
};
MotionParams motion_params(MotionKind m);

struct Kinematics {
    Eigen::Vector3d p_world_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
    Eigen::Vector3d v_world_mps = Eigen::Vector3d::Zero();
    Eigen::Vector3d a_world_mps2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d w_body_radps = Eigen::Vector3d::Zero();
};

class Trajectory {
  public:
    // t is trajectory time: seconds from the first IMU sample (the sequence start).
    static constexpr double kStillPeriod_s = 2.0;

    // The speed law alone (for sizing the scene before the path exists).
    Trajectory(MotionKind motion, StartKind start, std::uint64_t seed, double duration_s);
    void set_path(PlanarPath path, GroundShape ground);

    double speed(double t_s) const;       // along the planar path
    double arc_length(double t_s) const;  // s(t), s(0) = 0
    // Envelope of motion-induced vibration: 0 while still, 1 at cruise.
    double envelope(double t_s) const;

    // Pose of the IMU frame in the world. Requires set_path().
    void pose(double t_s, Eigen::Vector3d* p_world_m, Eigen::Matrix3d* R_world_body) const;
    // Velocity, acceleration and body angular rate by fourth-order central differences of
    // pose(): truncation below 1e-6 m/s^2 and 1e-7 rad/s for the motions here.
    Kinematics kinematics(double t_s) const;

    MotionKind motion() const { return motion_; }
    StartKind start() const { return start_; }
    const PlanarPath& path() const { return path_; }

  private:
    MotionKind motion_;
    StartKind start_;
    MotionParams params_;
    double duration_s_;
    double phase_[12] = {};
    PlanarPath path_;
    GroundShape ground_;
    bool has_path_ = false;
    // s(t) at nodes every kSNodeStep_s from kSNodeT0_s; within a node interval by Gauss-Legendre.
    std::vector<double> s_nodes_;
    static constexpr double kSNodeStep_s = 0.25;
    static constexpr double kSNodeT0_s = -2.0;
};

}  // namespace plumb::sim
