// Trajectory evaluation (DESIGN.md §6): associate an estimate with ground truth, align it with
// a rigid SE(3) Umeyama fit without scale, and score the translation error (ATE) and its z
// component over all associated poses. Used by `plumb eval`, replay and the campaign runner.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/trajectory_io.hpp"

namespace plumb::bench {

enum class AssociationMode {
    // Each estimate stamp to the nearest GT stamp within max_diff_s, one-to-one: candidate
    // pairs taken greedily by increasing |dt| (TUM associate.py; evo gives the same pairs).
    kNearest,
    // GT interpolated at each estimate stamp inside the GT span (linear position, slerp
    // rotation); the study protocol's default.
    kInterpolate,
    // Pose i with pose i (KITTI files carry no stamps).
    kIndex,
};

enum class AlignmentMode {
    // The study's: fit on the prefix that ends at the larger of the prefix_time_s and
    // prefix_length_m indices (at least prefix_min_poses), score over all poses.
    kPrefix,
    kAll,   // fit on all associated poses (evo, TUM evaluate_ate.py)
    kNone,  // frames already shared
};

struct EvalOptions {
    AssociationMode association = AssociationMode::kInterpolate;
    AlignmentMode alignment = AlignmentMode::kPrefix;
    // Largest |t_est - t_gt| for a nearest pair (inclusive).
    double max_diff_s = 0.01;
    // Interpolation needs both bracketing GT samples within this many max_diff_s of the
    // estimate stamp, so a gap in the GT is not bridged by a straight line.
    double interpolate_max_diff_factor = 2.0;
    // Prefix alignment: elapsed time and GT path length that end the fitted prefix. Time is in
    // stamp units, so for KITTI files (stamp = index) prefix_time_s counts poses.
    double prefix_time_s = 10.0;
    double prefix_length_m = 30.0;
    std::size_t prefix_min_poses = 10;
    // Fewer associated poses than this is an error (a rigid fit needs three).
    std::size_t min_pairs = 3;
};

enum class EvalStatus {
    kOk,
    kTooFewPairs,  // association left fewer than min_pairs poses
    kBadOptions,   // a negative or non-finite tolerance
};

// Parallel arrays: gt[i] is the (possibly interpolated) ground truth at est[i]'s stamp.
struct AssociatedPoses {
    io::Trajectory gt;
    io::Trajectory est;
    std::size_t size() const { return est.size(); }
};

// dst = R * src + t.
struct RigidTransform {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return R * p + t; }
};

struct EvalResult {
    EvalStatus status = EvalStatus::kOk;
    std::string message;  // why, when status != kOk
    std::size_t pairs = 0;
    std::size_t align_poses = 0;  // poses the alignment was fitted on (0 for kNone)
    // Second over first principal spread (sqrt of covariance eigenvalues) of the GT positions
    // the alignment was fitted on. Near 0 the poses are collinear and the rotation about their
    // line is not determined by positions: a straight prefix makes RMSE_z and ATE unreliable.
    double align_spread_ratio = 0.0;
    std::size_t unmatched_est = 0;  // estimate poses that found no GT partner
    RigidTransform T_gt_est;        // applied to the estimate
    // Translation error |T_gt_est * p_est - p_gt| over all pairs; NaN unless ok().
    double ate_rmse_m = 0.0;
    double ate_mean_m = 0.0;
    double ate_median_m = 0.0;
    double ate_max_m = 0.0;
    double rmse_z_m = 0.0;  // z component of the same error
    // Over the associated poses, in stamp order (alignment does not change lengths).
    double gt_path_length_m = 0.0;
    double est_path_length_m = 0.0;
    double duration_s = 0.0;         // last minus first associated stamp
    std::vector<double> errors_m;    // per pair, for plots and statistics
    std::vector<double> errors_z_m;  // z component of each pair's error (signed), same order
    std::vector<double> stamps_s;    // the estimate stamp of each pair, same order

    bool ok() const { return status == EvalStatus::kOk; }
};

const char* to_string(AssociationMode mode);
const char* to_string(AlignmentMode mode);
io::Expected<AssociationMode> parse_association_mode(const std::string& name);
io::Expected<AlignmentMode> parse_alignment_mode(const std::string& name);

// Pairs of poses under options.association / max_diff_s; estimate order is kept.
AssociatedPoses associate(const io::Trajectory& gt, const io::Trajectory& est,
                          const EvalOptions& options);

// Ground truth at `stamp_s` by linear interpolation and slerp; false (and `out` untouched) when
// the stamp is outside the GT span or a bracketing sample is farther than max_bracket_s.
bool interpolate_pose(const io::Trajectory& gt, double stamp_s, double max_bracket_s,
                      io::StampedPose* out);

// Number of leading poses the prefix alignment fits on: max(first index with elapsed time >=
// time_s, first index with path length >= length_m) + 1, at least min_poses, at most the size.
// An index that is never reached counts as the last one.
std::size_t prefix_pose_count(const io::Trajectory& gt, double time_s, double length_m,
                              std::size_t min_poses);

// Least-squares rigid transform (Umeyama 1991 without scale, with the reflection fix) taking
// src[i] onto dst[i] over the first `count` points. Needs count >= 1; with fewer than three
// non-collinear points the rotation is not unique and one minimiser is returned.
RigidTransform umeyama_rigid(const std::vector<Eigen::Vector3d>& src,
                             const std::vector<Eigen::Vector3d>& dst, std::size_t count);

// Sum of distances between consecutive positions.
double path_length_m(const io::Trajectory& trajectory);

EvalResult evaluate(const io::Trajectory& gt, const io::Trajectory& est,
                    const EvalOptions& options);
// The same on poses already associated (e.g. by a caller with its own pairing).
EvalResult evaluate_associated(const AssociatedPoses& poses, const EvalOptions& options);

// Per-pose errors of an ok() result as CSV: header `t_s,ape_m,err_z_m`, one row per associated
// pose in stamp order (the same association and alignment as the metrics). Errors name the file.
io::Status write_ape_csv(const std::string& path, const EvalResult& result);

}  // namespace plumb::bench
