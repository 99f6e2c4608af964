// Private to io/: the input voxel grid (preprocess.voxel_impl). VoxelDownsampler is plumb's own,
// on core::LidarPoint without conversions or allocations after construction; it gives the same
// points, in the same order, with the same float bits as PclVoxelDownsampler, which runs PCL's
// VoxelGrid behind a pimpl (only voxel_downsample_pcl.cpp includes PCL) and stays as the
// reference the tests compare against.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "plumb/core/types.hpp"

namespace plumb::io::detail {

// The grid rules both downsamplers follow, so that they index the same leaves and cut the same
// blocks.
//
// Leaves per block edge when the extent is too large for one pass: PCL counts
// (extent / leaf + 1) per axis, so a block spans at most ~1026 leaves and 1026^3 < 2^31.
inline constexpr std::int64_t kBlockLeaves = 1024;
// One pass is used while the leaf count stays below this (half of int32 max, for the float
// rounding of PCL's own extent computation).
inline constexpr std::int64_t kMaxLeavesOnePass = std::numeric_limits<std::int32_t>::max() / 2;
// Block coordinates are packed into 21 bits each.
inline constexpr std::int64_t kBlockBias = std::int64_t{1} << 20;

// The leaf index as PCL computes it (float product, then floor).
inline std::int64_t leaf_index(float coord, float inverse_leaf) {
    return static_cast<std::int64_t>(std::floor(coord * inverse_leaf));
}

inline std::int64_t floor_div(std::int64_t a, std::int64_t b) {
    const std::int64_t q = a / b;
    return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

// Whether an extent of span[a] leaves per axis (plus one for rounding) fits PCL's int32 index.
inline bool fits_one_pass(const std::int64_t span[3]) {
    return span[0] <= kMaxLeavesOnePass && span[1] <= kMaxLeavesOnePass &&
           span[2] <= kMaxLeavesOnePass && span[0] * span[1] <= kMaxLeavesOnePass &&
           span[0] * span[1] * span[2] <= kMaxLeavesOnePass;
}

// The block of whole leaves a point falls in, packed so that keys order blocks by (x, y, z).
inline std::int64_t block_key(float x_m, float y_m, float z_m, float inverse_leaf) {
    const std::int64_t bx = floor_div(leaf_index(x_m, inverse_leaf), kBlockLeaves);
    const std::int64_t by = floor_div(leaf_index(y_m, inverse_leaf), kBlockLeaves);
    const std::int64_t bz = floor_div(leaf_index(z_m, inverse_leaf), kBlockLeaves);
    return ((bx + kBlockBias) << 42) | ((by + kBlockBias) << 21) | (bz + kBlockBias);
}

class VoxelDownsampler {
    static constexpr float kFloatMax = std::numeric_limits<float>::max();

  public:
    // Reserves every buffer for `max_points` input points.
    explicit VoxelDownsampler(std::size_t max_points);

    // Replaces `out` by one point per occupied leaf of edge `leaf_m` (grid anchored at the
    // origin): the centroid of x, y, z, intensity and time_s, ring 0. Input points must be
    // finite with |coordinate| / leaf_m < 2^30. When the cloud's extent would overflow a 32-bit
    // leaf index, it is filtered in blocks of whole leaves, which gives the same leaves.
    //
    // Bit-identical to PCL 1.13's VoxelGrid<PointXYZINormal> with DownsampleAllData (and to
    // PclVoxelDownsampler's blocks): the leaf index is floor(float coordinate * float inverse
    // leaf) less the cloud's minimum, linearised x fastest; the (index, point) pairs are ordered
    // by Boost's integer_sort exactly as PCL orders them (the order of the points inside a leaf
    // decides the float sums), the leaves come out in index order, and each field's centroid is
    // its float sum in that order divided by the count.
    void run(const std::vector<core::LidarPoint>& in, float leaf_m,
             std::vector<core::LidarPoint>* out);

    // The bounding box of points, as PCL's getMinMax3D computes it.
    struct Extent {
        float min_p[3] = {kFloatMax, kFloatMax, kFloatMax};
        float max_p[3] = {-kFloatMax, -kFloatMax, -kFloatMax};
        void add(const core::LidarPoint& p) {
            min_p[0] = std::min(min_p[0], p.x_m);
            min_p[1] = std::min(min_p[1], p.y_m);
            min_p[2] = std::min(min_p[2], p.z_m);
            max_p[0] = std::max(max_p[0], p.x_m);
            max_p[1] = std::max(max_p[1], p.y_m);
            max_p[2] = std::max(max_p[2], p.z_m);
        }
    };

    // run() for a caller that has the extent of `in` already (the gate loop computes it on the
    // way): the same output.
    void run(const std::vector<core::LidarPoint>& in, const Extent& extent, float leaf_m,
             std::vector<core::LidarPoint>* out);

    // Number of grid passes of the last run (1 unless the extent needed blocks).
    std::size_t last_passes() const { return last_passes_; }

    // PCL's cloud_point_index_idx: the leaf index and the point; ordered by the leaf only.
    struct Entry {
        std::uint32_t leaf;
        std::uint32_t point;
        bool operator<(const Entry& o) const { return leaf < o.leaf; }
    };

  private:
    // One VoxelGrid pass over in[subset[0..n)] (subset null: all of `in`) whose extent is `e`,
    // appended to `out`.
    void pass(const std::vector<core::LidarPoint>& in, const std::uint32_t* subset, std::size_t n,
              float leaf_m, const Extent& e, std::vector<core::LidarPoint>* out);
    void sort_entries();

    std::vector<Entry> entries_;
    std::vector<Entry*> bin_cache_;  // integer_sort's bins, kept between runs
    std::vector<std::pair<std::int64_t, std::uint32_t>> keyed_;  // (block key, point index)
    std::vector<std::uint32_t> block_;                           // the points of one block
    std::size_t last_passes_ = 0;
};

class PclVoxelDownsampler {
  public:
    // Reserves PCL clouds and index buffers for `max_points` input points.
    explicit PclVoxelDownsampler(std::size_t max_points);
    ~PclVoxelDownsampler();
    PclVoxelDownsampler(const PclVoxelDownsampler&) = delete;
    PclVoxelDownsampler& operator=(const PclVoxelDownsampler&) = delete;

    // Same contract as VoxelDownsampler::run, through pcl::VoxelGrid (which allocates per call).
    void run(const std::vector<core::LidarPoint>& in, float leaf_m,
             std::vector<core::LidarPoint>* out);

    std::size_t last_passes() const { return last_passes_; }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::size_t last_passes_ = 0;
};

}  // namespace plumb::io::detail
