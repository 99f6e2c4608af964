#include "plumb/io/preprocess.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <tuple>

#include "voxel_downsample.hpp"

namespace plumb::io {
namespace {

// No LiDAR reaches this far; a larger (or infinite) det_range is treated as this cap so that
// voxel indices stay bounded.
constexpr double kMaxRangeM = 1e5;
// PCL's VoxelGrid indexes leaves with int32; keep |coordinate| / leaf below 2^29.
constexpr double kMaxLeavesPerRange = 536870912.0;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Deskew wants time order; the remaining fields make the order total, so equal times never
// depend on the sort's tie handling. A function object, so that std::sort inlines it (the same
// comparisons as the function pointer it replaces, hence the same permutation).
struct Earlier {
    bool operator()(const core::LidarPoint& a, const core::LidarPoint& b) const {
        return std::tie(a.time_s, a.x_m, a.y_m, a.z_m, a.intensity, a.ring) <
               std::tie(b.time_s, b.x_m, b.y_m, b.z_m, b.intensity, b.ring);
    }
};

}  // namespace

Preprocessor::Preprocessor(const PreprocessConfig& cfg, std::size_t max_points)
    : cfg_(cfg),
      max_points_(max_points),
      det_range_m_(std::isfinite(cfg.det_range_m) ? std::min(cfg.det_range_m, kMaxRangeM)
                                                  : kMaxRangeM),
      voxel_(cfg.voxel_impl == "pcl" ? nullptr
                                     : std::make_unique<detail::VoxelDownsampler>(max_points)),
      pcl_voxel_(cfg.voxel_impl == "pcl" ? std::make_unique<detail::PclVoxelDownsampler>(max_points)
                                         : nullptr) {
    if (cfg.filter_size_surf_m > 0.0) {
        leaf_m_ = std::max(cfg.filter_size_surf_m, det_range_m_ / kMaxLeavesPerRange);
    }
    kept_.reserve(max_points);
    keys_.reserve(max_points);
    keys_scratch_.reserve(max_points);
    std::size_t buckets = 1;
    while (buckets < max_points) buckets <<= 1;
    bucket_end_.reserve(buckets + 1);
}

Preprocessor::~Preprocessor() = default;
Preprocessor::Preprocessor(Preprocessor&&) noexcept = default;
Preprocessor& Preprocessor::operator=(Preprocessor&&) noexcept = default;

PreprocessStats Preprocessor::run(const core::Scan& in, core::Scan* out) {
    PreprocessStats stats;
    stats.points_in = in.points.size();
    const double blind2 = cfg_.blind_m * cfg_.blind_m;
    const double far2 = det_range_m_ * det_range_m_;
    const std::size_t every = cfg_.point_filter_num > 1
                                  ? static_cast<std::size_t>(cfg_.point_filter_num)
                                  : std::size_t{1};
    kept_.clear();
    // Size and data once (kept_ could alias nothing, but the compiler cannot know).
    const core::LidarPoint* points = in.points.data();
    const std::size_t n = in.points.size();
    std::size_t kept = 0;
    detail::VoxelDownsampler::Extent extent;  // of the kept points, for the grid
    // Counts one point under its gate; true when it passes them all. Every point is classified,
    // so the counts describe the whole scan, not the sample. x, y, z are finite exactly when r2
    // is: a float squared stays far below double's range, an infinity gives inf and a NaN gives
    // NaN. Intensity and time: v - v is +0 for a finite v and NaN otherwise.
    const auto passes = [&](const core::LidarPoint& p) {
        const double r2 = static_cast<double>(p.x_m) * p.x_m + static_cast<double>(p.y_m) * p.y_m +
                          static_cast<double>(p.z_m) * p.z_m;
        if (!(r2 < kInfinity) || !((p.intensity - p.intensity) + (p.time_s - p.time_s) == 0.0F)) {
            ++stats.nonfinite;
            return false;
        }
        if (r2 < blind2) {
            ++stats.blind;
            return false;
        }
        if (r2 > far2) {
            ++stats.far;
            return false;
        }
        return true;
    };
    for (std::size_t i = 0; i < n; i += every) {
        // FAST-LIO2 decimates on the raw point index (i % point_filter_num == 0): point i may be
        // kept, the ones up to the next multiple are only counted.
        if (passes(points[i])) {
            if (kept >= max_points_) {
                ++stats.over_capacity;
            } else {
                kept_.push_back(points[i]);
                extent.add(points[i]);
                ++kept;
            }
        }
        const std::size_t next = std::min(n, i + every);
        for (std::size_t j = i + 1; j < next; ++j) passes(points[j]);
    }
    stats.points_kept = kept;

    // Header first: `out` may alias `in`, whose points are no longer read below.
    out->start_stamp_s = in.start_stamp_s;
    out->duration_s = in.duration_s;
    out->has_point_time = in.has_point_time;
    out->points.reserve(max_points_);
    if (leaf_m_ > 0.0) {
        if (voxel_ != nullptr) {
            voxel_->run(kept_, extent, static_cast<float>(leaf_m_), &out->points);
        } else {
            pcl_voxel_->run(kept_, static_cast<float>(leaf_m_), &out->points);
        }
    } else {
        out->points.assign(kept_.begin(), kept_.end());
    }
    sort_by_time(&out->points);
    stats.points_down = out->points.size();
    return stats;
}

// std::sort(points, Earlier) by its result, in about linear time: 16-byte keys holding the bits
// of (time_s, x_m), Earlier's two leading fields, in their order, are spread into about one
// bucket per point by time, and each bucket is sorted by key (the points themselves only decide
// between equal keys). That order is Earlier's, and sorted sequences under a strict weak order
// differ only inside equivalence classes: when every class holds byte-identical points (checked
// on each adjacent pair) the bytes are those std::sort on the points gives; otherwise (points
// that differ only in the sign of a zero) std::sort runs on the untouched points as before.
void Preprocessor::sort_by_time(std::vector<core::LidarPoint>* points) {
    const std::size_t n = points->size();
    if (n < 2) return;
    // A float's bits as an unsigned key in the float's order; + 0 makes -0 into +0 (they are
    // equal, so one key).
    const auto float_key = [](float v) {
        const float w = v + 0.0F;
        std::uint32_t bits;
        std::memcpy(&bits, &w, sizeof(bits));
        return (bits & 0x80000000U) != 0 ? ~bits : bits | 0x80000000U;
    };
    const core::LidarPoint* p = points->data();
    keys_.clear();
    std::uint32_t t_min = std::numeric_limits<std::uint32_t>::max();
    std::uint32_t t_max = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t t = float_key(p[i].time_s);
        t_min = std::min(t_min, t);
        t_max = std::max(t_max, t);
        keys_.push_back({(static_cast<std::uint64_t>(t) << 32) | float_key(p[i].x_m),
                         static_cast<std::uint32_t>(i)});
    }
    // Bucket of a key: its time key less the minimum, shifted so that the range fits `buckets`.
    std::size_t buckets = 1;
    while (buckets < n) buckets <<= 1;
    int shift = 0;
    while (((t_max - t_min) >> shift) >= buckets) ++shift;
    const auto bucket = [&](const SortKey& k) {
        return ((static_cast<std::uint32_t>(k.key >> 32) - t_min) >> shift);
    };
    bucket_end_.assign(buckets + 1, 0);
    for (const SortKey& k : keys_) ++bucket_end_[bucket(k) + 1];
    for (std::size_t b = 1; b <= buckets; ++b) bucket_end_[b] += bucket_end_[b - 1];
    keys_scratch_.resize(n);
    // Each bucket's start serves as its cursor; afterwards bucket_end_[b] is where bucket b ends.
    for (const SortKey& k : keys_) keys_scratch_[bucket_end_[bucket(k)]++] = k;
    const auto by_key = [p](const SortKey& a, const SortKey& b) {
        return a.key != b.key ? a.key < b.key : Earlier{}(p[a.index], p[b.index]);
    };
    std::uint32_t begin = 0;
    for (std::size_t b = 0; b < buckets; ++b) {
        const std::uint32_t end = bucket_end_[b];
        if (end - begin > 1) {
            std::sort(keys_scratch_.begin() + begin, keys_scratch_.begin() + end, by_key);
        }
        begin = end;
    }
    kept_.clear();  // free now: the scratch for the sorted points
    for (const SortKey& k : keys_scratch_) kept_.push_back(p[k.index]);
    for (std::size_t i = 1; i < n; ++i) {
        if (!Earlier{}(kept_[i - 1], kept_[i]) &&
            std::memcmp(&kept_[i - 1], &kept_[i], sizeof(core::LidarPoint)) != 0) {
            std::sort(points->begin(), points->end(), Earlier{});
            return;
        }
    }
    std::memcpy(points->data(), kept_.data(), n * sizeof(core::LidarPoint));
}

PreprocessSource::PreprocessSource(Source& inner, const PreprocessConfig& cfg,
                                   std::size_t max_points)
    : inner_(inner), preprocessor_(cfg, max_points) {
    out_.points.reserve(max_points);
}

bool PreprocessSource::next(SourceEvent* event) {
    if (!inner_.next(event)) return false;
    if (event->kind != EventKind::kScan) return true;
    const auto t0 = std::chrono::steady_clock::now();
    const PreprocessStats st = preprocessor_.run(event->scan, &out_);
    std::swap(event->scan, out_);
    event->scan_preprocessed = true;
    event->scan_prep.points_raw = st.points_in;
    event->scan_prep.points_nonfinite = st.nonfinite;
    event->scan_prep.pre_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return true;
}

}  // namespace plumb::io
