// Private to io/: PCL's VoxelGrid behind a pimpl, so only voxel_downsample.cpp includes PCL.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "plumb/core/types.hpp"

namespace plumb::io::detail {

class VoxelDownsampler {
  public:
    // Reserves PCL clouds and index buffers for `max_points` input points.
    explicit VoxelDownsampler(std::size_t max_points);
    ~VoxelDownsampler();
    VoxelDownsampler(const VoxelDownsampler&) = delete;
    VoxelDownsampler& operator=(const VoxelDownsampler&) = delete;

    // Replaces `out` by one point per occupied leaf of edge `leaf_m` (grid anchored at the
    // origin): the centroid of x, y, z, intensity and time_s, ring 0. Input points must be
    // finite with |coordinate| / leaf_m < 2^30. When the cloud's extent would overflow PCL's
    // int32 voxel index, it is filtered in blocks of whole leaves, which gives the same leaves.
    void run(const std::vector<core::LidarPoint>& in, float leaf_m,
             std::vector<core::LidarPoint>* out);

    // Number of VoxelGrid passes of the last run (1 unless the extent needed blocks).
    std::size_t last_passes() const { return last_passes_; }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::size_t last_passes_ = 0;
};

}  // namespace plumb::io::detail
