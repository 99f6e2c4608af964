// Incremental voxel hash map (iVox-like) for k-NN of LiDAR points in the world frame
// (DESIGN.md §2 "Map").
//
// Storage: an open-addressing hash table (linear probing, backward-shift deletion, load factor
// <= 1/2) maps an integer cell key (ix, iy, iz) = floor(p / voxel_size_m) to a cell of a fixed
// pool; each cell owns a fixed slice of max_points_per_voxel points in one flat float array.
// An intrusive doubly linked list keeps the cells in least-recently-used order; a full pool
// evicts its least recently used cell. Every buffer is sized in the constructor, so insert(),
// knn() and clear() never allocate.
//
// On-map downsampling (FAST-LIO2 map_incremental): the sub-voxel of a point is
// floor(p / filter_size_map_m), on a global grid independent of the hash cells. A new point is
// stored only if no point already in the map lies in the same sub-voxel and its cell is not
// full. filter_size_map_m <= 0 disables the sub-voxel test (only full cells reject). A sub-voxel
// may straddle cell faces when the filter size does not divide the voxel size; every cell it
// overlaps is searched, up to (filter/voxel + 1)^3 cells per inserted point, so a filter much
// coarser than the voxel makes insert() slow (the usual choice, filter <= voxel, costs 1 to 8).
//
// Thread contract: knn() and the other const members only read, so any number of threads may
// call them concurrently; insert() and clear() need exclusive access.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "plumb/core/config.hpp"

namespace plumb::core {

inline constexpr int kMaxNeighbors = 8;

// Result of one k-NN query: neighbours sorted by ascending squared distance (ties broken by
// the point's coordinates, x then y then z, so results never depend on thread count or on the
// order in which points were stored).
struct Neighbors {
    int count = 0;
    std::array<Eigen::Vector3f, kMaxNeighbors> points;
    std::array<float, kMaxNeighbors> dist2_m2{};
};

// How a scan point finds its plane (MapConfig::matcher).
enum class Matcher : std::uint8_t {
    kKnn,            // k-NN over the nearby cells and a plane fit per query
    kVoxelPlane,     // the plane maintained by the point's cell
    kVoxelPlaneKnn,  // that plane; k-NN where the cell has none
};
// Parses "knn", "voxel_plane", "voxel_plane_knn"; false for anything else.
bool parse_matcher(const std::string& name, Matcher* out) noexcept;

// A cell's maintained plane in the world frame: n . p + offset_m = 0, |n| = 1.
struct CellPlane {
    Eigen::Vector3d normal_world = Eigen::Vector3d::Zero();
    double offset_m = 0.0;
};

class VoxelMap {
  public:
    // Limits imposed by the packed hash slot (cell index and point count share 32 bits).
    static constexpr int kMaxPointsPerVoxelLimit = 255;
    static constexpr std::size_t kMaxCapacityVoxelsLimit = (std::size_t{1} << 24) - 1;

    // Throws std::invalid_argument (naming the field) for a configuration it cannot act on:
    // voxel_size_m not finite and > 0, filter_size_map_m not finite, max_points_per_voxel
    // outside [1, 255], capacity_voxels outside [1, 2^24 - 1], nearby not 1, 7, 19 or 27.
    explicit VoxelMap(const MapConfig& config);

    VoxelMap(const VoxelMap&) = delete;
    VoxelMap& operator=(const VoxelMap&) = delete;
    // A moved-from map is empty with zero capacity: insert() stores nothing, knn() finds nothing.
    VoxelMap(VoxelMap&& other) noexcept;
    VoxelMap& operator=(VoxelMap&& other) noexcept;
    ~VoxelMap() = default;

    // Removes every point and cell; keeps the storage. evictions() and invalid_points() too
    // are reset.
    void clear() noexcept;

    // Adds world-frame points with on-map downsampling: a point is skipped when its cell is
    // full or an existing point lies in the same filter_size_map sub-voxel. Every point's cell,
    // if it exists or is created, becomes the most recently used one (in input order); when
    // the pool is full the least recently used cell is evicted to make room. Non-finite points
    // and points beyond +-2^30 cells from the origin are skipped and counted in
    // invalid_points(). Returns the number of points actually stored.
    std::size_t insert(const Eigen::Vector3f* points_world, std::size_t count) noexcept;

    // Up to k (clamped to kMaxNeighbors) nearest points to `query_world` among the configured
    // nearby cells with distance <= max_dist_m, exact within that neighbourhood. k <= 0, a
    // negative or NaN max_dist_m or a non-finite query give count 0. Does not change LRU
    // order (const, safe from many threads).
    void knn(const Eigen::Vector3f& query_world, int k, float max_dist_m,
             Neighbors* out) const noexcept;

    // With a voxel_plane matcher every cell keeps the moments (count, sum, sum of outer
    // products) of the first plane_max_points valid points insert() gave it, stored or not
    // (a point the downsampling drops still refines the plane), and the PCA plane of those
    // moments: valid once plane_min_points points were seen, the neighbourhood is not
    // line-like, and every point the cell stores lies within plane_threshold_m of it.
    // insert() refits, at its end, the cells whose moments or points it changed.
    // cell_plane() writes the plane of the cell containing `query_world` and returns true when
    // that cell exists and holds a valid plane; false otherwise (also for a knn map, which
    // maintains none). One hash probe, const, safe from many threads.
    bool cell_plane(const Eigen::Vector3f& query_world, CellPlane* out) const noexcept;

    Matcher matcher() const noexcept { return matcher_; }
    // Cell plane fits done by insert() since clear() (voxel_plane matchers only).
    std::size_t plane_refits() const noexcept { return plane_refits_; }

    std::size_t num_points() const noexcept { return num_points_; }
    std::size_t num_voxels() const noexcept { return num_cells_; }
    std::size_t capacity_voxels() const noexcept { return capacity_cells_; }
    std::size_t evictions() const noexcept { return evictions_; }
    // Points insert() refused as bad input (non-finite or out of key range) since clear().
    std::size_t invalid_points() const noexcept { return invalid_points_; }

    // Visits every stored point (for saving the map) as f(const Eigen::Vector3f&). The order
    // (hash slot order, then storage order in the cell) is a function of the insert sequence
    // alone, so identical sequences visit identical points in identical order.
    template <class F>
    void for_each_point(F&& f) const;

  private:
    // One hash slot: the cell key and, packed, the pool index of its cell (high 24 bits) and
    // the number of points it holds (low 8 bits). Keeping the count here lets knn() reach a
    // cell's points with one table probe and no look-up in the cell metadata.
    struct Slot {
        std::int32_t x;
        std::int32_t y;
        std::int32_t z;
        std::uint32_t value;
    };
    static_assert(sizeof(Slot) == 16, "four hash slots per cache line");

    // Pool metadata of a cell: its key (to find its slot on eviction) and its LRU links.
    struct CellMeta {
        std::int32_t x;
        std::int32_t y;
        std::int32_t z;
        std::uint32_t prev;  // towards the most recently used end; kNone at the head
        std::uint32_t next;  // towards the least recently used end; kNone at the tail
    };

    static constexpr std::uint32_t kEmpty = 0xFFFFFFFFU;
    static constexpr std::uint32_t kNone = 0xFFFFFFFFU;
    static constexpr int kCountBits = 8;
    static constexpr std::uint32_t kCountMask = (1U << kCountBits) - 1U;

    std::size_t home_slot(std::int32_t x, std::int32_t y, std::int32_t z) const noexcept;
    // Slot holding the key, or the empty slot where the probe for it stopped.
    std::size_t probe(std::int32_t x, std::int32_t y, std::int32_t z) const noexcept;
    // The same, starting from the key's home slot (knn() hashes all its cells up front).
    std::size_t probe_from(std::size_t slot, std::int32_t x, std::int32_t y,
                           std::int32_t z) const noexcept;
    void erase_slot(std::size_t slot) noexcept;
    void lru_unlink(std::uint32_t cell) noexcept;
    void lru_push_front(std::uint32_t cell) noexcept;
    void lru_touch(std::uint32_t cell) noexcept;
    // Evicts the least recently used cell and returns its pool index for reuse.
    std::uint32_t evict_lru() noexcept;
    // True when a stored point lies in the filter sub-voxel (sx, sy, sz).
    bool sub_voxel_occupied(const std::int64_t sub[3]) const noexcept;
    // Adds p (in cell `key`) to the moments of `cell` while it has seen fewer than
    // plane_max_points points, and queues the cell for the plane refit at the end of insert()
    // when its moments or (p stored) its points changed.
    void add_to_plane(std::uint32_t cell, const std::int32_t key[3], const Eigen::Vector3f& p,
                      bool stored) noexcept;
    void mark_plane_dirty(std::uint32_t cell) noexcept;
    void fit_cell_plane(std::uint32_t cell) noexcept;
    void refit_dirty_planes() noexcept;
    void reset_storage() noexcept;

    // Configuration, validated in the constructor.
    double voxel_size_m_ = 0.0;
    double inv_voxel_size_ = 0.0;
    double filter_size_m_ = 0.0;
    double inv_filter_size_ = 0.0;
    double filter_to_voxel_ = 0.0;  // filter_size_map_m / voxel_size_m
    int max_points_per_cell_ = 0;
    int nearby_ = 0;
    std::size_t capacity_cells_ = 0;
    Matcher matcher_ = Matcher::kKnn;
    int plane_min_points_ = 0;
    double plane_threshold_m_ = 0.0;

    // Storage, sized once.
    std::vector<Slot> table_;  // power of two >= 2 * capacity_cells_
    std::size_t table_mask_ = 0;
    std::vector<CellMeta> cells_;          // capacity_cells_
    std::vector<Eigen::Vector3f> points_;  // capacity_cells_ * max_points_per_cell_
    // Moments of the points a cell has seen, relative to its lower corner (precision).
    struct CellMoments {
        double count;
        double sum[3];
        double outer[6];  // xx, xy, xz, yy, yz, zz
    };

    // voxel_plane matchers only (empty for knn): per cell its moments, its plane, whether it
    // is valid (bit 0) and queued for a refit (bit 1), and the queue of cells to refit.
    int plane_max_points_ = 0;
    std::vector<CellMoments> moments_;
    std::vector<CellPlane> planes_;
    std::vector<std::uint8_t> plane_flags_;
    std::vector<std::uint32_t> dirty_cells_;
    std::size_t num_dirty_ = 0;
    std::size_t plane_refits_ = 0;

    // State.
    std::size_t num_cells_ = 0;  // cells in use; pool indices [0, num_cells_) until full
    std::size_t num_points_ = 0;
    std::size_t evictions_ = 0;
    std::size_t invalid_points_ = 0;
    std::uint32_t lru_head_ = kNone;  // most recently used
    std::uint32_t lru_tail_ = kNone;  // least recently used
};

template <class F>
void VoxelMap::for_each_point(F&& f) const {
    const std::size_t stride = static_cast<std::size_t>(max_points_per_cell_);
    for (const Slot& slot : table_) {
        if (slot.value == kEmpty) continue;
        const std::size_t base = static_cast<std::size_t>(slot.value >> kCountBits) * stride;
        const std::size_t count = slot.value & kCountMask;
        for (std::size_t i = 0; i < count; ++i) f(points_[base + i]);
    }
}

}  // namespace plumb::core
