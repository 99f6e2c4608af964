// The one translation unit that includes PCL (io/CMakeLists.txt keeps its headers private):
// preprocess.voxel_impl: pcl, the reference that voxel_downsample.cpp reproduces bit for bit.
// Time rides in PointXYZINormal::curvature as in FAST-LIO2, so VoxelGrid's all-fields centroid
// averages it with x, y, z and intensity.
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "voxel_downsample.hpp"

namespace plumb::io::detail {
namespace {

using PclPoint = pcl::PointXYZINormal;

}  // namespace

struct PclVoxelDownsampler::Impl {
    pcl::PointCloud<PclPoint>::Ptr cloud_in{new pcl::PointCloud<PclPoint>};
    pcl::PointCloud<PclPoint> cloud_out;
    pcl::PointCloud<PclPoint> block_out;
    pcl::IndicesPtr indices{new pcl::Indices};
    std::vector<std::pair<std::int64_t, int>> keyed;  // (block key, point index)
    pcl::VoxelGrid<PclPoint> grid;

    explicit Impl(std::size_t max_points) {
        cloud_in->reserve(max_points);
        cloud_out.reserve(max_points);
        block_out.reserve(max_points);
        indices->reserve(max_points);
        keyed.reserve(max_points);
        grid.setDownsampleAllData(true);  // centroid of every field, time (curvature) included
        grid.setMinimumPointsNumberPerVoxel(0);
    }

    void filter_indices(pcl::PointCloud<PclPoint>* out) {
        grid.setInputCloud(cloud_in);
        grid.setIndices(indices);
        grid.filter(*out);
    }
};

PclVoxelDownsampler::PclVoxelDownsampler(std::size_t max_points)
    : impl_(std::make_unique<Impl>(max_points)) {}

PclVoxelDownsampler::~PclVoxelDownsampler() = default;

void PclVoxelDownsampler::run(const std::vector<core::LidarPoint>& in, float leaf_m,
                              std::vector<core::LidarPoint>* out) {
    Impl& m = *impl_;
    out->clear();
    last_passes_ = 0;
    if (in.empty()) return;

    m.cloud_in->clear();
    for (const core::LidarPoint& p : in) {
        PclPoint q;
        q.x = p.x_m;
        q.y = p.y_m;
        q.z = p.z_m;
        q.intensity = p.intensity;
        q.normal_x = q.normal_y = q.normal_z = 0.0F;
        q.curvature = p.time_s;
        m.cloud_in->push_back(q);
    }
    m.cloud_in->is_dense = true;  // the caller removed non-finite points
    m.grid.setLeafSize(leaf_m, leaf_m, leaf_m);
    const float inverse_leaf = 1.0F / leaf_m;

    // Extent in leaves, as PCL will count it (plus one for rounding).
    std::int64_t lo[3] = {std::numeric_limits<std::int64_t>::max(),
                          std::numeric_limits<std::int64_t>::max(),
                          std::numeric_limits<std::int64_t>::max()};
    std::int64_t hi[3] = {std::numeric_limits<std::int64_t>::min(),
                          std::numeric_limits<std::int64_t>::min(),
                          std::numeric_limits<std::int64_t>::min()};
    for (const PclPoint& q : m.cloud_in->points) {
        const std::int64_t v[3] = {leaf_index(q.x, inverse_leaf), leaf_index(q.y, inverse_leaf),
                                   leaf_index(q.z, inverse_leaf)};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], v[a]);
            hi[a] = std::max(hi[a], v[a]);
        }
    }
    const std::int64_t span[3] = {hi[0] - lo[0] + 2, hi[1] - lo[1] + 2, hi[2] - lo[2] + 2};
    const bool one_pass = fits_one_pass(span);

    m.indices->clear();
    if (one_pass) {
        for (int i = 0; i < static_cast<int>(in.size()); ++i) m.indices->push_back(i);
        m.filter_indices(&m.cloud_out);
        last_passes_ = 1;
    } else {
        // Blocks of whole leaves on the same origin-anchored grid: a leaf never straddles two
        // blocks, so the result has the same leaves as one (impossible) pass would.
        m.keyed.clear();
        for (int i = 0; i < static_cast<int>(in.size()); ++i) {
            const PclPoint& q = m.cloud_in->points[static_cast<std::size_t>(i)];
            const std::int64_t key = block_key(q.x, q.y, q.z, inverse_leaf);
            m.keyed.emplace_back(key, i);
        }
        std::sort(m.keyed.begin(), m.keyed.end());  // (key, index): a total, deterministic order
        m.cloud_out.clear();
        std::size_t begin = 0;
        while (begin < m.keyed.size()) {
            std::size_t end = begin;
            m.indices->clear();
            while (end < m.keyed.size() && m.keyed[end].first == m.keyed[begin].first) {
                m.indices->push_back(m.keyed[end].second);
                ++end;
            }
            m.filter_indices(&m.block_out);
            m.cloud_out.insert(m.cloud_out.end(), m.block_out.begin(), m.block_out.end());
            ++last_passes_;
            begin = end;
        }
    }

    out->reserve(m.cloud_out.size());
    for (const PclPoint& q : m.cloud_out.points) {
        core::LidarPoint p;
        p.x_m = q.x;
        p.y_m = q.y;
        p.z_m = q.z;
        p.intensity = q.intensity;
        p.time_s = q.curvature;
        p.ring = 0;
        out->push_back(p);
    }
}

}  // namespace plumb::io::detail
