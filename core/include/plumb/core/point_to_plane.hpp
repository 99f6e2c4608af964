// Point-to-plane measurements of the iterated update (DESIGN.md §2 "Measurement", FAST-LIO2
// eq. (12)-(13)). Layout-independent: it produces the normal equations H^T R^-1 H (12x12, in
// the order p, theta, extR, extT) and H^T R^-1 z, accumulated point by point, so no N x dim
// matrix ever exists. The filter embeds them into its own dimension.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "plumb/core/config.hpp"
#include "plumb/core/parallel.hpp"
#include "plumb/core/state.hpp"
#include "plumb/core/voxel_map.hpp"

namespace plumb::core {

struct NormalEquations {
    Eigen::Matrix<double, 12, 12> hth = Eigen::Matrix<double, 12, 12>::Zero();  // H^T R^-1 H
    Eigen::Matrix<double, 12, 1> htz = Eigen::Matrix<double, 12, 1>::Zero();    // H^T R^-1 z
    int effective = 0;  // points that passed every test at this iterate
    double sum_sq_residual_m2 = 0.0;
};

class PointToPlane {
  public:
    PointToPlane(const UpdateConfig& config, std::size_t max_points);

    // The plane of every point at iterate `x` (the "re-search" of FAST-LIO2), as the map's
    // matcher says: k-NN and plane fit (knn), the cell's maintained plane (voxel_plane), or
    // that plane and k-NN where the cell has none (voxel_plane_knn). Points beyond the capacity
    // given at construction are ignored. The points are split into kMatchChunks fixed chunks run
    // through `executor` (null: in order on this thread); each point's plane depends on that
    // point alone, so the result is the same bits for any executor and thread count.
    void search(const NavState& x, const Eigen::Vector3f* points_lidar, std::size_t count,
                const VoxelMap& map, ChunkExecutor* executor = nullptr) noexcept;

    // Residuals at iterate `x` of the points whose last search found a valid plane; keeps those
    // with score s = 1 - 0.9 |d| / sqrt(|p_L|) above min_score. Extrinsic columns stay zero
    // unless `with_extrinsic`.
    void accumulate(const NavState& x, bool with_extrinsic, NormalEquations* out) noexcept;

    // Points whose last search gave a valid plane.
    int planes_found() const noexcept { return planes_found_; }

  private:
    struct Plane {
        Eigen::Vector3d normal_world;  // unit
        double offset_m;               // n . p + offset = 0 on the plane
        bool valid;
    };

    // One search pass: what every chunk reads, and the planes each chunk found.
    struct SearchPass {
        PointToPlane* self = nullptr;
        const VoxelMap* map = nullptr;
        Eigen::Matrix3d r_world_lidar;
        Eigen::Vector3d t_world_lidar;
        std::array<int, kMatchChunks> found{};
    };
    static void search_chunk(void* context, int chunk) noexcept;
    // Searches points [begin, end); writes only their planes. Returns the valid ones.
    int search_range(const SearchPass& pass, std::size_t begin, std::size_t end) noexcept;

    UpdateConfig config_;
    std::vector<Plane> planes_;
    const Eigen::Vector3f* points_ = nullptr;
    std::size_t count_ = 0;
    int planes_found_ = 0;
};

// Fits a plane to `count` points (PCA: centroid and smallest eigenvector) and checks that
// every point is within `threshold_m` of it. Returns false for a bad fit.
bool fit_plane(const Eigen::Vector3f* points, int count, double threshold_m,
               Eigen::Vector3d* normal, double* offset_m) noexcept;

}  // namespace plumb::core
