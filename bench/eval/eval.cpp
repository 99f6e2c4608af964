#include "plumb/bench/eval.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <tuple>
#include <utility>

namespace plumb::bench {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool less_stamp(const io::StampedPose& pose, double stamp_s) { return pose.stamp_s < stamp_s; }

AssociatedPoses associate_nearest(const io::Trajectory& gt, const io::Trajectory& est,
                                  double max_diff_s) {
    // All candidate pairs within the tolerance, then greedy by increasing |dt| with ties broken
    // by GT index then estimate index: the one-to-one matching of TUM associate.py, which on
    // the TUM/evo test data gives the same pairs as evo's nearest-stamp search.
    struct Candidate {
        double dt_s;
        std::size_t gt_index;
        std::size_t est_index;
    };
    std::vector<Candidate> candidates;
    for (std::size_t i = 0; i < est.size(); ++i) {
        const double stamp_s = est[i].stamp_s;
        auto it = std::lower_bound(gt.begin(), gt.end(), stamp_s - max_diff_s, less_stamp);
        for (; it != gt.end() && it->stamp_s <= stamp_s + max_diff_s; ++it) {
            const double dt_s = std::abs(it->stamp_s - stamp_s);
            if (dt_s <= max_diff_s) {
                candidates.push_back({dt_s, static_cast<std::size_t>(it - gt.begin()), i});
            }
        }
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
        return std::tie(a.dt_s, a.gt_index, a.est_index) <
               std::tie(b.dt_s, b.gt_index, b.est_index);
    });
    constexpr std::size_t kUnmatched = std::numeric_limits<std::size_t>::max();
    std::vector<std::size_t> gt_of_est(est.size(), kUnmatched);
    std::vector<bool> gt_used(gt.size(), false);
    for (const Candidate& c : candidates) {
        if (gt_used[c.gt_index] || gt_of_est[c.est_index] != kUnmatched) continue;
        gt_used[c.gt_index] = true;
        gt_of_est[c.est_index] = c.gt_index;
    }
    AssociatedPoses poses;
    for (std::size_t i = 0; i < est.size(); ++i) {
        if (gt_of_est[i] == kUnmatched) continue;
        poses.gt.push_back(gt[gt_of_est[i]]);
        poses.est.push_back(est[i]);
    }
    return poses;
}

AssociatedPoses associate_interpolate(const io::Trajectory& gt, const io::Trajectory& est,
                                      double max_bracket_s) {
    AssociatedPoses poses;
    for (const io::StampedPose& e : est) {
        io::StampedPose g;
        if (!interpolate_pose(gt, e.stamp_s, max_bracket_s, &g)) continue;
        poses.gt.push_back(g);
        poses.est.push_back(e);
    }
    return poses;
}

AssociatedPoses associate_index(const io::Trajectory& gt, const io::Trajectory& est) {
    const std::size_t n = std::min(gt.size(), est.size());
    AssociatedPoses poses;
    poses.gt.assign(gt.begin(), gt.begin() + static_cast<std::ptrdiff_t>(n));
    poses.est.assign(est.begin(), est.begin() + static_cast<std::ptrdiff_t>(n));
    return poses;
}

bool finite_non_negative(double v) { return std::isfinite(v) && v >= 0.0; }

std::string check_options(const EvalOptions& o) {
    if (!finite_non_negative(o.max_diff_s)) return "max_diff_s must be finite and >= 0";
    if (!finite_non_negative(o.interpolate_max_diff_factor)) {
        return "interpolate_max_diff_factor must be finite and >= 0";
    }
    if (!finite_non_negative(o.prefix_time_s) || !finite_non_negative(o.prefix_length_m)) {
        return "prefix_time_s and prefix_length_m must be finite and >= 0";
    }
    return {};
}

void set_metrics_nan(EvalResult* r) {
    r->ate_rmse_m = r->ate_mean_m = r->ate_median_m = r->ate_max_m = r->rmse_z_m = kNaN;
    r->gt_path_length_m = r->est_path_length_m = r->duration_s = kNaN;
}

double median_of(std::vector<double> values) {
    const std::size_t n = values.size();
    const auto mid = values.begin() + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(values.begin(), mid, values.end());
    if (n % 2 == 1) return *mid;
    // Even count: mean of the two middle values, as numpy.median (evo) reports it.
    const double upper = *mid;
    const double lower = *std::max_element(values.begin(), mid);
    return 0.5 * (lower + upper);
}

constexpr std::pair<AssociationMode, const char*> kAssociationNames[] = {
    {AssociationMode::kNearest, "nearest"},
    {AssociationMode::kInterpolate, "interpolate"},
    {AssociationMode::kIndex, "index"}};
constexpr std::pair<AlignmentMode, const char*> kAlignmentNames[] = {
    {AlignmentMode::kPrefix, "prefix"},
    {AlignmentMode::kAll, "all"},
    {AlignmentMode::kNone, "none"}};

template <class E, std::size_t N>
const char* name_in(const std::pair<E, const char*> (&names)[N], E value) {
    for (const auto& [v, name] : names) {
        if (v == value) return name;
    }
    return "unknown";
}

template <class E, std::size_t N>
std::optional<E> value_in(const std::pair<E, const char*> (&names)[N], const std::string& name) {
    for (const auto& [v, n] : names) {
        if (name == n) return v;
    }
    return std::nullopt;
}

}  // namespace

const char* to_string(AssociationMode mode) { return name_in(kAssociationNames, mode); }

const char* to_string(AlignmentMode mode) { return name_in(kAlignmentNames, mode); }

io::Expected<AssociationMode> parse_association_mode(const std::string& name) {
    if (const auto mode = value_in(kAssociationNames, name)) return *mode;
    return io::Error{"unknown association '" + name + "' (expected nearest, interpolate or index)"};
}

io::Expected<AlignmentMode> parse_alignment_mode(const std::string& name) {
    if (const auto mode = value_in(kAlignmentNames, name)) return *mode;
    return io::Error{"unknown alignment '" + name + "' (expected prefix, all or none)"};
}

bool interpolate_pose(const io::Trajectory& gt, double stamp_s, double max_bracket_s,
                      io::StampedPose* out) {
    if (gt.empty() || !(stamp_s >= gt.front().stamp_s) || !(stamp_s <= gt.back().stamp_s)) {
        return false;
    }
    // First sample after the stamp; its predecessor is at or before it (the last of equal
    // stamps, so a duplicated GT stamp never divides by zero).
    const auto after =
        std::upper_bound(gt.begin(), gt.end(), stamp_s,
                         [](double s, const io::StampedPose& pose) { return s < pose.stamp_s; });
    const io::StampedPose& a = *(after - 1);
    if (a.stamp_s == stamp_s) {
        *out = a;
        return true;
    }
    const io::StampedPose& b = *after;  // exists: stamp_s < gt.back().stamp_s here
    if (stamp_s - a.stamp_s > max_bracket_s || b.stamp_s - stamp_s > max_bracket_s) return false;
    const double f = (stamp_s - a.stamp_s) / (b.stamp_s - a.stamp_s);
    out->stamp_s = stamp_s;
    out->pos_m = (1.0 - f) * a.pos_m + f * b.pos_m;
    out->q = a.q.slerp(f, b.q).normalized();
    return true;
}

AssociatedPoses associate(const io::Trajectory& gt, const io::Trajectory& est,
                          const EvalOptions& options) {
    switch (options.association) {
        case AssociationMode::kNearest:
            return associate_nearest(gt, est, options.max_diff_s);
        case AssociationMode::kInterpolate:
            return associate_interpolate(gt, est,
                                         options.max_diff_s * options.interpolate_max_diff_factor);
        case AssociationMode::kIndex:
            return associate_index(gt, est);
    }
    return {};
}

std::size_t prefix_pose_count(const io::Trajectory& gt, double time_s, double length_m,
                              std::size_t min_poses) {
    const std::size_t n = gt.size();
    if (n == 0) return 0;
    std::size_t time_index = n - 1;
    std::size_t length_index = n - 1;
    bool time_found = false;
    bool length_found = false;
    double length_so_far_m = 0.0;
    for (std::size_t i = 0; i < n && !(time_found && length_found); ++i) {
        if (i > 0) length_so_far_m += (gt[i].pos_m - gt[i - 1].pos_m).norm();
        if (!time_found && gt[i].stamp_s - gt.front().stamp_s >= time_s) {
            time_index = i;
            time_found = true;
        }
        if (!length_found && length_so_far_m >= length_m) {
            length_index = i;
            length_found = true;
        }
    }
    const std::size_t count = std::max(time_index, length_index) + 1;
    return std::min(n, std::max(count, min_poses));
}

RigidTransform umeyama_rigid(const std::vector<Eigen::Vector3d>& src,
                             const std::vector<Eigen::Vector3d>& dst, std::size_t count) {
    RigidTransform T;
    count = std::min({count, src.size(), dst.size()});
    if (count == 0) return T;
    Eigen::Vector3d mean_src = Eigen::Vector3d::Zero();
    Eigen::Vector3d mean_dst = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < count; ++i) {
        mean_src += src[i];
        mean_dst += dst[i];
    }
    mean_src /= static_cast<double>(count);
    mean_dst /= static_cast<double>(count);
    // Cross-covariance of the centred sets, Umeyama (1991) eq. (38).
    Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < count; ++i) {
        sigma += (dst[i] - mean_dst) * (src[i] - mean_src).transpose();
    }
    sigma /= static_cast<double>(count);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
    // Eq. (39)-(40): flip the weakest axis when U V^T would be a reflection.
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
    T.R = svd.matrixU() * S * svd.matrixV().transpose();
    T.t = mean_dst - T.R * mean_src;
    return T;
}

double path_length_m(const io::Trajectory& trajectory) {
    double length_m = 0.0;
    for (std::size_t i = 1; i < trajectory.size(); ++i) {
        length_m += (trajectory[i].pos_m - trajectory[i - 1].pos_m).norm();
    }
    return length_m;
}

EvalResult evaluate_associated(const AssociatedPoses& poses, const EvalOptions& options) {
    EvalResult result;
    result.pairs = poses.size();
    const std::string bad = check_options(options);
    if (!bad.empty()) {
        result.status = EvalStatus::kBadOptions;
        result.message = bad;
        set_metrics_nan(&result);
        return result;
    }
    const std::size_t min_pairs = std::max<std::size_t>(options.min_pairs, 1);
    if (poses.size() < min_pairs || poses.gt.size() != poses.est.size()) {
        result.status = EvalStatus::kTooFewPairs;
        result.message = "only " + std::to_string(poses.size()) + " associated poses (need " +
                         std::to_string(min_pairs) + "); check the time bases, --assoc and " +
                         "--max-diff-s";
        set_metrics_nan(&result);
        return result;
    }
    const std::size_t n = poses.size();
    switch (options.alignment) {
        case AlignmentMode::kPrefix:
            result.align_poses = prefix_pose_count(
                poses.gt, options.prefix_time_s, options.prefix_length_m, options.prefix_min_poses);
            break;
        case AlignmentMode::kAll:
            result.align_poses = n;
            break;
        case AlignmentMode::kNone:
            result.align_poses = 0;
            break;
    }
    std::vector<Eigen::Vector3d> p_est(n);
    std::vector<Eigen::Vector3d> p_gt(n);
    for (std::size_t i = 0; i < n; ++i) {
        p_est[i] = poses.est[i].pos_m;
        p_gt[i] = poses.gt[i].pos_m;
    }
    if (result.align_poses > 0) {
        result.T_gt_est = umeyama_rigid(p_est, p_gt, result.align_poses);
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::size_t i = 0; i < result.align_poses; ++i) mean += p_gt[i];
        mean /= static_cast<double>(result.align_poses);
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (std::size_t i = 0; i < result.align_poses; ++i) {
            cov += (p_gt[i] - mean) * (p_gt[i] - mean).transpose();
        }
        const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov)
                                       .eigenvalues()
                                       .cwiseMax(0.0)
                                       .cwiseSqrt();
        result.align_spread_ratio = ev(2) > 0.0 ? ev(1) / ev(2) : 0.0;
    }

    result.errors_m.resize(n);
    result.errors_z_m.resize(n);
    result.stamps_s.resize(n);
    double sum_sq = 0.0;
    double sum = 0.0;
    double sum_sq_z = 0.0;
    double max_m = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d e = result.T_gt_est.apply(p_est[i]) - p_gt[i];
        const double norm = e.norm();
        result.errors_m[i] = norm;
        result.errors_z_m[i] = e.z();
        result.stamps_s[i] = poses.est[i].stamp_s;
        sum_sq += e.squaredNorm();
        sum += norm;
        sum_sq_z += e.z() * e.z();
        max_m = std::max(max_m, norm);
    }
    const auto count = static_cast<double>(n);
    result.ate_rmse_m = std::sqrt(sum_sq / count);
    result.ate_mean_m = sum / count;
    result.ate_max_m = max_m;
    result.ate_median_m = median_of(result.errors_m);
    result.rmse_z_m = std::sqrt(sum_sq_z / count);
    result.gt_path_length_m = path_length_m(poses.gt);
    result.est_path_length_m = path_length_m(poses.est);
    result.duration_s = poses.est.back().stamp_s - poses.est.front().stamp_s;
    return result;
}

EvalResult evaluate(const io::Trajectory& gt, const io::Trajectory& est,
                    const EvalOptions& options) {
    const std::string bad = check_options(options);
    if (!bad.empty()) {
        EvalResult result;
        result.status = EvalStatus::kBadOptions;
        result.message = bad;
        set_metrics_nan(&result);
        return result;
    }
    const AssociatedPoses poses = associate(gt, est, options);
    EvalResult result = evaluate_associated(poses, options);
    result.unmatched_est = est.size() - poses.size();
    return result;
}

io::Status write_ape_csv(const std::string& path, const EvalResult& result) {
    if (!result.ok()) return io::Error{"no per-pose errors to write: " + result.message};
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) return io::Error{"cannot write " + path};
    std::fprintf(f, "t_s,ape_m,err_z_m\n");
    for (std::size_t i = 0; i < result.errors_m.size(); ++i) {
        std::fprintf(f, "%.9f,%.6f,%.6f\n", result.stamps_s[i], result.errors_m[i],
                     result.errors_z_m[i]);
    }
    const bool ok = std::fflush(f) == 0 && std::ferror(f) == 0;
    if (std::fclose(f) != 0 || !ok) return io::Error{"cannot write " + path};
    return io::Ok{};
}

}  // namespace plumb::bench
