// WorkerPool (the executor the driver lends the filter's matching, issue 19): every chunk runs
// exactly once per run, the workers really run chunks concurrently, run() allocates nothing,
// and the matching gives the same bits with 1, 2 or 3 threads.
#include "plumb/service/worker_pool.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "common/counting_new.hpp"
#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/voxel_map.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/any_estimator.hpp"

namespace plumb::service {
namespace {

struct Counts {
    std::array<std::atomic<int>, 64> per_chunk{};
};

void count_chunk(void* context, int chunk) noexcept {
    static_cast<Counts*>(context)->per_chunk[static_cast<std::size_t>(chunk)].fetch_add(1);
}

TEST(WorkerPool, RefusesFewerThanOneThread) {
    EXPECT_THROW(WorkerPool(0), std::invalid_argument);
    EXPECT_THROW(WorkerPool(-3), std::invalid_argument);
    EXPECT_EQ(WorkerPool(1).threads(), 1);
    EXPECT_EQ(WorkerPool(3).threads(), 3);
}

TEST(WorkerPool, EveryChunkRunsExactlyOncePerRun) {
    for (int threads : {1, 2, 4}) {
        SCOPED_TRACE(threads);
        WorkerPool pool(threads);
        Counts counts;
        constexpr int kRuns = 3000;
        // Chunk counts vary so that a run never leaves stale counters for the next one.
        for (int r = 0; r < kRuns; ++r) pool.run(1 + r % 64, &count_chunk, &counts);
        for (int c = 0; c < 64; ++c) {
            int expected = 0;
            for (int r = 0; r < kRuns; ++r) expected += (c < 1 + r % 64) ? 1 : 0;
            EXPECT_EQ(counts.per_chunk[static_cast<std::size_t>(c)].load(), expected) << c;
        }
    }
}

// Chunk 0 waits for chunk 1: with two threads some other thread must run chunk 1 while the
// first still holds chunk 0 (a pool that ran chunks one after the other would time out).
struct Handshake {
    std::atomic<bool> second_ran{false};
    std::atomic<bool> timed_out{false};
};

void handshake_chunk(void* context, int chunk) noexcept {
    auto* h = static_cast<Handshake*>(context);
    if (chunk == 1) {
        h->second_ran.store(true);
        return;
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!h->second_ran.load()) {
        if (std::chrono::steady_clock::now() > deadline) {
            h->timed_out.store(true);
            return;
        }
        std::this_thread::yield();
    }
}

TEST(WorkerPool, TwoThreadsRunChunksConcurrently) {
    WorkerPool pool(2);
    for (int r = 0; r < 20; ++r) {
        Handshake h;
        pool.run(2, &handshake_chunk, &h);
        EXPECT_TRUE(h.second_ran.load());
        EXPECT_FALSE(h.timed_out.load()) << "the worker never took chunk 1 (run " << r << ")";
    }
}

TEST(WorkerPool, RunAllocatesNothing) {
    WorkerPool pool(2);
    Counts counts;
    pool.run(16, &count_chunk, &counts);  // warm-up
    const std::size_t before = test_support::g_allocations.load();
    for (int r = 0; r < 500; ++r) pool.run(16, &count_chunk, &counts);
    EXPECT_EQ(test_support::g_allocations.load(), before);
    EXPECT_EQ(counts.per_chunk[15].load(), 501);
}

// A box room (floor, ceiling, four walls) with 1 cm noise as the map, and a scan of it from a
// pose slightly off the map's: enough planes that every chunk has real work.
std::vector<Eigen::Vector3f> room_points(std::mt19937* rng, double step_m) {
    std::normal_distribution<double> noise(0.0, 0.01);
    std::vector<Eigen::Vector3f> pts;
    for (double u = -9.5; u <= 9.5; u += step_m) {
        for (double v = -9.5; v <= 9.5; v += step_m) {
            const double h = 0.1 + (v + 9.5) * 3.8 / 19.0;  // wall height 0.1 .. 3.9 m
            for (const Eigen::Vector3d& p :
                 {Eigen::Vector3d(u, v, 0.0), Eigen::Vector3d(u, v, 4.0),
                  Eigen::Vector3d(-10.0, u, h), Eigen::Vector3d(10.0, u, h),
                  Eigen::Vector3d(u, -10.0, h), Eigen::Vector3d(u, 10.0, h)}) {
                pts.push_back(
                    (p + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng))).cast<float>());
            }
        }
    }
    return pts;
}

TEST(WorkerPool, MatchingGivesTheSameBitsForAnyThreadCount) {
    std::mt19937 rng(11);
    core::MapConfig map_config;
    core::VoxelMap map(map_config);
    const std::vector<Eigen::Vector3f> map_pts = room_points(&rng, 0.2);
    map.insert(map_pts.data(), map_pts.size());
    std::vector<Eigen::Vector3f> scan = room_points(&rng, 0.37);
    core::NavState x;
    x.pos_world_m = Eigen::Vector3d(0.03, -0.02, 0.01);
    x.R_world_imu = core::so3_exp(Eigen::Vector3d(0.002, -0.001, 0.004));
    for (Eigen::Vector3f& p : scan) p -= Eigen::Vector3f(0.0F, 0.0F, 1.0F);  // LiDAR 1 m up
    x.pos_world_m.z() += 1.0;

    core::UpdateConfig update;
    auto match = [&](core::ChunkExecutor* executor, core::NormalEquations* ne) {
        core::PointToPlane matcher(update, scan.size());
        matcher.search(x, scan.data(), scan.size(), map, executor);
        matcher.accumulate(x, true, ne);
        return matcher.planes_found();
    };
    core::NormalEquations serial;
    const int found = match(nullptr, &serial);
    std::printf("%zu scan points, %d planes, %d effective\n", scan.size(), found, serial.effective);
    ASSERT_GT(found, static_cast<int>(scan.size() / 2));
    ASSERT_GT(serial.effective, found / 2);
    for (int threads : {1, 2, 3}) {
        SCOPED_TRACE(threads);
        WorkerPool pool(threads);
        for (int repeat = 0; repeat < 3; ++repeat) {
            core::NormalEquations ne;
            EXPECT_EQ(match(&pool, &ne), found);
            EXPECT_EQ(ne.effective, serial.effective);
            EXPECT_EQ(std::memcmp(ne.hth.data(), serial.hth.data(), sizeof(double) * 144), 0);
            EXPECT_EQ(std::memcmp(ne.htz.data(), serial.htz.data(), sizeof(double) * 12), 0);
            EXPECT_EQ(
                std::memcmp(&ne.sum_sq_residual_m2, &serial.sum_sq_residual_m2, sizeof(double)), 0);
        }
    }
}

// estimator.threads reaches the filter: 1 lends no pool, N lends one of N threads, 0 is refused.
TEST(WorkerPool, EstimatorThreadsKeyLendsThePool) {
    auto one = io::parse_config("estimator:\n  threads: 1\n", "inline");
    ASSERT_TRUE(one.ok()) << one.error();
    AnyEstimator serial(*one);
    EXPECT_EQ(serial.worker_pool(), nullptr);
    EXPECT_EQ(serial.iekf()->executor(), nullptr);
    auto three = io::parse_config("estimator:\n  threads: 3\n", "inline");
    ASSERT_TRUE(three.ok()) << three.error();
    AnyEstimator pooled(*three);
    ASSERT_NE(pooled.worker_pool(), nullptr);
    EXPECT_EQ(pooled.worker_pool()->threads(), 3);
    EXPECT_EQ(pooled.iekf()->executor(), pooled.worker_pool());
    EXPECT_FALSE(io::parse_config("estimator:\n  threads: 0\n", "inline").ok());
    EXPECT_FALSE(io::parse_config("estimator:\n  threads: 17\n", "inline").ok());
}

}  // namespace
}  // namespace plumb::service
