// Core timings (issue "Estimator core"): IMU propagation per layout (ns per sample) and one
// full iterated scan update per layout (ms) on a VLP-16-like scan of ~2,000 downsampled points
// against a 100k-point map. Single-threaded.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "plumb/core/iekf.hpp"
#include "plumb/core/imu_propagation.hpp"
#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/voxel_map.hpp"

namespace {

using namespace plumb::core;  // NOLINT(google-build-using-namespace): benchmark file only

// A street: ground, two facades, cross walls and boxes, sampled at random.
struct Street {
    std::vector<Eigen::Vector3f> map_world;
    std::vector<Eigen::Vector3f> scan_lidar;
    NavState truth;

    explicit Street(std::size_t map_points = 100000, std::size_t scan_points = 2000) {
        std::mt19937 rng(17);
        std::uniform_real_distribution<float> u(0.0F, 1.0F);
        std::normal_distribution<float> noise(0.0F, 0.01F);
        auto surface_point = [&]() -> Eigen::Vector3f {
            const float r = u(rng);
            if (r < 0.45F) return {-40.0F + 80.0F * u(rng), -8.0F + 16.0F * u(rng), 0.0F};
            if (r < 0.65F) return {-40.0F + 80.0F * u(rng), 8.0F, 12.0F * u(rng)};
            if (r < 0.85F) return {-40.0F + 80.0F * u(rng), -8.0F, 12.0F * u(rng)};
            if (r < 0.92F) return {35.0F, -8.0F + 16.0F * u(rng), 12.0F * u(rng)};
            if (r < 0.96F) return {-12.0F + 2.0F * u(rng), 5.0F, 3.0F * u(rng)};
            return {10.0F, -8.0F + 3.0F * u(rng), 4.0F * u(rng)};
        };
        for (std::size_t i = 0; i < map_points; ++i) map_world.push_back(surface_point());
        truth.pos_world_m = Eigen::Vector3d(1.0, 0.5, 1.8);
        truth.R_world_imu = so3_exp(Eigen::Vector3d(0.01, -0.02, 0.3));
        const Eigen::Matrix3d r_lw = truth.R_world_imu.transpose();
        for (std::size_t i = 0; i < scan_points; ++i) {
            Eigen::Vector3f p = surface_point();
            p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
            scan_lidar.push_back((r_lw * (p.cast<double>() - truth.pos_world_m)).cast<float>());
        }
    }
};

template <class L>
void BM_Propagate(benchmark::State& state) {
    Iekf<L> filter;
    ImuStep step;
    step.gyr_radps = Eigen::Vector3d(0.01, -0.02, 0.3);
    step.acc_mps2 = Eigen::Vector3d(0.2, 0.1, 9.8);
    step.dt_s = 0.005;
    const ImuNoiseConfig noise;
    for (auto _ : state) {
        filter.propagate(step, noise);
        benchmark::DoNotOptimize(filter.covariance().data());
    }
    state.SetItemsProcessed(state.iterations());
}

template <class L>
void BM_ScanUpdate(benchmark::State& state) {
    static const Street street;
    MapConfig map_config;
    map_config.filter_size_map_m = 0.1;  // keep ~100k points in the map
    map_config.max_points_per_voxel = 60;
    VoxelMap map(map_config);
    map.insert(street.map_world.data(), street.map_world.size());
    UpdateConfig update;
    PointToPlane matcher(update, street.scan_lidar.size());
    NavState prior = street.truth;
    prior.pos_world_m += Eigen::Vector3d(0.05, -0.04, 0.03);
    prior.R_world_imu = prior.R_world_imu * so3_exp(Eigen::Vector3d(0.005, 0.004, -0.008));
    Cov<L> p0 = Cov<L>::Identity() * 1e-3;
    UpdateInputs in;
    in.matcher = &matcher;
    in.map = &map;
    in.points_lidar = street.scan_lidar.data();
    in.count = street.scan_lidar.size();
    in.config = &update;
    int effective = 0;
    int iterations = 0;
    for (auto _ : state) {
        Iekf<L> filter(prior, p0);
        const IekfUpdateResult r = filter.update(in);
        effective = r.effective_points;
        iterations = r.iterations;
        benchmark::DoNotOptimize(filter.state().pos_world_m.data());
    }
    state.counters["map_points"] = static_cast<double>(map.num_points());
    state.counters["effective"] = effective;
    state.counters["iterations"] = iterations;
}

BENCHMARK_TEMPLATE(BM_Propagate, LayoutOnline);
BENCHMARK_TEMPLATE(BM_Propagate, LayoutFixG);
BENCHMARK_TEMPLATE(BM_Propagate, LayoutFixBa);
BENCHMARK_TEMPLATE(BM_Propagate, LayoutFixGBa);
BENCHMARK_TEMPLATE(BM_Propagate, LayoutOnlineNoExt);
BENCHMARK_TEMPLATE(BM_Propagate, LayoutFixGBaNoExt);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutOnline)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutFixG)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutFixBa)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutFixGBa)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutOnlineNoExt)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ScanUpdate, LayoutFixGBaNoExt)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
