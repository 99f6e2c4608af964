#include "plumb/core/point_to_plane.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace plumb::core {

bool fit_plane(const Eigen::Vector3f* points, int count, double threshold_m,
               Eigen::Vector3d* normal, double* offset_m) noexcept {
    if (count < 3) return false;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int i = 0; i < count; ++i) centroid += points[i].cast<double>();
    centroid /= static_cast<double>(count);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i = 0; i < count; ++i) {
        const Eigen::Vector3d d = points[i].cast<double>() - centroid;
        scatter.noalias() += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(scatter);
    // Smallest eigenvalue first; a line-like neighbourhood (two small eigenvalues) has no
    // well-defined normal.
    const Eigen::Vector3d values = eig.eigenvalues();
    if (!(values(1) > 1e-6 * std::max(values(2), 1e-12))) return false;
    const Eigen::Vector3d n = eig.eigenvectors().col(0).normalized();
    if (!n.allFinite()) return false;
    const double offset = -n.dot(centroid);
    for (int i = 0; i < count; ++i) {
        if (std::abs(n.dot(points[i].cast<double>()) + offset) > threshold_m) return false;
    }
    *normal = n;
    *offset_m = offset;
    return true;
}

PointToPlane::PointToPlane(const UpdateConfig& config, std::size_t max_points)
    : config_(config), planes_(max_points) {}

void PointToPlane::search(const NavState& x, const Eigen::Vector3f* points_lidar, std::size_t count,
                          const VoxelMap& map, ChunkExecutor* executor) noexcept {
    points_ = points_lidar;
    count_ = std::min(count, planes_.size());
    planes_found_ = 0;
    SearchPass pass;
    pass.self = this;
    pass.map = &map;
    pass.r_world_lidar = x.R_world_imu * x.R_imu_lidar;
    pass.t_world_lidar = x.R_world_imu * x.t_imu_lidar_m + x.pos_world_m;
    // Every point's plane depends on that point alone, so the chunks may run on any threads in
    // any order: the planes, and their count (integer), are the same bits as one serial pass.
    run_chunks(executor, kMatchChunks, &PointToPlane::search_chunk, &pass);
    for (int c = 0; c < kMatchChunks; ++c) planes_found_ += pass.found[static_cast<std::size_t>(c)];
}

void PointToPlane::search_chunk(void* context, int chunk) noexcept {
    auto* pass = static_cast<SearchPass*>(context);
    const std::size_t n = pass->self->count_;
    const auto c = static_cast<std::size_t>(chunk);
    const std::size_t begin = n * c / kMatchChunks;
    const std::size_t end = n * (c + 1) / kMatchChunks;
    pass->found[c] = pass->self->search_range(*pass, begin, end);
}

int PointToPlane::search_range(const SearchPass& pass, std::size_t begin,
                               std::size_t end) noexcept {
    const VoxelMap& map = *pass.map;
    const int k = std::min(config_.num_match_points, kMaxNeighbors);
    const auto max_dist = static_cast<float>(config_.max_match_dist_m);
    const Eigen::Matrix3d& r_world_lidar = pass.r_world_lidar;
    const Eigen::Vector3d& t_world_lidar = pass.t_world_lidar;
    const Matcher matcher = map.matcher();
    int found = 0;
    Neighbors nb;
    CellPlane cell;
    for (std::size_t i = begin; i < end; ++i) {
        Plane& plane = planes_[i];
        plane.valid = false;
        const Eigen::Vector3d p_world = r_world_lidar * points_[i].cast<double>() + t_world_lidar;
        if (matcher != Matcher::kKnn) {
            // The plane the point's cell maintains: one probe, no search, no fit.
            if (map.cell_plane(p_world.cast<float>(), &cell)) {
                plane.normal_world = cell.normal_world;
                plane.offset_m = cell.offset_m;
                plane.valid = true;
                ++found;
                continue;
            }
            if (matcher == Matcher::kVoxelPlane) continue;
        }
        map.knn(p_world.cast<float>(), k, max_dist, &nb);
        // FAST-LIO2: reject when fewer than k neighbours or the k-th is farther than the limit.
        if (nb.count < k) continue;
        if (static_cast<double>(nb.dist2_m2[k - 1]) >
            config_.max_match_dist_m * config_.max_match_dist_m) {
            continue;
        }
        plane.valid = fit_plane(nb.points.data(), nb.count, config_.plane_threshold_m,
                                &plane.normal_world, &plane.offset_m);
        found += plane.valid ? 1 : 0;
    }
    return found;
}

void PointToPlane::accumulate(const NavState& x, bool with_extrinsic,
                              NormalEquations* out) noexcept {
    *out = NormalEquations{};
    const Eigen::Matrix3d& r_wi = x.R_world_imu;
    const Eigen::Matrix3d r_wl = r_wi * x.R_imu_lidar;
    // Sums of h h^T and h z; R^-1 (one scalar for every point) is applied once at the end. Without
    // extrinsic estimation only the p, theta block is accumulated: the rest is exactly zero.
    Eigen::Matrix<double, 12, 12> hth = Eigen::Matrix<double, 12, 12>::Zero();
    Eigen::Matrix<double, 12, 1> htz = Eigen::Matrix<double, 12, 1>::Zero();
    Eigen::Matrix<double, 6, 6> hth6 = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> htz6 = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Matrix<double, 12, 1> h;
    for (std::size_t i = 0; i < count_; ++i) {
        const Plane& plane = planes_[i];
        if (!plane.valid) continue;
        const Eigen::Vector3d p_lidar = points_[i].cast<double>();
        const Eigen::Vector3d p_imu = x.R_imu_lidar * p_lidar + x.t_imu_lidar_m;
        const Eigen::Vector3d p_world = r_wi * p_imu + x.pos_world_m;
        const double d = plane.normal_world.dot(p_world) + plane.offset_m;
        // FAST-LIO2's score: closer points must fit better.
        const double score = 1.0 - 0.9 * std::abs(d) / std::sqrt(p_lidar.norm());
        if (!(score > config_.min_score)) continue;
        // d(n . p_world)/d(dx) on the p, theta, extR, extT columns (right perturbations).
        const Eigen::Vector3d n_imu = r_wi.transpose() * plane.normal_world;
        h.segment<3>(0) = plane.normal_world;
        h.segment<3>(3) = p_imu.cross(n_imu);
        const double z = -d;
        if (with_extrinsic) {
            const Eigen::Vector3d n_lidar = r_wl.transpose() * plane.normal_world;
            h.segment<3>(6) = p_lidar.cross(n_lidar);
            h.segment<3>(9) = n_imu;
            hth.noalias() += h * h.transpose();
            htz.noalias() += z * h;
        } else {
            const auto h6 = h.head<6>();
            hth6.noalias() += h6 * h6.transpose();
            htz6.noalias() += z * h6;
        }
        out->sum_sq_residual_m2 += d * d;
        ++out->effective;
    }
    const double inv_r = 1.0 / config_.lidar_meas_cov_m2;
    if (with_extrinsic) {
        out->hth = inv_r * hth;
        out->htz = inv_r * htz;
    } else {
        out->hth.topLeftCorner<6, 6>() = inv_r * hth6;
        out->htz.head<6>() = inv_r * htz6;
    }
}

}  // namespace plumb::core
