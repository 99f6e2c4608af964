// Incremental voxel hash map (iVox-like) for k-NN of LiDAR points in the world frame.
// Bounded: `capacity_voxels` cells, least recently used evicted; every buffer is reserved in
// the constructor, so insert and knn never allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "plumb/core/config.hpp"

namespace plumb::core {

inline constexpr int kMaxNeighbors = 8;

// Result of one k-NN query: neighbours sorted by ascending squared distance (ties broken by
// a deterministic key, so results never depend on thread count or insertion interleaving).
struct Neighbors {
    int count = 0;
    std::array<Eigen::Vector3f, kMaxNeighbors> points;
    std::array<float, kMaxNeighbors> dist2_m2{};
};

class VoxelMap {
public:
    explicit VoxelMap(const MapConfig& config);

    void clear() noexcept;

    // Adds world-frame points with on-map downsampling: a point is skipped when its cell is
    // full or an existing point lies in the same filter_size_map sub-cell. Touching a cell
    // marks it recently used; when the map is full the least recently used cell is evicted.
    // Returns the number of points actually stored.
    std::size_t insert(const Eigen::Vector3f* points_world, std::size_t count) noexcept;

    // Up to k (<= kMaxNeighbors) nearest points to `query_world` among the configured nearby
    // cells, within max_dist_m. Does not change LRU order (const, safe from many threads).
    void knn(const Eigen::Vector3f& query_world, int k, float max_dist_m,
             Neighbors* out) const noexcept;

    std::size_t num_points() const noexcept;
    std::size_t num_voxels() const noexcept;
    std::size_t capacity_voxels() const noexcept;
    std::size_t evictions() const noexcept;

    // Visits every stored point (for saving the map); order is deterministic.
    template <class F>
    void for_each_point(F&& f) const;

private:
    struct Impl;
    // Implementation detail lives in voxel_map.cpp; storage is sized once in the constructor.
    // (Declared here so that for_each_point can iterate without allocation.)
public:
    ~VoxelMap();
    VoxelMap(const VoxelMap&) = delete;
    VoxelMap& operator=(const VoxelMap&) = delete;
    VoxelMap(VoxelMap&&) noexcept;
    VoxelMap& operator=(VoxelMap&&) noexcept;

    // Raw access used by for_each_point: number of cells in slot order, a cell's points.
    std::size_t slot_count() const noexcept;
    int slot_points(std::size_t slot, const Eigen::Vector3f** points) const noexcept;

private:
    Impl* impl_ = nullptr;
};

template <class F>
void VoxelMap::for_each_point(F&& f) const {
    const std::size_t n = slot_count();
    for (std::size_t s = 0; s < n; ++s) {
        const Eigen::Vector3f* pts = nullptr;
        const int count = slot_points(s, &pts);
        for (int i = 0; i < count; ++i) f(pts[i]);
    }
}

}  // namespace plumb::core
