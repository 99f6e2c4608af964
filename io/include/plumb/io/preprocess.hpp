// Input preprocessing on the reader side (DESIGN.md §2 Deskew, Measurement): the estimator gets
// finite, range-gated, decimated, voxel-downsampled points in time order. PCL stays inside
// voxel_downsample_pcl.cpp (preprocess.voxel_impl: pcl); nothing here mentions it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "plumb/core/types.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/source.hpp"

namespace plumb::io {

namespace detail {
class VoxelDownsampler;
class PclVoxelDownsampler;
}  // namespace detail

// Counts of one run; every input point lands in exactly one of nonfinite, blind, far,
// decimated (points_in minus the rest), over_capacity or points_kept.
struct PreprocessStats {
    std::size_t points_in = 0;      // points of the decoded scan
    std::size_t points_kept = 0;    // after the finite / range / point_filter_num gates
    std::size_t points_down = 0;    // after voxel downsampling (the output size)
    std::size_t nonfinite = 0;      // x, y, z, intensity or time not finite
    std::size_t blind = 0;          // range < blind_m
    std::size_t far = 0;            // range > det_range_m
    std::size_t over_capacity = 0;  // kept points beyond max_points, dropped (whole-scan order)
};

class Preprocessor {
  public:
    // Reserves every buffer for `max_points` kept points (core::EstimatorConfig::max_scan_points).
    // A leaf 0 < filter_size_surf_m is raised, if needed, so that det_range_m / leaf < 2^29
    // (PCL indexes voxels with int32); filter_size_surf_m <= 0 disables downsampling.
    Preprocessor(const PreprocessConfig& cfg, std::size_t max_points);
    ~Preprocessor();
    Preprocessor(Preprocessor&&) noexcept;
    Preprocessor& operator=(Preprocessor&&) noexcept;
    Preprocessor(const Preprocessor&) = delete;
    Preprocessor& operator=(const Preprocessor&) = delete;

    // in: a decoded scan (LiDAR frame, per-point time offsets). out: the finite points with
    // blind_m <= range <= det_range_m among every point_filter_num-th input point (FAST-LIO2's
    // rule: the index runs over the raw points), voxel-downsampled with a filter_size_surf_m
    // leaf (plumb's grid or PCL's VoxelGrid by cfg.voxel_impl, the same bits either way; each
    // output point is the centroid of x, y, z, intensity and time of its leaf; a centroid has
    // no ring, so ring is 0 when downsampling), sorted by time_s
    // ascending with ties broken by x, y, z, intensity, ring. out keeps start_stamp_s,
    // duration_s and has_point_time of in. The same input always gives the same output.
    PreprocessStats run(const core::Scan& in, core::Scan* out);

    double leaf_m() const { return leaf_m_; }

  private:
    PreprocessConfig cfg_;
    std::size_t max_points_ = 0;
    double leaf_m_ = 0.0;       // effective leaf, 0: no downsampling
    double det_range_m_ = 0.0;  // effective range cap
    // Sorts by time_s with the x, y, z, intensity, ring tie-break: std::sort's bytes, faster.
    void sort_by_time(std::vector<core::LidarPoint>* points);

    struct SortKey {
        std::uint64_t key;  // (time_s, x_m) as bits in their order
        std::uint32_t index;
    };
    std::vector<core::LidarPoint> kept_;  // the gated points, then sort_by_time's scratch
    std::vector<SortKey> keys_;
    std::vector<SortKey> keys_scratch_;      // keys_ by time bucket
    std::vector<std::uint32_t> bucket_end_;  // sort_by_time's buckets, about one per point
    std::unique_ptr<detail::VoxelDownsampler> voxel_;         // voxel_impl plumb
    std::unique_ptr<detail::PclVoxelDownsampler> pcl_voxel_;  // voxel_impl pcl
};

// A Source decorator that preprocesses each scan as it passes (marking it scan_preprocessed),
// so that a prefetch thread above it does the work off the estimator's thread. Same points,
// same order as a consumer-side Preprocessor: outputs do not change, only where time is spent.
class PreprocessSource final : public Source {
  public:
    PreprocessSource(Source& inner, const PreprocessConfig& cfg, std::size_t max_points);
    bool next(SourceEvent* event) override;
    const Diagnostics& diagnostics() const override { return inner_.diagnostics(); }
    std::string describe() const override { return inner_.describe(); }

  private:
    Source& inner_;
    Preprocessor preprocessor_;
    core::Scan out_;  // swapped with the event's scan: both buffers keep their capacity
};

}  // namespace plumb::io
