// plumb's input voxel grid (preprocess.voxel_impl: plumb, the default): PCL 1.13's
// VoxelGrid::applyFilter with DownsampleAllData, step by step on core::LidarPoint, so that the
// output has the same bits without PCL's two conversion copies and per-call allocations.
// tests/io/preprocess_test.cpp (VoxelGrid.*) compares the two byte for byte.
#include "voxel_downsample.hpp"

#include <algorithm>
#include <boost/sort/pdqsort/pdqsort.hpp>
#include <boost/sort/spreadsort/integer_sort.hpp>
#include <cmath>
#include <cstdint>
#include <limits>

namespace plumb::io::detail {
namespace {

// integer_sort's bin cache: at most 2^12 bins per level and three levels for 32-bit keys.
constexpr std::size_t kBinCacheReserve = std::size_t{1} << 14;

// PCL's right shift functor for integer_sort.
struct LeafShift {
    std::uint32_t operator()(const VoxelDownsampler::Entry& e, unsigned offset) const {
        return e.leaf >> offset;
    }
};

// Up to this, every integer is a float.
constexpr int kExactFloatIntegers = 1 << 24;

// floor(v) for |v| < 2^31: truncation, one less where it rounded up (negative fractions).
int floor_to_int(float v) {
    const int t = static_cast<int>(v);
    return static_cast<float>(t) > v ? t - 1 : t;
}

core::LidarPoint without_ring(const core::LidarPoint& p) {
    core::LidarPoint q;
    q.x_m = p.x_m;
    q.y_m = p.y_m;
    q.z_m = p.z_m;
    q.intensity = p.intensity;
    q.time_s = p.time_s;
    return q;
}

}  // namespace

VoxelDownsampler::VoxelDownsampler(std::size_t max_points) {
    entries_.reserve(max_points);
    bin_cache_.reserve(kBinCacheReserve);
    keyed_.reserve(max_points);
    block_.reserve(max_points);
}

// boost::sort::spreadsort::integer_sort(first, last, shift) as PCL calls it, with the bin cache
// kept in a member (integer_sort allocates a fresh one per call): pdqsort below its minimum
// size, otherwise the same recursion with the same parameters, hence the same permutation.
void VoxelDownsampler::sort_entries() {
    namespace ss = boost::sort::spreadsort;
    Entry* first = entries_.data();
    Entry* last = first + entries_.size();
    if (last - first < ss::detail::min_sort_size) {
        boost::sort::pdqsort(first, last);
        return;
    }
    // Every bin of the cache is written before it is read, so its old contents do not matter.
    std::size_t bin_sizes[1 << ss::detail::max_finishing_splits];
    ss::detail::spreadsort_rec<
        Entry*, std::uint32_t, LeafShift, std::size_t, ss::detail::int_log_mean_bin_size,
        ss::detail::int_log_min_split_count, ss::detail::int_log_finishing_count>(
        first, last, bin_cache_, 0, bin_sizes, LeafShift{});
}

void VoxelDownsampler::pass(const std::vector<core::LidarPoint>& in, const std::uint32_t* subset,
                            std::size_t n, float leaf_m, const Extent& e,
                            std::vector<core::LidarPoint>* out) {
    const auto point = [&](std::size_t k) -> const core::LidarPoint& {
        return in[subset == nullptr ? k : subset[k]];
    };
    const float* min_p = e.min_p;
    const float* max_p = e.max_p;
    // inverse_leaf_size_ = 1 / leaf_size_ in float, as VoxelGrid::setLeafSize.
    const float inv = 1.0F / leaf_m;
    // PCL's overflow guard: it then returns the whole input cloud unfiltered. The callers keep
    // every pass far below it; it is here so that the two stay the same in every case.
    const std::int64_t dx = static_cast<std::int64_t>((max_p[0] - min_p[0]) * inv) + 1;
    const std::int64_t dy = static_cast<std::int64_t>((max_p[1] - min_p[1]) * inv) + 1;
    const std::int64_t dz = static_cast<std::int64_t>((max_p[2] - min_p[2]) * inv) + 1;
    if (dx * dy * dz > static_cast<std::int64_t>(std::numeric_limits<std::int32_t>::max())) {
        for (const core::LidarPoint& p : in) out->push_back(without_ring(p));
        return;
    }
    const int min_b[3] = {static_cast<int>(std::floor(min_p[0] * inv)),
                          static_cast<int>(std::floor(min_p[1] * inv)),
                          static_cast<int>(std::floor(min_p[2] * inv))};
    const int max_b[3] = {static_cast<int>(std::floor(max_p[0] * inv)),
                          static_cast<int>(std::floor(max_p[1] * inv)),
                          static_cast<int>(std::floor(max_p[2] * inv))};
    const int div_b[3] = {max_b[0] - min_b[0] + 1, max_b[1] - min_b[1] + 1,
                          max_b[2] - min_b[2] + 1};
    // divb_mul_ = (1, div_b0, div_b0 * div_b1); the index is summed in wrapping 32-bit
    // arithmetic, which has the bits of PCL's int sum.
    const std::uint32_t mul1 = static_cast<std::uint32_t>(div_b[0]);
    const std::uint32_t mul2 =
        static_cast<std::uint32_t>(div_b[0]) * static_cast<std::uint32_t>(div_b[1]);
    const auto add = [&](std::size_t k, int ijk0, int ijk1, int ijk2) {
        const std::uint32_t leaf = static_cast<std::uint32_t>(ijk0) +
                                   static_cast<std::uint32_t>(ijk1) * mul1 +
                                   static_cast<std::uint32_t>(ijk2) * mul2;
        entries_.push_back({leaf, static_cast<std::uint32_t>(subset == nullptr ? k : subset[k])});
    };

    entries_.clear();
    const bool exact_int = std::max({div_b[0], div_b[1], div_b[2]}) <= kExactFloatIntegers;
    if (exact_int && subset == nullptr) {
        // The one-pass case of the next branch, written in place with everything in locals.
        entries_.resize(n);
        Entry* entry = entries_.data();
        const core::LidarPoint* pts = in.data();
        const int b0 = min_b[0];
        const int b1 = min_b[1];
        const int b2 = min_b[2];
        for (std::size_t k = 0; k < n; ++k) {
            const core::LidarPoint& p = pts[k];
            entry[k].leaf = static_cast<std::uint32_t>(floor_to_int(p.x_m * inv) - b0) +
                            static_cast<std::uint32_t>(floor_to_int(p.y_m * inv) - b1) * mul1 +
                            static_cast<std::uint32_t>(floor_to_int(p.z_m * inv) - b2) * mul2;
            entry[k].point = static_cast<std::uint32_t>(k);
        }
    } else if (exact_int) {
        // Every floor(coord * inverse_leaf) - min_b is then an integer in [0, 2^24), so PCL's
        // float subtraction is exact and integer arithmetic gives the same index, without the
        // float floor that SSE2 lacks.
        for (std::size_t k = 0; k < n; ++k) {
            const core::LidarPoint& p = point(k);
            add(k, floor_to_int(p.x_m * inv) - min_b[0], floor_to_int(p.y_m * inv) - min_b[1],
                floor_to_int(p.z_m * inv) - min_b[2]);
        }
    } else {
        // (int)(floor(coord * inverse_leaf) - (float)min_b): PCL subtracts in float.
        const float min_bf[3] = {static_cast<float>(min_b[0]), static_cast<float>(min_b[1]),
                                 static_cast<float>(min_b[2])};
        for (std::size_t k = 0; k < n; ++k) {
            const core::LidarPoint& p = point(k);
            add(k, static_cast<int>(std::floor(p.x_m * inv) - min_bf[0]),
                static_cast<int>(std::floor(p.y_m * inv) - min_bf[1]),
                static_cast<int>(std::floor(p.z_m * inv) - min_bf[2]));
        }
    }
    sort_entries();

    // One centroid per run of equal leaves: CentroidPoint's accumulators, float sums in the
    // sorted order divided by the count as float.
    std::size_t begin = 0;
    while (begin < entries_.size()) {
        const std::uint32_t leaf = entries_[begin].leaf;
        float sx = 0.0F;
        float sy = 0.0F;
        float sz = 0.0F;
        float si = 0.0F;
        float st = 0.0F;
        std::size_t end = begin;
        for (; end < entries_.size() && entries_[end].leaf == leaf; ++end) {
            const core::LidarPoint& p = in[entries_[end].point];
            sx += p.x_m;
            sy += p.y_m;
            sz += p.z_m;
            si += p.intensity;
            st += p.time_s;
        }
        const float count = static_cast<float>(end - begin);
        core::LidarPoint c;
        c.x_m = sx / count;
        c.y_m = sy / count;
        c.z_m = sz / count;
        c.intensity = si / count;
        c.time_s = st / count;
        out->push_back(c);
        begin = end;
    }
}

void VoxelDownsampler::run(const std::vector<core::LidarPoint>& in, float leaf_m,
                           std::vector<core::LidarPoint>* out) {
    Extent e;
    for (const core::LidarPoint& p : in) e.add(p);
    run(in, e, leaf_m, out);
}

void VoxelDownsampler::run(const std::vector<core::LidarPoint>& in, const Extent& e, float leaf_m,
                           std::vector<core::LidarPoint>* out) {
    out->clear();
    last_passes_ = 0;
    if (in.empty()) return;
    const float inverse_leaf = 1.0F / leaf_m;

    // The extent in leaves (plus one for rounding) for the one-pass test of
    // PclVoxelDownsampler: the leaf index is monotonic in the coordinate, so the extreme leaves
    // are those of the extreme coordinates (getMinMax3D's, which the one pass needs anyway).
    std::int64_t span[3];
    for (int a = 0; a < 3; ++a) {
        span[a] = leaf_index(e.max_p[a], inverse_leaf) - leaf_index(e.min_p[a], inverse_leaf) + 2;
    }
    const bool one_pass = fits_one_pass(span);
    if (one_pass) {
        pass(in, nullptr, in.size(), leaf_m, e, out);
        last_passes_ = 1;
        return;
    }
    // Blocks of whole leaves on the same origin-anchored grid, in (block key, point index)
    // order: a leaf never straddles two blocks, so the leaves are those of one pass.
    keyed_.clear();
    for (std::size_t i = 0; i < in.size(); ++i) {
        const core::LidarPoint& p = in[i];
        const std::int64_t key = block_key(p.x_m, p.y_m, p.z_m, inverse_leaf);
        keyed_.emplace_back(key, static_cast<std::uint32_t>(i));
    }
    std::sort(keyed_.begin(), keyed_.end());
    std::size_t begin = 0;
    while (begin < keyed_.size()) {
        std::size_t end = begin;
        block_.clear();
        Extent block_extent;
        while (end < keyed_.size() && keyed_[end].first == keyed_[begin].first) {
            block_.push_back(keyed_[end].second);
            block_extent.add(in[keyed_[end].second]);
            ++end;
        }
        pass(in, block_.data(), block_.size(), leaf_m, block_extent, out);
        ++last_passes_;
        begin = end;
    }
}

}  // namespace plumb::io::detail
