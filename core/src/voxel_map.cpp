#include "plumb/core/voxel_map.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace plumb::core {
namespace {

struct Offset {
    std::int8_t x;
    std::int8_t y;
    std::int8_t z;
};

// Neighbour cells ordered by their smallest possible distance to a query in the centre cell:
// centre, 6 faces, 12 edges, 8 corners. `nearby` = 1, 7, 19 or 27 takes a prefix, and the
// order lets knn() tighten its bound early and prune the far cells.
constexpr std::array<Offset, 27> kOffsets{{
    {0, 0, 0},                                                                    // centre
    {-1, 0, 0},   {1, 0, 0},   {0, -1, 0},  {0, 1, 0},  {0, 0, -1},  {0, 0, 1},   // faces
    {-1, -1, 0},  {-1, 1, 0},  {1, -1, 0},  {1, 1, 0},  {-1, 0, -1}, {-1, 0, 1},  // edges
    {1, 0, -1},   {1, 0, 1},   {0, -1, -1}, {0, -1, 1}, {0, 1, -1},  {0, 1, 1},
    {-1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {-1, 1, 1},  // corners
    {1, -1, -1},  {1, -1, 1},  {1, 1, -1},  {1, 1, 1},
}};

// Cell keys stay well inside int32 so that key +- 1 never overflows; sub-voxel keys (which
// may be finer than cells) get the int64 range, minus room for exact double arithmetic.
constexpr double kMaxCellKey = 1073741824.0;       // 2^30
constexpr double kMaxSubKey = 1125899906842624.0;  // 2^50

// floor() for |v| < 2^62 without a libm call; exact, and the single definition every key
// computation goes through, so insert() and knn() always agree on cell membership.
inline std::int64_t floor_to_int(double v) noexcept {
    const auto i = static_cast<std::int64_t>(v);
    return (static_cast<double>(i) > v) ? i - 1 : i;
}

// Integer grid index of every coordinate of p at the given inverse edge; false for
// non-finite input or an index beyond `limit` (NaN fails the comparison too).
template <class Int>
inline bool grid_key(const Eigen::Vector3f& p, double inv_edge, double limit, Int key[3]) {
    for (int a = 0; a < 3; ++a) {
        const double v = static_cast<double>(p[a]) * inv_edge;
        if (!(std::abs(v) < limit)) return false;
        key[a] = static_cast<Int>(floor_to_int(v));
    }
    return true;
}

// Strict weak order of candidate neighbours: squared distance, then coordinates. Points with
// equal coordinates are interchangeable, so the result is a function of the stored point set.
inline bool closer(float d2_a, const Eigen::Vector3f& a, float d2_b,
                   const Eigen::Vector3f& b) noexcept {
    if (d2_a != d2_b) return d2_a < d2_b;
    if (a.x() != b.x()) return a.x() < b.x();
    if (a.y() != b.y()) return a.y() < b.y();
    return a.z() < b.z();
}

inline void prefetch_read(const void* p) noexcept {
#if defined(__GNUC__) || defined(__clang__)
    __builtin_prefetch(p, 0, 3);
#else
    (void)p;
#endif
}

[[noreturn]] void invalid_config(const std::string& what) {
    throw std::invalid_argument("VoxelMap: invalid MapConfig: " + what);
}

constexpr std::uint8_t kPlaneValid = 1U;
constexpr std::uint8_t kPlaneDirty = 2U;

}  // namespace

bool parse_matcher(const std::string& name, Matcher* out) noexcept {
    if (name == "knn") {
        *out = Matcher::kKnn;
    } else if (name == "voxel_plane") {
        *out = Matcher::kVoxelPlane;
    } else if (name == "voxel_plane_knn") {
        *out = Matcher::kVoxelPlaneKnn;
    } else {
        return false;
    }
    return true;
}

VoxelMap::VoxelMap(const MapConfig& config) {
    if (!(std::isfinite(config.voxel_size_m) && config.voxel_size_m > 0.0)) {
        invalid_config("voxel_size_m must be finite and > 0, got " +
                       std::to_string(config.voxel_size_m));
    }
    if (!std::isfinite(config.filter_size_map_m)) {
        invalid_config("filter_size_map_m must be finite (<= 0 disables downsampling)");
    }
    if (config.max_points_per_voxel < 1 || config.max_points_per_voxel > kMaxPointsPerVoxelLimit) {
        invalid_config("max_points_per_voxel must be in [1, 255], got " +
                       std::to_string(config.max_points_per_voxel));
    }
    if (config.capacity_voxels < 1 || config.capacity_voxels > kMaxCapacityVoxelsLimit) {
        invalid_config("capacity_voxels must be in [1, 16777215], got " +
                       std::to_string(config.capacity_voxels));
    }
    if (config.nearby != 1 && config.nearby != 7 && config.nearby != 19 && config.nearby != 27) {
        invalid_config("nearby must be 1, 7, 19 or 27, got " + std::to_string(config.nearby));
    }

    if (!parse_matcher(config.matcher, &matcher_)) {
        invalid_config("matcher must be knn, voxel_plane or voxel_plane_knn, got '" +
                       config.matcher + "'");
    }
    if (matcher_ != Matcher::kKnn) {
        if (config.plane_min_points < 3) {
            invalid_config("plane_min_points must be >= 3, got " +
                           std::to_string(config.plane_min_points));
        }
        if (!(std::isfinite(config.plane_threshold_m) && config.plane_threshold_m > 0.0)) {
            invalid_config("plane_threshold_m must be finite and > 0, got " +
                           std::to_string(config.plane_threshold_m));
        }
        if (config.plane_max_points < config.plane_min_points) {
            invalid_config("plane_max_points must be >= plane_min_points, got " +
                           std::to_string(config.plane_max_points));
        }
    }
    plane_min_points_ = config.plane_min_points;
    plane_max_points_ = config.plane_max_points;
    plane_threshold_m_ = config.plane_threshold_m;

    voxel_size_m_ = config.voxel_size_m;
    inv_voxel_size_ = 1.0 / config.voxel_size_m;
    if (config.filter_size_map_m > 0.0) {
        filter_size_m_ = config.filter_size_map_m;
        inv_filter_size_ = 1.0 / config.filter_size_map_m;
        filter_to_voxel_ = config.filter_size_map_m / config.voxel_size_m;
    }
    max_points_per_cell_ = config.max_points_per_voxel;
    nearby_ = config.nearby;
    capacity_cells_ = config.capacity_voxels;

    // Load factor <= 1/2 keeps linear-probe runs short (expected ~1.5 probes on a hit).
    std::size_t table_size = 16;
    while (table_size < 2 * capacity_cells_) table_size *= 2;
    table_.resize(table_size);
    table_mask_ = table_size - 1;
    cells_.resize(capacity_cells_);
    points_.resize(capacity_cells_ * static_cast<std::size_t>(max_points_per_cell_),
                   Eigen::Vector3f::Zero());
    if (matcher_ != Matcher::kKnn) {
        moments_.resize(capacity_cells_);
        planes_.resize(capacity_cells_);
        plane_flags_.resize(capacity_cells_);
        dirty_cells_.resize(capacity_cells_);
    }
    reset_storage();
}

VoxelMap::VoxelMap(VoxelMap&& other) noexcept { *this = std::move(other); }

VoxelMap& VoxelMap::operator=(VoxelMap&& other) noexcept {
    if (this == &other) return *this;
    voxel_size_m_ = other.voxel_size_m_;
    inv_voxel_size_ = other.inv_voxel_size_;
    filter_size_m_ = other.filter_size_m_;
    inv_filter_size_ = other.inv_filter_size_;
    filter_to_voxel_ = other.filter_to_voxel_;
    max_points_per_cell_ = other.max_points_per_cell_;
    nearby_ = other.nearby_;
    matcher_ = other.matcher_;
    plane_min_points_ = other.plane_min_points_;
    plane_max_points_ = other.plane_max_points_;
    plane_threshold_m_ = other.plane_threshold_m_;
    capacity_cells_ = std::exchange(other.capacity_cells_, 0);
    table_ = std::move(other.table_);
    table_mask_ = std::exchange(other.table_mask_, 0);
    cells_ = std::move(other.cells_);
    points_ = std::move(other.points_);
    moments_ = std::move(other.moments_);
    planes_ = std::move(other.planes_);
    plane_flags_ = std::move(other.plane_flags_);
    dirty_cells_ = std::move(other.dirty_cells_);
    num_dirty_ = other.num_dirty_;
    plane_refits_ = other.plane_refits_;
    num_cells_ = other.num_cells_;
    num_points_ = other.num_points_;
    evictions_ = other.evictions_;
    invalid_points_ = other.invalid_points_;
    lru_head_ = other.lru_head_;
    lru_tail_ = other.lru_tail_;
    // The source keeps no storage: make that explicit whatever the moved-from vectors hold.
    other.table_.clear();
    other.cells_.clear();
    other.points_.clear();
    other.moments_.clear();
    other.planes_.clear();
    other.plane_flags_.clear();
    other.dirty_cells_.clear();
    other.reset_storage();
    return *this;
}

void VoxelMap::reset_storage() noexcept {
    std::fill(table_.begin(), table_.end(), Slot{0, 0, 0, kEmpty});
    num_cells_ = 0;
    num_points_ = 0;
    evictions_ = 0;
    invalid_points_ = 0;
    lru_head_ = kNone;
    lru_tail_ = kNone;
    std::fill(plane_flags_.begin(), plane_flags_.end(), std::uint8_t{0});
    num_dirty_ = 0;
    plane_refits_ = 0;
}

void VoxelMap::clear() noexcept { reset_storage(); }

inline std::size_t VoxelMap::home_slot(std::int32_t x, std::int32_t y,
                                       std::int32_t z) const noexcept {
    // Multiply-xor of the three coordinates with large odd constants, then a 64-bit finaliser
    // (SplitMix64's) so that neighbouring cells land in unrelated low bits.
    std::uint64_t h =
        static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) * 0x9E3779B97F4A7C15ULL;
    h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(y)) * 0xC2B2AE3D27D4EB4FULL;
    h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(z)) * 0x165667B19E3779F9ULL;
    h ^= h >> 30;
    h *= 0xBF58476D1CE4E5B9ULL;
    h ^= h >> 31;
    return static_cast<std::size_t>(h) & table_mask_;
}

inline std::size_t VoxelMap::probe_from(std::size_t slot, std::int32_t x, std::int32_t y,
                                        std::int32_t z) const noexcept {
    // Terminates: the load factor is at most 1/2, so an empty slot always exists.
    std::size_t s = slot;
    for (;;) {
        const Slot& entry = table_[s];
        if (entry.value == kEmpty || (entry.x == x && entry.y == y && entry.z == z)) return s;
        s = (s + 1) & table_mask_;
    }
}

inline std::size_t VoxelMap::probe(std::int32_t x, std::int32_t y, std::int32_t z) const noexcept {
    return probe_from(home_slot(x, y, z), x, y, z);
}

void VoxelMap::erase_slot(std::size_t slot) noexcept {
    // Backward-shift deletion for linear probing: walk the run after the hole and move back
    // every entry whose home slot does not lie cyclically in (hole, j]; such an entry would be
    // unreachable across the hole. No tombstones, so lookups never degrade over a long run.
    std::size_t hole = slot;
    std::size_t j = slot;
    for (;;) {
        j = (j + 1) & table_mask_;
        const Slot& entry = table_[j];
        if (entry.value == kEmpty) break;
        const std::size_t home = home_slot(entry.x, entry.y, entry.z);
        const bool reachable =
            (hole <= j) ? (hole < home && home <= j) : (hole < home || home <= j);
        if (reachable) continue;
        table_[hole] = entry;
        hole = j;
    }
    table_[hole].value = kEmpty;
}

void VoxelMap::lru_unlink(std::uint32_t cell) noexcept {
    CellMeta& meta = cells_[cell];
    if (meta.prev != kNone) {
        cells_[meta.prev].next = meta.next;
    } else {
        lru_head_ = meta.next;
    }
    if (meta.next != kNone) {
        cells_[meta.next].prev = meta.prev;
    } else {
        lru_tail_ = meta.prev;
    }
    meta.prev = kNone;
    meta.next = kNone;
}

void VoxelMap::lru_push_front(std::uint32_t cell) noexcept {
    CellMeta& meta = cells_[cell];
    meta.prev = kNone;
    meta.next = lru_head_;
    if (lru_head_ != kNone) cells_[lru_head_].prev = cell;
    lru_head_ = cell;
    if (lru_tail_ == kNone) lru_tail_ = cell;
}

void VoxelMap::lru_touch(std::uint32_t cell) noexcept {
    if (lru_head_ == cell) return;
    lru_unlink(cell);
    lru_push_front(cell);
}

std::uint32_t VoxelMap::evict_lru() noexcept {
    const std::uint32_t cell = lru_tail_;
    const CellMeta& meta = cells_[cell];
    const std::size_t slot = probe(meta.x, meta.y, meta.z);
    num_points_ -= table_[slot].value & kCountMask;
    erase_slot(slot);
    lru_unlink(cell);
    --num_cells_;
    ++evictions_;
    return cell;
}

bool VoxelMap::sub_voxel_occupied(const std::int64_t sub[3]) const noexcept {
    // Cells that the sub-voxel [s f, (s+1) f) overlaps, per axis. The 1e-6 cell margin absorbs
    // rounding where a sub-voxel face coincides with a cell face (f dividing the voxel size),
    // so such a sub-voxel maps to exactly one cell instead of spilling into its neighbour.
    constexpr double kMargin = 1e-6;
    std::int32_t lo[3];
    std::int32_t hi[3];
    for (int a = 0; a < 3; ++a) {
        const double s = static_cast<double>(sub[a]);
        lo[a] = static_cast<std::int32_t>(floor_to_int(s * filter_to_voxel_ + kMargin));
        hi[a] =
            static_cast<std::int32_t>(-floor_to_int(-((s + 1.0) * filter_to_voxel_ - kMargin))) - 1;
        hi[a] = std::max(hi[a], lo[a]);
    }
    const std::size_t stride = static_cast<std::size_t>(max_points_per_cell_);
    for (std::int32_t x = lo[0]; x <= hi[0]; ++x) {
        for (std::int32_t y = lo[1]; y <= hi[1]; ++y) {
            for (std::int32_t z = lo[2]; z <= hi[2]; ++z) {
                const std::uint32_t value = table_[probe(x, y, z)].value;
                if (value == kEmpty) continue;
                const Eigen::Vector3f* pts = &points_[(value >> kCountBits) * stride];
                const std::uint32_t count = value & kCountMask;
                for (std::uint32_t i = 0; i < count; ++i) {
                    // Stored points passed grid_key at insertion, so floor_to_int is in range;
                    // the axis-by-axis test exits on the first differing coordinate.
                    const Eigen::Vector3f& q = pts[i];
                    if (floor_to_int(static_cast<double>(q.x()) * inv_filter_size_) == sub[0] &&
                        floor_to_int(static_cast<double>(q.y()) * inv_filter_size_) == sub[1] &&
                        floor_to_int(static_cast<double>(q.z()) * inv_filter_size_) == sub[2]) {
                        return true;
                    }
                }
            }
        }
    }
    return false;
}

void VoxelMap::mark_plane_dirty(std::uint32_t cell) noexcept {
    std::uint8_t& flags = plane_flags_[cell];
    if ((flags & kPlaneDirty) != 0) return;
    flags |= kPlaneDirty;
    dirty_cells_[num_dirty_++] = cell;  // each cell at most once: the queue never overflows
}

void VoxelMap::add_to_plane(std::uint32_t cell, const std::int32_t key[3], const Eigen::Vector3f& p,
                            bool stored) noexcept {
    CellMoments& m = moments_[cell];
    bool changed = stored;  // a new stored point must pass the distance test too
    if (m.count < static_cast<double>(plane_max_points_)) {
        double d[3];
        for (int a = 0; a < 3; ++a) {
            d[a] = static_cast<double>(p[a]) - static_cast<double>(key[a]) * voxel_size_m_;
            m.sum[a] += d[a];
        }
        m.outer[0] += d[0] * d[0];
        m.outer[1] += d[0] * d[1];
        m.outer[2] += d[0] * d[2];
        m.outer[3] += d[1] * d[1];
        m.outer[4] += d[1] * d[2];
        m.outer[5] += d[2] * d[2];
        m.count += 1.0;
        changed = true;
    }
    if (changed) mark_plane_dirty(cell);
}

void VoxelMap::fit_cell_plane(std::uint32_t cell) noexcept {
    const CellMoments& m = moments_[cell];
    plane_flags_[cell] = 0;
    ++plane_refits_;
    if (m.count < static_cast<double>(plane_min_points_)) return;
    const double inv_n = 1.0 / m.count;
    const Eigen::Vector3d mean(m.sum[0] * inv_n, m.sum[1] * inv_n, m.sum[2] * inv_n);
    Eigen::Matrix3d cov;
    cov << m.outer[0], m.outer[1], m.outer[2], m.outer[1], m.outer[3], m.outer[4], m.outer[2],
        m.outer[4], m.outer[5];
    cov = cov * inv_n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov);
    // The same line-like test as fit_plane (two small eigenvalues: no normal).
    const Eigen::Vector3d values = eig.eigenvalues();
    if (!(values(1) > 1e-6 * std::max(values(2), 1e-12))) return;
    const Eigen::Vector3d n = eig.eigenvectors().col(0).normalized();
    if (!n.allFinite()) return;
    const CellMeta& meta = cells_[cell];
    const Eigen::Vector3d corner(static_cast<double>(meta.x) * voxel_size_m_,
                                 static_cast<double>(meta.y) * voxel_size_m_,
                                 static_cast<double>(meta.z) * voxel_size_m_);
    const double offset = -n.dot(corner + mean);
    // FAST-LIO2's plane test on the points the cell stores: any one too far, no plane.
    const std::uint32_t value = table_[probe(meta.x, meta.y, meta.z)].value;
    const Eigen::Vector3f* pts = &points_[cell * static_cast<std::size_t>(max_points_per_cell_)];
    for (std::uint32_t i = 0; i < (value & kCountMask); ++i) {
        if (std::abs(n.dot(pts[i].cast<double>()) + offset) > plane_threshold_m_) return;
    }
    planes_[cell] = CellPlane{n, offset};
    plane_flags_[cell] = kPlaneValid;
}

void VoxelMap::refit_dirty_planes() noexcept {
    // Cells in the order their moments or points first changed in this insert(): a function of
    // the insert sequence alone, and each fit reads only its own cell, so the planes are
    // deterministic.
    for (std::size_t i = 0; i < num_dirty_; ++i) fit_cell_plane(dirty_cells_[i]);
    num_dirty_ = 0;
}

bool VoxelMap::cell_plane(const Eigen::Vector3f& query_world, CellPlane* out) const noexcept {
    if (planes_.empty() || out == nullptr) return false;
    std::int32_t key[3];
    if (!grid_key(query_world, inv_voxel_size_, kMaxCellKey, key)) return false;
    const std::uint32_t value = table_[probe(key[0], key[1], key[2])].value;
    if (value == kEmpty) return false;
    const std::uint32_t cell = value >> kCountBits;
    if ((plane_flags_[cell] & kPlaneValid) == 0) return false;
    *out = planes_[cell];
    return true;
}

std::size_t VoxelMap::insert(const Eigen::Vector3f* points_world, std::size_t count) noexcept {
    if (capacity_cells_ == 0) return 0;  // moved-from
    if (points_world == nullptr) {
        invalid_points_ += count;
        return 0;
    }
    const bool downsample = filter_size_m_ > 0.0;
    const std::size_t stride = static_cast<std::size_t>(max_points_per_cell_);
    const auto max_count = static_cast<std::uint32_t>(max_points_per_cell_);
    std::size_t stored = 0;
    for (std::size_t n = 0; n < count; ++n) {
        const Eigen::Vector3f& p = points_world[n];
        std::int32_t key[3];
        std::int64_t sub[3];
        if (!grid_key(p, inv_voxel_size_, kMaxCellKey, key) ||
            (downsample && !grid_key(p, inv_filter_size_, kMaxSubKey, sub))) {
            ++invalid_points_;
            continue;
        }
        std::size_t slot = probe(key[0], key[1], key[2]);
        const bool exists = table_[slot].value != kEmpty;
        const bool planes = !planes_.empty();
        if (exists) {
            const std::uint32_t cell = table_[slot].value >> kCountBits;
            lru_touch(cell);
            if ((table_[slot].value & kCountMask) >= max_count ||  // cell full
                (downsample && sub_voxel_occupied(sub))) {
                if (planes) add_to_plane(cell, key, p, false);  // not stored, still seen
                continue;
            }
        } else if (downsample && sub_voxel_occupied(sub)) {
            continue;
        }

        if (!exists) {
            std::uint32_t cell = 0;
            if (num_cells_ < capacity_cells_) {
                // Before the pool first fills no cell is ever freed, so [0, num_cells_) is
                // exactly the set of used cells.
                cell = static_cast<std::uint32_t>(num_cells_);
            } else {
                cell = evict_lru();
                slot = probe(key[0], key[1], key[2]);  // the shift may have moved the hole
            }
            ++num_cells_;
            table_[slot] = Slot{key[0], key[1], key[2], cell << kCountBits};
            CellMeta& meta = cells_[cell];
            meta.x = key[0];
            meta.y = key[1];
            meta.z = key[2];
            lru_push_front(cell);
            if (planes) moments_[cell] = CellMoments{};  // a reused cell forgets its plane
        }
        Slot& target = table_[slot];
        const std::size_t index = static_cast<std::size_t>(target.value >> kCountBits) * stride +
                                  (target.value & kCountMask);
        points_[index] = p;
        if (planes) add_to_plane(target.value >> kCountBits, key, p, true);
        ++target.value;
        ++num_points_;
        ++stored;
    }
    if (num_dirty_ > 0) refit_dirty_planes();
    return stored;
}

void VoxelMap::knn(const Eigen::Vector3f& query_world, int k, float max_dist_m,
                   Neighbors* out) const noexcept {
    if (out == nullptr) return;
    out->count = 0;
    if (k <= 0 || table_.empty() || !(max_dist_m >= 0.0F)) return;
    k = std::min(k, kMaxNeighbors);
    std::int32_t key[3];
    if (!grid_key(query_world, inv_voxel_size_, kMaxCellKey, key)) return;

    // Squared distance from the query to the faces of its cell, per axis, for offsets -1, 0,
    // +1: a lower bound of the distance to any point of a neighbour cell. Shrunk by 1e-5 so
    // that float rounding of point distances can never make the pruning drop a true neighbour.
    float face2[3][3];
    for (int a = 0; a < 3; ++a) {
        const double q = static_cast<double>(query_world[a]);
        const double lo = std::max(0.0, q - static_cast<double>(key[a]) * voxel_size_m_);
        const double hi = std::max(0.0, voxel_size_m_ - lo);
        face2[a][0] = static_cast<float>(lo * lo * (1.0 - 1e-5));
        face2[a][1] = 0.0F;
        face2[a][2] = static_cast<float>(hi * hi * (1.0 - 1e-5));
    }

    const float bound2 = max_dist_m * max_dist_m;
    const std::size_t stride = static_cast<std::size_t>(max_points_per_cell_);
    const int n = nearby_;

    // Phase 1: hash every neighbour key and prefetch its home slot, so that the cache misses
    // of all the cells overlap instead of queueing one behind the other.
    std::array<std::size_t, kOffsets.size()> home{};
    for (int o = 0; o < n; ++o) {
        const Offset off = kOffsets[static_cast<std::size_t>(o)];
        home[static_cast<std::size_t>(o)] =
            home_slot(key[0] + off.x, key[1] + off.y, key[2] + off.z);
        prefetch_read(&table_[home[static_cast<std::size_t>(o)]]);
    }
    // Phase 2: resolve the cells within reach and prefetch their points.
    struct CellRef {
        const Eigen::Vector3f* points;
        std::uint32_t count;
        float box2;
    };
    std::array<CellRef, kOffsets.size()> cells;
    int num_cells = 0;
    for (int o = 0; o < n; ++o) {
        const Offset off = kOffsets[static_cast<std::size_t>(o)];
        const float box2 = face2[0][off.x + 1] + face2[1][off.y + 1] + face2[2][off.z + 1];
        if (box2 > bound2) continue;
        const std::uint32_t value =
            table_[probe_from(home[static_cast<std::size_t>(o)], key[0] + off.x, key[1] + off.y,
                              key[2] + off.z)]
                .value;
        if (value == kEmpty) continue;
        const Eigen::Vector3f* pts = &points_[(value >> kCountBits) * stride];
        const std::uint32_t count = value & kCountMask;
        const auto* bytes = reinterpret_cast<const char*>(pts);
        for (std::size_t b = 0; b < count * sizeof(Eigen::Vector3f); b += 64)
            prefetch_read(bytes + b);
        cells[static_cast<std::size_t>(num_cells++)] = CellRef{pts, count, box2};
    }

    // Phase 3: exact k nearest over the resolved cells, nearest cells first.
    const float qx = query_world.x();
    const float qy = query_world.y();
    const float qz = query_world.z();
    Eigen::Vector3f* best_p = out->points.data();
    float* best_d2 = out->dist2_m2.data();
    int found = 0;
    float worst2 = bound2;  // a candidate must not be farther than this to enter
    for (int c = 0; c < num_cells; ++c) {
        const CellRef& cell = cells[static_cast<std::size_t>(c)];
        if (cell.box2 > worst2) continue;
        for (std::uint32_t i = 0; i < cell.count; ++i) {
            const Eigen::Vector3f& p = cell.points[i];
            const float dx = p.x() - qx;
            const float dy = p.y() - qy;
            const float dz = p.z() - qz;
            const float d2 = dx * dx + dy * dy + dz * dz;
            if (d2 > worst2) continue;
            int j = 0;
            if (found < k) {
                j = found++;
            } else if (closer(d2, p, best_d2[k - 1], best_p[k - 1])) {
                j = k - 1;
            } else {
                continue;
            }
            // Insertion into the sorted prefix (k <= 8, so a linear shift is the fastest).
            while (j > 0 && closer(d2, p, best_d2[j - 1], best_p[j - 1])) {
                best_d2[j] = best_d2[j - 1];
                best_p[j] = best_p[j - 1];
                --j;
            }
            best_d2[j] = d2;
            best_p[j] = p;
            if (found == k) worst2 = best_d2[k - 1];
        }
    }
    out->count = found;
}

}  // namespace plumb::core
