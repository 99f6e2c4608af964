// Trajectory files: TUM (`t x y z qx qy qz qw`), KITTI poses (a 3x4 [R|t] per line, no
// stamps) and EuRoC ground-truth CSV (`t_ns, p_x, p_y, p_z, q_w, q_x, q_y, q_z, ...`). Readers
// return every problem with the file name and the 1-based line number, so a user can open the
// file at the right place; they never throw.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdio>
#include <istream>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::io {

// One pose of a body in some world frame: position and orientation of the body (T_world_body).
struct StampedPose {
    double stamp_s = 0.0;
    Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // unit norm after reading
};

using Trajectory = std::vector<StampedPose>;

enum class TrajectoryFormat { kTum, kKitti, kEuroc };

// "tum" | "kitti" | "euroc".
Expected<TrajectoryFormat> parse_trajectory_format(const std::string& name);
const char* to_string(TrajectoryFormat format);

// Readers. Stamps must not decrease (equal stamps are kept: recorded ground truth has them);
// quaternions are normalised, and rejected when their norm is below kMinQuaternionNorm or any
// value is not finite. KITTI poses get stamp = line index (0, 1, 2, ...); their rotation must be
// orthonormal within kMaxRotationDefect and is projected onto SO(3) before conversion.
// `name` is the file name used in messages.
Expected<Trajectory> read_tum(std::istream& in, const std::string& name);
Expected<Trajectory> read_kitti(std::istream& in, const std::string& name);
Expected<Trajectory> read_euroc(std::istream& in, const std::string& name);
Expected<Trajectory> read_trajectory(std::istream& in, const std::string& name,
                                     TrajectoryFormat format);
// Opens `path`; a file that cannot be opened is an error naming it.
Expected<Trajectory> read_trajectory(const std::string& path, TrajectoryFormat format);

// Writers. TUM: stamps with %.9f, values with %.9g (enough for a float-class estimate and for
// sub-nanosecond stamps). KITTI: 12 values of [R|t] with %.9g. EuRoC: `t_ns,p,q_wxyz` only
// (velocity and biases are not part of a StampedPose).
Status write_trajectory(const std::string& path, const Trajectory& trajectory,
                        TrajectoryFormat format);
Status write_tum(const std::string& path, const Trajectory& trajectory);

// One TUM line with its newline, for writers that stream poses as they come (replay).
std::string tum_line(const StampedPose& pose);
// Writes tum_line(pose) to `out`; false when the write failed.
bool write_tum_line(std::FILE* out, const StampedPose& pose);

constexpr double kMinQuaternionNorm = 1e-6;
constexpr double kMaxRotationDefect = 1e-3;  // max |R^T R - I| entry of a KITTI rotation

}  // namespace plumb::io
