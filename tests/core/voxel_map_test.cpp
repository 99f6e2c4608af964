// Tests of the incremental voxel hash map (DESIGN.md §2 "Map"): exact k-NN within the
// neighbourhood against brute force, on-map downsampling, LRU eviction, zero allocations after
// construction, boundedness over a long trajectory, determinism.
#include "plumb/core/voxel_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include "common/counting_new.hpp"

using plumb::test_support::g_allocations;

namespace plumb::core {
namespace {

using Vec = Eigen::Vector3f;

MapConfig make_config(double voxel_m, double filter_m, int max_points, std::size_t capacity,
                      int nearby) {
    MapConfig config;
    config.voxel_size_m = voxel_m;
    config.filter_size_map_m = filter_m;
    config.max_points_per_voxel = max_points;
    config.capacity_voxels = capacity;
    config.nearby = nearby;
    return config;
}

std::vector<Vec> stored_points(const VoxelMap& map) {
    std::vector<Vec> pts;
    map.for_each_point([&](const Vec& p) { pts.push_back(p); });
    return pts;
}

// The same float formula as the map, so distances compare exactly.
float dist2(const Vec& p, const Vec& q) {
    const float dx = p.x() - q.x();
    const float dy = p.y() - q.y();
    const float dz = p.z() - q.z();
    return dx * dx + dy * dy + dz * dz;
}

struct Candidate {
    float d2;
    Vec p;
};

bool candidate_less(const Candidate& a, const Candidate& b) {
    return std::make_tuple(a.d2, a.p.x(), a.p.y(), a.p.z()) <
           std::make_tuple(b.d2, b.p.x(), b.p.y(), b.p.z());
}

std::int64_t cell_of(float v, double voxel_m) {
    return static_cast<std::int64_t>(std::floor(static_cast<double>(v) * (1.0 / voxel_m)));
}

// Brute force over `cloud`, restricted to the cells of the nearby set: 1 = centre, 7 = at
// most one non-zero offset, 19 = at most two, 27 = all.
std::vector<Candidate> brute_force(const std::vector<Vec>& cloud, const Vec& q, int k,
                                   float max_dist_m, double voxel_m, int nearby) {
    const int max_nonzero = nearby == 1 ? 0 : nearby == 7 ? 1 : nearby == 19 ? 2 : 3;
    std::vector<Candidate> all;
    for (const Vec& p : cloud) {
        int nonzero = 0;
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
            const std::int64_t d = cell_of(p[a], voxel_m) - cell_of(q[a], voxel_m);
            if (d < -1 || d > 1) inside = false;
            nonzero += d != 0 ? 1 : 0;
        }
        if (!inside || nonzero > max_nonzero) continue;
        const float d2 = dist2(p, q);
        if (d2 <= max_dist_m * max_dist_m) all.push_back({d2, p});
    }
    std::sort(all.begin(), all.end(), candidate_less);
    if (all.size() > static_cast<std::size_t>(k)) all.resize(static_cast<std::size_t>(k));
    return all;
}

void expect_same(const Neighbors& got, const std::vector<Candidate>& want, const char* what) {
    ASSERT_EQ(got.count, static_cast<int>(want.size())) << what;
    for (int i = 0; i < got.count; ++i) {
        EXPECT_EQ(got.dist2_m2[i], want[i].d2) << what << " rank " << i;
        EXPECT_EQ(got.points[i], want[i].p) << what << " rank " << i;
    }
}

std::vector<Vec> random_cloud(std::uint32_t seed, int n, float extent_m) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-extent_m, extent_m);
    std::vector<Vec> cloud;
    cloud.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) cloud.emplace_back(u(rng), u(rng), u(rng));
    return cloud;
}

TEST(VoxelMapKnn, MatchesBruteForceWithinTheNeighbourhood) {
    // Voxel 1 m and max distance <= 1 m with nearby = 27: every true neighbour lies in the
    // 27 cells, so the map must equal brute force over the whole cloud.
    for (std::uint32_t seed : {1U, 2U, 3U, 4U, 5U}) {
        const std::vector<Vec> cloud = random_cloud(seed, 4000, 6.0F);
        VoxelMap map(make_config(1.0, 0.0, 64, 5000, 27));
        ASSERT_EQ(map.insert(cloud.data(), cloud.size()), cloud.size());
        const std::vector<Vec> queries = random_cloud(seed + 100, 300, 6.5F);
        Neighbors nn;
        for (const Vec& q : queries) {
            for (int k = 1; k <= 5; ++k) {
                for (float max_dist : {0.1F, 0.3F, 0.6F, 1.0F}) {
                    map.knn(q, k, max_dist, &nn);
                    const auto want = brute_force(cloud, q, k, max_dist, 1e9, 27);
                    expect_same(nn, want, "nearby 27");
                    if (HasFatalFailure()) return;
                }
            }
        }
    }
}

TEST(VoxelMapKnn, ExactOverTheConfiguredCellsForEveryNearbySet) {
    // Unbounded distance: the result is the k nearest of exactly the configured cells, which
    // checks the offset table and that the face-distance pruning never drops a neighbour.
    const std::vector<Vec> cloud = random_cloud(7, 3000, 4.0F);
    const std::vector<Vec> queries = random_cloud(8, 400, 4.0F);
    const float inf = std::numeric_limits<float>::infinity();
    for (int nearby : {1, 7, 19, 27}) {
        VoxelMap map(make_config(1.0, 0.0, 128, 1000, nearby));
        ASSERT_EQ(map.insert(cloud.data(), cloud.size()), cloud.size());
        Neighbors nn;
        for (const Vec& q : queries) {
            for (int k : {1, 5, kMaxNeighbors}) {
                map.knn(q, k, inf, &nn);
                expect_same(nn, brute_force(cloud, q, k, inf, 1.0, nearby), "nearby set");
                if (HasFatalFailure()) return;
            }
        }
    }
}

TEST(VoxelMapKnn, EqualDistancesAreOrderedByCoordinatesWhateverTheInsertOrder) {
    const float r = 0.25F;
    std::vector<Vec> star = {{r, 0, 0}, {0, 0, -r}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}, {0, 0, r}};
    std::vector<Vec> reversed(star.rbegin(), star.rend());
    VoxelMap a(make_config(1.0, 0.0, 20, 100, 27));
    VoxelMap b(make_config(1.0, 0.0, 20, 100, 27));
    a.insert(star.data(), star.size());
    b.insert(reversed.data(), reversed.size());
    Neighbors na;
    Neighbors nb;
    a.knn(Vec::Zero(), 3, 1.0F, &na);
    b.knn(Vec::Zero(), 3, 1.0F, &nb);
    ASSERT_EQ(na.count, 3);
    ASSERT_EQ(nb.count, 3);
    const Vec expected[3] = {{-r, 0, 0}, {0, -r, 0}, {0, 0, -r}};
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(na.points[i], expected[i]) << i;
        EXPECT_EQ(nb.points[i], expected[i]) << i;
        EXPECT_EQ(na.dist2_m2[i], r * r);
    }
}

TEST(VoxelMapKnn, BadArgumentsGiveNoNeighbours) {
    VoxelMap map(make_config(0.5, 0.0, 20, 100, 7));
    const std::vector<Vec> cloud = random_cloud(3, 200, 1.0F);
    map.insert(cloud.data(), cloud.size());
    Neighbors nn;
    map.knn(Vec::Zero(), 0, 1.0F, &nn);
    EXPECT_EQ(nn.count, 0);
    map.knn(Vec::Zero(), 3, -1.0F, &nn);
    EXPECT_EQ(nn.count, 0);
    map.knn(Vec::Zero(), 3, std::numeric_limits<float>::quiet_NaN(), &nn);
    EXPECT_EQ(nn.count, 0);
    map.knn(Vec(std::numeric_limits<float>::quiet_NaN(), 0, 0), 3, 1.0F, &nn);
    EXPECT_EQ(nn.count, 0);
    map.knn(Vec(1e30F, 0, 0), 3, 1.0F, &nn);  // beyond the key range
    EXPECT_EQ(nn.count, 0);
    map.knn(Vec::Zero(), 100, 10.0F, &nn);  // k clamps to kMaxNeighbors
    EXPECT_EQ(nn.count, kMaxNeighbors);
    map.knn(Vec::Zero(), 3, 10.0F, nullptr);  // must not crash
}

TEST(VoxelMapKnn, ConcurrentQueriesMatchSerialOnes) {
    VoxelMap map(make_config(0.5, 0.1, 20, 20000, 7));
    const std::vector<Vec> cloud = random_cloud(41, 50000, 10.0F);
    map.insert(cloud.data(), cloud.size());
    const std::vector<Vec> queries = random_cloud(42, 5000, 10.0F);
    std::vector<Neighbors> serial(queries.size());
    for (std::size_t i = 0; i < queries.size(); ++i) map.knn(queries[i], 5, 1.0F, &serial[i]);

    constexpr int kThreads = 4;
    std::vector<std::vector<Neighbors>> parallel(kThreads, std::vector<Neighbors>(queries.size()));
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            // Each thread walks the queries from a different start, so the threads overlap.
            const std::size_t n = queries.size();
            for (std::size_t j = 0; j < n; ++j) {
                const std::size_t i = (j + static_cast<std::size_t>(t) * n / kThreads) % n;
                map.knn(queries[i], 5, 1.0F, &parallel[static_cast<std::size_t>(t)][i]);
            }
        });
    }
    for (std::thread& th : threads) th.join();
    int total = 0;
    for (int t = 0; t < kThreads; ++t) {
        for (std::size_t i = 0; i < queries.size(); ++i) {
            const Neighbors& a = serial[i];
            const Neighbors& b = parallel[static_cast<std::size_t>(t)][i];
            ASSERT_EQ(a.count, b.count);
            for (int r = 0; r < a.count; ++r) {
                ASSERT_EQ(a.points[r], b.points[r]);
                ASSERT_EQ(a.dist2_m2[r], b.dist2_m2[r]);
            }
            total += a.count;
        }
    }
    EXPECT_GT(total, 0);
}

TEST(VoxelMapInsert, RejectsNonFiniteAndOutOfRangePointsWithACount) {
    VoxelMap map(make_config(0.5, 0.5, 20, 100, 7));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    const std::vector<Vec> pts = {
        {nan, 0, 0}, {0, inf, 0}, {0, 0, -inf}, {1e30F, 0, 0}, {1.0F, 2.0F, 3.0F}};
    EXPECT_EQ(map.insert(pts.data(), pts.size()), 1U);
    EXPECT_EQ(map.invalid_points(), 4U);
    EXPECT_EQ(map.num_points(), 1U);
    EXPECT_EQ(map.insert(nullptr, 3), 0U);
    EXPECT_EQ(map.invalid_points(), 7U);
    map.clear();
    EXPECT_EQ(map.invalid_points(), 0U);
    EXPECT_EQ(map.num_points(), 0U);
    EXPECT_EQ(map.num_voxels(), 0U);
}

TEST(VoxelMapConfig, RejectsConfigurationsItCannotActOn) {
    EXPECT_THROW(VoxelMap(make_config(0.0, 0.5, 20, 100, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(std::nan(""), 0.5, 20, 100, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, std::nan(""), 20, 100, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, 0.5, 0, 100, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, 0.5, 256, 100, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, 0.5, 20, 0, 7)), std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, 0.5, 20, std::size_t{1} << 24, 7)),
                 std::invalid_argument);
    EXPECT_THROW(VoxelMap(make_config(0.5, 0.5, 20, 100, 8)), std::invalid_argument);
    const VoxelMap defaults{MapConfig{}};
    EXPECT_EQ(defaults.capacity_voxels(), MapConfig{}.capacity_voxels);
}

TEST(VoxelMapInsert, MovedFromMapIsEmptyAndHarmless) {
    VoxelMap a(make_config(0.5, 0.0, 20, 100, 7));
    const Vec p(0.1F, 0.1F, 0.1F);
    a.insert(&p, 1);
    VoxelMap b(std::move(a));
    EXPECT_EQ(b.num_points(), 1U);
    EXPECT_EQ(a.capacity_voxels(), 0U);  // NOLINT(bugprone-use-after-move): documented state
    EXPECT_EQ(a.insert(&p, 1), 0U);
    Neighbors nn;
    a.knn(p, 1, 1.0F, &nn);
    EXPECT_EQ(nn.count, 0);
    b.knn(p, 1, 1.0F, &nn);
    EXPECT_EQ(nn.count, 1);
}

TEST(VoxelMapDownsampling, OnePointPerFilterSubVoxel) {
    VoxelMap map(make_config(1.0, 0.5, 3, 100, 7));
    const std::vector<Vec> same = {{0.1F, 0.1F, 0.1F}, {0.2F, 0.3F, 0.4F}};
    EXPECT_EQ(map.insert(same.data(), same.size()), 1U);
    EXPECT_EQ(map.num_points(), 1U);
    ASSERT_EQ(stored_points(map).size(), 1U);
    EXPECT_EQ(stored_points(map)[0], same[0]);  // the first one stays

    // floor, not truncation: (-0.1) and (-0.4) share sub-voxel -1, (0.1) is in sub-voxel 0.
    const std::vector<Vec> negative = {{-0.1F, 0.1F, 0.1F}, {-0.4F, 0.2F, 0.2F}};
    EXPECT_EQ(map.insert(negative.data(), negative.size()), 1U);
    EXPECT_EQ(map.num_points(), 2U);
    EXPECT_EQ(map.num_voxels(), 2U);
}

TEST(VoxelMapDownsampling, FullCellRejectsNewSubVoxels) {
    VoxelMap map(make_config(1.0, 0.5, 3, 100, 7));
    // Four different sub-voxels of cell (0, 0, 0); only three fit.
    const std::vector<Vec> pts = {
        {0.1F, 0.1F, 0.1F}, {0.6F, 0.1F, 0.1F}, {0.1F, 0.6F, 0.1F}, {0.6F, 0.6F, 0.6F}};
    EXPECT_EQ(map.insert(pts.data(), pts.size()), 3U);
    EXPECT_EQ(map.num_points(), 3U);
    EXPECT_EQ(map.num_voxels(), 1U);
    const Vec other_cell(1.1F, 0.1F, 0.1F);
    EXPECT_EQ(map.insert(&other_cell, 1), 1U);
    EXPECT_EQ(map.num_points(), 4U);
}

TEST(VoxelMapDownsampling, SubVoxelGridIsGlobalAcrossCellFaces) {
    // filter 0.3 m does not divide voxel 1 m: sub-voxel x in [0.9, 1.2) straddles cells 0 and 1,
    // so whichever point comes second is rejected, whichever cell it falls in.
    const Vec in_cell_0(0.95F, 0.1F, 0.1F);
    const Vec in_cell_1(1.05F, 0.1F, 0.1F);
    const Vec next_sub_voxel(1.25F, 0.1F, 0.1F);
    for (const bool cell_0_first : {true, false}) {
        VoxelMap map(make_config(1.0, 0.3, 20, 100, 7));
        const Vec& first = cell_0_first ? in_cell_0 : in_cell_1;
        const Vec& second = cell_0_first ? in_cell_1 : in_cell_0;
        EXPECT_EQ(map.insert(&first, 1), 1U);
        EXPECT_EQ(map.insert(&second, 1), 0U) << "cell 0 first: " << cell_0_first;
        EXPECT_EQ(map.insert(&next_sub_voxel, 1), 1U);
        EXPECT_EQ(map.num_points(), 2U);
    }
}

TEST(VoxelMapDownsampling, DisabledFilterKeepsDuplicates) {
    VoxelMap map(make_config(1.0, 0.0, 3, 100, 7));
    const std::vector<Vec> pts(5, Vec(0.5F, 0.5F, 0.5F));
    EXPECT_EQ(map.insert(pts.data(), pts.size()), 3U);  // only the cell limit applies
}

// Cell x indices present in a map of points at y = z = 0.5 with 1 m voxels.
std::set<int> cells_present(const VoxelMap& map) {
    std::set<int> cells;
    map.for_each_point([&](const Vec& p) { cells.insert(static_cast<int>(std::floor(p.x()))); });
    return cells;
}

Vec in_cell(int x, float dx = 0.5F) { return Vec(static_cast<float>(x) + dx, 0.5F, 0.5F); }

TEST(VoxelMapLru, EvictsTheLeastRecentlyUsedCell) {
    VoxelMap map(make_config(1.0, 0.0, 4, 3, 1));
    for (int x : {0, 1, 2}) {
        const Vec p = in_cell(x);
        map.insert(&p, 1);
    }
    EXPECT_EQ(map.num_voxels(), 3U);
    EXPECT_EQ(map.evictions(), 0U);
    const Vec d = in_cell(3);
    map.insert(&d, 1);  // evicts cell 0
    EXPECT_EQ(cells_present(map), (std::set<int>{1, 2, 3}));
    EXPECT_EQ(map.evictions(), 1U);
    EXPECT_EQ(map.num_voxels(), 3U);
    Neighbors nn;
    map.knn(in_cell(0), 1, 10.0F, &nn);
    EXPECT_EQ(nn.count, 0);

    const Vec touch_1 = in_cell(1, 0.6F);  // cell 1 becomes the most recent
    map.insert(&touch_1, 1);
    const Vec e = in_cell(4);
    map.insert(&e, 1);  // evicts cell 2, the least recent now
    EXPECT_EQ(cells_present(map), (std::set<int>{1, 3, 4}));
    EXPECT_EQ(map.evictions(), 2U);
    EXPECT_EQ(map.num_points(), 4U);  // 2 in cell 1, 1 each in cells 3 and 4
    map.knn(in_cell(1), 4, 10.0F, &nn);
    EXPECT_EQ(nn.count, 2);
}

TEST(VoxelMapLru, ARejectedPointStillRefreshesItsCell) {
    VoxelMap map(make_config(1.0, 0.5, 4, 2, 1));
    const Vec a = in_cell(0);
    const Vec b = in_cell(1);
    map.insert(&a, 1);
    map.insert(&b, 1);
    const Vec a_duplicate = in_cell(0, 0.55F);  // same sub-voxel as `a`: not stored
    EXPECT_EQ(map.insert(&a_duplicate, 1), 0U);
    const Vec c = in_cell(2);
    map.insert(&c, 1);  // cell 0 was touched last, so cell 1 goes
    EXPECT_EQ(cells_present(map), (std::set<int>{0, 2}));
}

TEST(VoxelMapLru, ClearEmptiesAndTheMapIsReusable) {
    VoxelMap map(make_config(1.0, 0.0, 4, 2, 1));
    for (int x = 0; x < 5; ++x) {
        const Vec p = in_cell(x);
        map.insert(&p, 1);
    }
    EXPECT_EQ(map.evictions(), 3U);
    map.clear();
    EXPECT_EQ(map.num_voxels(), 0U);
    EXPECT_EQ(map.num_points(), 0U);
    EXPECT_EQ(map.evictions(), 0U);
    EXPECT_TRUE(stored_points(map).empty());
    const Vec p = in_cell(7);
    EXPECT_EQ(map.insert(&p, 1), 1U);
    EXPECT_EQ(cells_present(map), (std::set<int>{7}));
}

TEST(VoxelMapAllocation, InsertKnnAndClearNeverAllocate) {
    // Sanity: the counter does see allocations, so a zero below means something.
    // The pointer escapes through a volatile, so the new/delete pair cannot be elided.
    static int* volatile escaped = nullptr;
    const std::size_t before_probe = g_allocations.load();
    escaped = new int(3);
    delete escaped;
    ASSERT_EQ(g_allocations.load(), before_probe + 1);

    VoxelMap map(make_config(0.5, 0.2, 10, 500, 7));  // small: evictions happen too
    const std::vector<Vec> cloud = random_cloud(11, 20000, 15.0F);
    const std::vector<Vec> queries = random_cloud(12, 1000, 15.0F);
    Neighbors nn;
    std::size_t stored = 0;
    int found = 0;

    const std::size_t before = g_allocations.load();
    for (int iter = 0; iter < 4000; ++iter) {
        const std::size_t offset = static_cast<std::size_t>(iter % 200) * 100;
        stored += map.insert(cloud.data() + offset, 100);
        for (int j = 0; j < 20; ++j) {
            map.knn(queries[static_cast<std::size_t>((iter * 20 + j) % 1000)], 5, 1.0F, &nn);
            found += nn.count;
        }
        if (iter % 1000 == 999) map.clear();
    }
    const std::size_t allocations = g_allocations.load() - before;
    EXPECT_EQ(allocations, 0U);
    EXPECT_GT(stored, 0U);  // the loop did real work
    EXPECT_GT(found, 0);
}

TEST(VoxelMapLongRun, StraightTrajectoryStaysBoundedAndFindsEveryStoredPoint) {
    // 2M points along 5 km of straight road, 3 m x 3 m cross-section: ~360k cells pass through
    // a pool of 4096, so the table sees hundreds of thousands of backward-shift deletions.
    const std::size_t capacity = 4096;
    VoxelMap map(make_config(0.5, 0.25, 8, capacity, 27));
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> jitter(-1.5F, 1.5F);
    const int total = 2000000;
    const int batch = 2000;
    std::vector<Vec> scan(batch);
    for (int start = 0; start < total; start += batch) {
        for (int i = 0; i < batch; ++i) {
            const double along_m = 5000.0 * static_cast<double>(start + i) / total;
            scan[static_cast<std::size_t>(i)] =
                Vec(static_cast<float>(along_m), jitter(rng), jitter(rng));
        }
        map.insert(scan.data(), scan.size());
        ASSERT_LE(map.num_voxels(), capacity);
    }
    EXPECT_EQ(map.num_voxels(), capacity);
    EXPECT_GT(map.evictions(), 300000U);

    // Every stored point must still be reachable through the table.
    const std::vector<Vec> pts = stored_points(map);
    ASSERT_EQ(pts.size(), map.num_points());
    Neighbors nn;
    for (const Vec& p : pts) {
        map.knn(p, 1, 0.0F, &nn);
        ASSERT_EQ(nn.count, 1);
        ASSERT_EQ(nn.points[0], p);
    }
    // The start of the road is long gone.
    map.knn(Vec(0.0F, 0.0F, 0.0F), 5, 10.0F, &nn);
    EXPECT_EQ(nn.count, 0);
    // Queries near the end agree with brute force over what is stored.
    std::uniform_real_distribution<float> along_end(4990.0F, 5000.0F);
    for (int i = 0; i < 500; ++i) {
        const Vec q(along_end(rng), jitter(rng), jitter(rng));
        map.knn(q, 5, 0.5F, &nn);
        expect_same(nn, brute_force(pts, q, 5, 0.5F, 1e9, 27), "long run");
        if (HasFatalFailure()) return;
    }
}

TEST(VoxelMapDeterminism, IdenticalInsertSequencesGiveIdenticalMaps) {
    const std::vector<Vec> cloud = random_cloud(31, 30000, 20.0F);
    VoxelMap a(make_config(0.5, 0.25, 6, 3000, 7));
    VoxelMap b(make_config(0.5, 0.25, 6, 3000, 7));
    for (std::size_t start = 0; start < cloud.size(); start += 1000) {
        EXPECT_EQ(a.insert(cloud.data() + start, 1000), b.insert(cloud.data() + start, 1000));
    }
    EXPECT_GT(a.evictions(), 0U);
    EXPECT_EQ(a.evictions(), b.evictions());
    const std::vector<Vec> pa = stored_points(a);
    const std::vector<Vec> pb = stored_points(b);
    ASSERT_EQ(pa.size(), a.num_points());
    ASSERT_EQ(pa, pb);  // same points in the same order
    Neighbors na;
    Neighbors nb;
    for (const Vec& q : random_cloud(32, 500, 20.0F)) {
        a.knn(q, 5, 1.0F, &na);
        b.knn(q, 5, 1.0F, &nb);
        ASSERT_EQ(na.count, nb.count);
        for (int i = 0; i < na.count; ++i) {
            EXPECT_EQ(na.points[i], nb.points[i]);
            EXPECT_EQ(na.dist2_m2[i], nb.dist2_m2[i]);
        }
    }
}

// ---- Maintained cell planes (MapConfig::matcher voxel_plane, issue 19) ----

MapConfig plane_config(std::size_t capacity = 1000) {
    MapConfig config = make_config(1.0, 0.25, 20, capacity, 19);
    config.matcher = "voxel_plane";
    config.plane_min_points = 5;
    config.plane_threshold_m = 0.1;
    return config;
}

// Points of the plane z = 0.3 + 0.2 x over the cell [0, 1)^3, on the 0.25 m sub-voxel grid
// (one per sub-voxel column, so downsampling keeps every one).
std::vector<Vec> tilted_patch() {
    std::vector<Vec> pts;
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            const float x = 0.125F + 0.25F * static_cast<float>(i);
            const float y = 0.125F + 0.25F * static_cast<float>(j);
            pts.emplace_back(x, y, 0.3F + 0.2F * x);
        }
    }
    return pts;
}

TEST(VoxelMapPlanes, ACellKeepsThePlaneOfItsPoints) {
    VoxelMap map(plane_config());
    EXPECT_EQ(map.matcher(), Matcher::kVoxelPlane);
    const std::vector<Vec> pts = tilted_patch();
    ASSERT_EQ(map.insert(pts.data(), pts.size()), pts.size());
    CellPlane plane;
    ASSERT_TRUE(map.cell_plane(Vec(0.9F, 0.1F, 0.5F), &plane));
    // n ~ (-0.2, 0, 1) / |.|, up to sign; every patch point on the plane.
    const Eigen::Vector3d expected = Eigen::Vector3d(-0.2, 0.0, 1.0).normalized();
    EXPECT_NEAR(std::abs(plane.normal_world.dot(expected)), 1.0, 1e-6);
    for (const Vec& p : pts) {
        EXPECT_NEAR(plane.normal_world.dot(p.cast<double>()) + plane.offset_m, 0.0, 1e-5);
    }
    EXPECT_EQ(map.plane_refits(), 1U);  // one cell changed, one fit
    // The neighbouring cell holds nothing: no plane there, nor far away.
    EXPECT_FALSE(map.cell_plane(Vec(1.5F, 0.5F, 0.5F), &plane));
    EXPECT_FALSE(map.cell_plane(Vec(std::nanf(""), 0.5F, 0.5F), &plane));
}

TEST(VoxelMapPlanes, TooFewPointsOrACornerGiveNoPlane) {
    VoxelMap map(plane_config());
    const std::vector<Vec> pts = tilted_patch();
    map.insert(pts.data(), 4);  // below plane_min_points
    CellPlane plane;
    EXPECT_FALSE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
    map.insert(pts.data() + 4, 1);  // the fifth point: now a plane
    EXPECT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
    // A wall through the same cell (x = 0.875, z 0.6 to 0.9): a corner, no plane fits every
    // stored point within 0.1 m, the plane is gone.
    std::vector<Vec> wall;
    for (float y : {0.125F, 0.375F, 0.625F, 0.875F}) {
        wall.emplace_back(0.875F, y, 0.625F);
        wall.emplace_back(0.875F, y, 0.875F);
    }
    map.insert(wall.data(), wall.size());
    EXPECT_FALSE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
}

TEST(VoxelMapPlanes, OnlyChangedCellsAreRefittedAndDroppedPointsStillCount) {
    MapConfig config = plane_config();
    config.plane_max_points = 40;
    VoxelMap map(config);
    std::vector<Vec> pts = tilted_patch();
    map.insert(pts.data(), pts.size());
    ASSERT_EQ(map.plane_refits(), 1U);
    CellPlane first;
    ASSERT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &first));
    // The same patch 1 cm higher: every sub-voxel is occupied, so nothing is stored, but the
    // 16 points enter the moments (32 seen < 40): one refit, and the plane moved up 5 mm (the
    // mean of the two patches).
    std::vector<Vec> higher = pts;
    for (Vec& p : higher) p.z() += 0.01F;
    EXPECT_EQ(map.insert(higher.data(), higher.size()), 0U);
    EXPECT_EQ(map.plane_refits(), 2U);
    CellPlane second;
    ASSERT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &second));
    const Eigen::Vector3d on_first(0.5, 0.5, 0.4);  // z = 0.3 + 0.2 x
    EXPECT_NEAR(std::abs(second.normal_world.dot(on_first) + second.offset_m),
                0.005 * std::abs(second.normal_world.z()), 1e-5);
    // 40 points seen after 8 more: the moments are frozen, the plane stays bit-identical.
    map.insert(higher.data(), 8);
    EXPECT_EQ(map.plane_refits(), 3U);
    CellPlane frozen;
    ASSERT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &frozen));
    map.insert(higher.data(), higher.size());
    EXPECT_EQ(map.plane_refits(), 3U);  // nothing changed: no refit
    CellPlane after;
    ASSERT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &after));
    EXPECT_EQ(after.normal_world, frozen.normal_world);
    EXPECT_EQ(after.offset_m, frozen.offset_m);
    // The same patch three cells further: one new cell, one new fit.
    for (Vec& p : pts) p.x() += 3.0F;
    map.insert(pts.data(), pts.size());
    EXPECT_EQ(map.plane_refits(), 4U);
    EXPECT_TRUE(map.cell_plane(Vec(3.5F, 0.5F, 0.9F), &after));
}

TEST(VoxelMapPlanes, AnEvictedCellTakesItsPlaneAlong) {
    VoxelMap map(plane_config(1));  // one cell: the second evicts the first
    std::vector<Vec> pts = tilted_patch();
    map.insert(pts.data(), pts.size());
    CellPlane plane;
    ASSERT_TRUE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
    for (Vec& p : pts) p.y() += 5.0F;
    map.insert(pts.data(), 3);  // the pool's only cell now holds three points of another cell
    EXPECT_FALSE(map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
    EXPECT_FALSE(map.cell_plane(Vec(0.5F, 5.5F, 0.5F), &plane));
    map.insert(pts.data() + 3, pts.size() - 3);
    EXPECT_TRUE(map.cell_plane(Vec(0.5F, 5.5F, 0.5F), &plane));
    EXPECT_EQ(map.evictions(), 1U);
    map.clear();
    EXPECT_FALSE(map.cell_plane(Vec(0.5F, 5.5F, 0.5F), &plane));
    EXPECT_EQ(map.plane_refits(), 0U);
}

TEST(VoxelMapPlanes, KnnMapsKeepNoPlanesAndBadPlaneConfigsAreRefused) {
    VoxelMap knn_map(make_config(1.0, 0.25, 20, 100, 19));
    const std::vector<Vec> pts = tilted_patch();
    knn_map.insert(pts.data(), pts.size());
    CellPlane plane;
    EXPECT_FALSE(knn_map.cell_plane(Vec(0.5F, 0.5F, 0.5F), &plane));
    EXPECT_EQ(knn_map.matcher(), Matcher::kKnn);

    MapConfig bad = plane_config();
    bad.matcher = "kdtree";
    EXPECT_THROW(VoxelMap{bad}, std::invalid_argument);
    bad = plane_config();
    bad.plane_min_points = 2;
    EXPECT_THROW(VoxelMap{bad}, std::invalid_argument);
    bad = plane_config();
    bad.plane_max_points = 4;  // below plane_min_points
    EXPECT_THROW(VoxelMap{bad}, std::invalid_argument);
    bad = plane_config();
    bad.plane_threshold_m = 0.0;
    EXPECT_THROW(VoxelMap{bad}, std::invalid_argument);
    Matcher m = Matcher::kKnn;
    EXPECT_TRUE(parse_matcher("voxel_plane_knn", &m));
    EXPECT_EQ(m, Matcher::kVoxelPlaneKnn);
    EXPECT_FALSE(parse_matcher("VOXEL_PLANE", &m));
}

TEST(VoxelMapPlanes, InsertAndPlaneQueriesNeverAllocateAndRepeatExactly) {
    // A tilted ground (z = 0.1 x, 5 mm of noise) so that most cells hold a plane.
    std::vector<Vec> cloud = random_cloud(21, 20000, 5.0F);
    for (Vec& p : cloud) p.z() = 0.1F * p.x() + 0.001F * p.z();
    const auto run_once = [&](std::size_t* allocations) {
        VoxelMap map(plane_config(300));
        std::vector<double> out;
        out.reserve(4000);
        CellPlane plane;
        const std::size_t before = g_allocations.load();
        for (int iter = 0; iter < 200; ++iter) {
            const std::size_t offset = static_cast<std::size_t>(iter) * 100;
            map.insert(cloud.data() + offset, 100);
            for (int j = 0; j < 20; ++j) {
                const bool found = map.cell_plane(cloud[(offset + 37 * j) % cloud.size()], &plane);
                if (out.size() < out.capacity()) out.push_back(found ? plane.offset_m : -1.0);
            }
        }
        *allocations = g_allocations.load() - before;
        return out;
    };
    std::size_t allocations = 1;
    const std::vector<double> a = run_once(&allocations);
    EXPECT_EQ(allocations, 0U);
    const std::vector<double> b = run_once(&allocations);
    EXPECT_EQ(a, b);  // bit-identical
    EXPECT_GT(std::count_if(a.begin(), a.end(), [](double v) { return v != -1.0; }), 1000);
}

}  // namespace
}  // namespace plumb::core
