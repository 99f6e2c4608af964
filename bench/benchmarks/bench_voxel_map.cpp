// VoxelMap micro-benchmarks (DESIGN.md §2 "Map", §7 budgets): k-NN (k = 5) and insert of a
// 2,000-point scan on a ~100k-point map of a synthetic street (ground plane and two building
// facades) seen by a spinning 32-ring LiDAR driving along it.
//
// Arguments: voxel size and filter size in mm, nearby cells, and (insert) capacity in cells.
// Each knn iteration is one query, so the reported time per iteration is ns per query.
// BM_Matcher (issue 19) times PointToPlane::search, the correspondence step of one IEKF
// iterate, for the k-NN matcher and the maintained voxel planes on the same map and scans.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/voxel_map.hpp"

namespace plumb::bench {
namespace {

using Vec = Eigen::Vector3f;

constexpr double kPi = 3.14159265358979323846;
constexpr double kStreetHalfWidthM = 8.0;  // facades at y = +-8 m
constexpr double kFacadeHeightM = 12.0;    // no return above the roof line
constexpr double kSensorHeightM = 1.8;
constexpr double kMaxRangeM = 60.0;
constexpr double kRangeNoiseM = 0.02;
constexpr int kRings = 32;  // elevations spread over [-25, +15] deg
constexpr std::size_t kMapPoints = 100000;
constexpr std::size_t kScanPoints = 2000;

// One sweep from a sensor at (x_m, y_m, 1.8 m) with `azimuths` columns; the azimuth phase and
// the range noise are random per sweep, as a spinning LiDAR never repeats its pattern exactly.
std::vector<Vec> sweep(double x_m, double y_m, int azimuths, std::size_t max_points,
                       std::mt19937* rng) {
    std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi / azimuths);
    std::normal_distribution<double> noise(0.0, kRangeNoiseM);
    const double phase0 = phase(*rng);
    std::vector<Vec> pts;
    pts.reserve(static_cast<std::size_t>(azimuths) * kRings);
    for (int a = 0; a < azimuths && pts.size() < max_points; ++a) {
        const double az = phase0 + 2.0 * kPi * a / azimuths;
        for (int r = 0; r < kRings && pts.size() < max_points; ++r) {
            const double el = (-25.0 + 40.0 * r / (kRings - 1)) * kPi / 180.0;
            const double dx = std::cos(el) * std::cos(az);
            const double dy = std::cos(el) * std::sin(az);
            const double dz = std::sin(el);
            double t = kMaxRangeM;
            if (dz < 0.0) t = std::min(t, -kSensorHeightM / dz);             // ground
            if (dy > 0.0) t = std::min(t, (kStreetHalfWidthM - y_m) / dy);   // left wall
            if (dy < 0.0) t = std::min(t, (-kStreetHalfWidthM - y_m) / dy);  // right wall
            if (t >= kMaxRangeM) continue;                                   // sky
            const double z = kSensorHeightM + t * dz;
            if (z > kFacadeHeightM) continue;  // over roof
            t += noise(*rng);
            pts.emplace_back(static_cast<float>(x_m + t * dx), static_cast<float>(y_m + t * dy),
                             static_cast<float>(kSensorHeightM + t * dz));
        }
    }
    return pts;
}

core::MapConfig config_from(const benchmark::State& state) {
    core::MapConfig config;
    config.voxel_size_m = static_cast<double>(state.range(0)) * 1e-3;
    config.filter_size_map_m = static_cast<double>(state.range(1)) * 1e-3;
    config.nearby = static_cast<int>(state.range(2));
    config.max_points_per_voxel = 20;
    config.capacity_voxels = 200000;
    return config;
}

// Drives along the street, 1 m per dense sweep, until the map holds kMapPoints points (or,
// with a small pool, until the pool is full). Returns the distance driven.
double build_map(core::VoxelMap* map, std::mt19937* rng) {
    double x_m = 0.0;
    while (map->num_points() < kMapPoints && map->evictions() == 0) {
        const std::vector<Vec> pts = sweep(x_m, 0.0, 900, kRings * 900, rng);
        // Insert in slices so the map stops close to kMapPoints.
        for (std::size_t i = 0; i < pts.size() && map->num_points() < kMapPoints; i += 256) {
            map->insert(pts.data() + i, std::min<std::size_t>(256, pts.size() - i));
        }
        x_m += 1.0;
    }
    return x_m;
}

void BM_VoxelMapKnn(benchmark::State& state) {
    std::mt19937 rng(7);
    core::VoxelMap map(config_from(state));
    const double driven_m = build_map(&map, &rng);
    // Queries: 2,000-point scans from poses inside the mapped stretch, offset laterally by
    // 0.3 m, as the estimator's iterate would look them up.
    std::vector<Vec> queries;
    for (int s = 0; s < 20; ++s) {
        const double x_m = driven_m * (0.25 + 0.5 * s / 20.0);
        const std::vector<Vec> scan = sweep(x_m, 0.3, 63, kScanPoints, &rng);
        queries.insert(queries.end(), scan.begin(), scan.end());
    }
    core::Neighbors nn;
    std::size_t q = 0;
    std::int64_t found = 0;
    std::int64_t full = 0;
    for (auto _ : state) {
        map.knn(queries[q], 5, 2.2360679F, &nn);
        benchmark::DoNotOptimize(nn.count);
        found += nn.count;
        full += nn.count == 5 ? 1 : 0;
        if (++q == queries.size()) q = 0;
    }
    const auto iterations = static_cast<double>(state.iterations());
    state.counters["map_points"] = static_cast<double>(map.num_points());
    state.counters["map_voxels"] = static_cast<double>(map.num_voxels());
    state.counters["mean_found"] = static_cast<double>(found) / iterations;
    state.counters["frac_k5"] = static_cast<double>(full) / iterations;
}

void BM_VoxelMapInsertScan(benchmark::State& state) {
    std::mt19937 rng(9);
    core::MapConfig config = config_from(state);
    config.capacity_voxels = static_cast<std::size_t>(state.range(3));
    core::VoxelMap map(config);
    const double driven_m = build_map(&map, &rng);
    // 2,000-point scans continuing down the street at 10 m/s and 10 Hz (1 m apart).
    std::vector<std::vector<Vec>> scans;
    for (int s = 0; s < 200; ++s) {
        scans.push_back(sweep(driven_m + s, 0.0, 63, kScanPoints, &rng));
    }
    std::size_t i = 0;
    std::size_t stored = 0;
    std::size_t points = 0;
    for (auto _ : state) {
        stored += map.insert(scans[i].data(), scans[i].size());
        points += scans[i].size();
        if (++i == scans.size()) i = 0;
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(points));
    state.counters["stored_frac"] = static_cast<double>(stored) / static_cast<double>(points);
    state.counters["map_voxels"] = static_cast<double>(map.num_voxels());
    state.counters["evictions"] = static_cast<double>(map.evictions());
}

const char* const kMatcherNames[] = {"knn", "voxel_plane", "voxel_plane_knn"};

// One search() over a 2,000-point scan per iteration: correspondences of a whole scan at one
// iterate, k-NN + plane fit per point or the cell's maintained plane. The map and the scans
// are the same for every matcher (same seeds); only MapConfig::matcher differs.
void BM_Matcher(benchmark::State& state) {
    std::mt19937 rng(7);
    core::MapConfig config;
    config.voxel_size_m = 1.0;
    config.filter_size_map_m = 0.5;
    config.nearby = 19;
    config.matcher = kMatcherNames[state.range(0)];
    core::VoxelMap map(config);
    const double driven_m = build_map(&map, &rng);
    std::vector<std::vector<Vec>> scans;
    for (int s = 0; s < 20; ++s) {
        const double x_m = driven_m * (0.25 + 0.5 * s / 20.0);
        // Sensor-frame points of a sensor at (x_m, 0.3, 0): the iterate below places them.
        std::vector<Vec> scan = sweep(x_m, 0.3, 63, kScanPoints, &rng);
        for (Vec& p : scan) p -= Vec(static_cast<float>(x_m), 0.3F, 0.0F);
        scans.push_back(std::move(scan));
    }
    core::PointToPlane matcher(core::UpdateConfig{}, kScanPoints);
    std::size_t i = 0;
    std::int64_t planes = 0;
    for (auto _ : state) {
        core::NavState x;
        x.pos_world_m =
            Eigen::Vector3d(driven_m * (0.25 + 0.5 * static_cast<double>(i) / 20.0), 0.3, 0.0);
        matcher.search(x, scans[i].data(), scans[i].size(), map);
        planes += matcher.planes_found();
        if (++i == scans.size()) i = 0;
    }
    const auto iterations = static_cast<double>(state.iterations());
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kScanPoints));
    state.counters["planes_frac"] =
        static_cast<double>(planes) / (iterations * static_cast<double>(kScanPoints));
    state.counters["map_points"] = static_cast<double>(map.num_points());
}

BENCHMARK(BM_Matcher)
    ->ArgName("knn0_voxel1_both2")
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMicrosecond);

// {voxel_mm, filter_mm, nearby}: the brief's 0.5 m voxel (one point per cell with the
// FAST-LIO2 0.5 m filter), a 0.1 m filter (denser cells), and the 1 m / 19-cell layout.
BENCHMARK(BM_VoxelMapKnn)
    ->ArgNames({"voxel_mm", "filter_mm", "nearby"})
    ->Args({500, 500, 7})
    ->Args({500, 500, 27})
    ->Args({500, 100, 7})
    ->Args({500, 100, 27})
    ->Args({1000, 500, 7})
    ->Args({1000, 500, 19})
    ->Args({1000, 500, 27});

// Last argument: capacity in cells; 20,000 keeps the pool full so every new cell evicts one.
BENCHMARK(BM_VoxelMapInsertScan)
    ->ArgNames({"voxel_mm", "filter_mm", "nearby", "capacity"})
    ->Args({500, 500, 7, 200000})
    ->Args({500, 500, 7, 20000})
    ->Args({1000, 500, 19, 200000})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace plumb::bench

BENCHMARK_MAIN();
