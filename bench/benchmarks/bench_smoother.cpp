// Timing of the keyframe smoother beside the filter on the same simulated drive (issue 20):
// per-scan wall time p50/p99, per-keyframe Ceres solve time p50/p99, ATE, resets, for a VLP-16
// and an OS1-64 beam pattern in the test room (tests/support/room_sim.hpp). Input is thinned as
// the rigs' configs do (every n-th return, then a 0.5 m leaf keeping the first point per cell).
// A plain program, not a Google Benchmark: one pass over a 20 s drive is the measurement.
//   bench_smoother [duration_s]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unordered_set>
#include <vector>

#include "common/counting_new.hpp"
#include "plumb/core/estimator.hpp"
#include "plumb/smoother/smoother.hpp"
#include "support/room_sim.hpp"

namespace {

using namespace plumb::test_support::room;  // NOLINT: bench program
using Clock = std::chrono::steady_clock;

struct Sensor {
    const char* name;
    Beams beams;
};

void leaf(Scan* scan, double leaf_m) {
    std::unordered_set<long long> seen;
    std::vector<plumb::core::LidarPoint> kept;
    for (const auto& p : scan->points) {
        const long long ix = static_cast<long long>(std::floor(p.x_m / leaf_m)) + (1 << 20);
        const long long iy = static_cast<long long>(std::floor(p.y_m / leaf_m)) + (1 << 20);
        const long long iz = static_cast<long long>(std::floor(p.z_m / leaf_m)) + (1 << 20);
        if (seen.insert((ix << 42) ^ (iy << 21) ^ iz).second) kept.push_back(p);
    }
    scan->points.swap(kept);
}

double pct(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t i =
        std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
    return v[i];
}

struct Row {
    std::string sensor, estimator;
    int scans = 0;
    double points = 0.0;
    std::vector<double> scan_ms, solve_ms, allocs;
    double ate_m = 0.0;
    unsigned long long resets = 0, keyframes = 0;
};

template <class E, class Poll>
Row drive(E& est, const Sensor& sensor, double duration_s, const char* label, Poll poll) {
    Row row;
    row.sensor = sensor.name;
    row.estimator = label;
    Trajectory tr;
    std::mt19937 rng(11);
    double sq = 0.0;
    int n = 0;
    int next_scan = 1;
    plumb::core::UpdateResult r;
    for (int k = 0; k * 0.005 <= duration_s + 1e-9; ++k) {
        const double t = k * 0.005;
        est.add_imu(imu_at(tr, t, &rng));
        if (t + 1e-9 >= 0.1 * next_scan) {
            Scan scan = scan_at(tr, 0.1 * next_scan, sensor.beams);
            leaf(&scan, 0.5);
            row.points += static_cast<double>(scan.points.size());
            est.add_scan(scan);
            ++next_scan;
        }
        for (;;) {
            const std::size_t a0 = plumb::test_support::g_allocations.load();
            const auto t0 = Clock::now();
            if (!poll(&r)) break;
            const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
            row.scan_ms.push_back(ms);
            row.allocs.push_back(
                static_cast<double>(plumb::test_support::g_allocations.load() - a0));
            if (r.status == plumb::core::ScanStatus::kCorrected) {
                sq += (est.state().pos_world_m - tr.pos(r.stamp_s)).squaredNorm();
                ++n;
            }
        }
    }
    row.scans = static_cast<int>(row.scan_ms.size());
    row.points /= std::max(1, next_scan - 1);
    row.ate_m = n > 0 ? std::sqrt(sq / n) : -1.0;
    return row;
}

}  // namespace

int main(int argc, char** argv) {
    const double duration_s = argc > 1 ? std::atof(argv[1]) : 20.0;
    const Sensor sensors[] = {
        {"VLP-16", Beams{16, -15.0, 15.0, 1800, 4}},
        {"OS1-64", Beams{64, -16.6, 16.6, 1024, 3}},
    };
    std::printf(
        "bench_smoother: %.1f s simulated drive per run, IMU 200 Hz, scans 10 Hz, leaf 0.5 m\n",
        duration_s);
    std::printf(
        "smoother defaults: window %d keyframes, %.1f m / %.2f rad keyframe rule, Ceres %d "
        "iterations / %.0f ms\n",
        plumb::smoother::SmootherConfig{}.window_keyframes,
        plumb::smoother::SmootherConfig{}.keyframe_dist_m,
        plumb::smoother::SmootherConfig{}.keyframe_angle_rad,
        plumb::smoother::SmootherConfig{}.max_iterations,
        1e3 * plumb::smoother::SmootherConfig{}.max_solve_time_s);
    std::vector<Row> rows;
    for (const auto& s : sensors) {
        for (auto layout : {plumb::core::LayoutId::kOnline, plumb::core::LayoutId::kFixG}) {
            plumb::core::EstimatorConfig ec;
            ec.layout = layout;
            ec.max_scan_points = 100000;
            const std::string lname = layout == plumb::core::LayoutId::kOnline ? "online" : "fix_g";
            {
                plumb::core::Estimator filter(ec);
                Row row = drive(filter, s, duration_s, ("iekf " + lname).c_str(),
                                [&](plumb::core::UpdateResult* r) { return filter.poll(r); });
                row.estimator = "iekf " + lname;
                row.resets = filter.resets();
                rows.push_back(row);
            }
            {
                plumb::smoother::Smoother sm(ec, plumb::smoother::SmootherConfig{});
                std::vector<double> solve_ms;
                std::uint64_t solves = 0;
                Row row = drive(sm, s, duration_s, "", [&](plumb::core::UpdateResult* r) {
                    const bool got = sm.poll(r);
                    if (sm.stats().solves != solves) {
                        solves = sm.stats().solves;
                        solve_ms.push_back(1e3 * sm.stats().last_solve_s);
                    }
                    return got;
                });
                row.estimator = "smoother " + lname;
                row.solve_ms = solve_ms;
                row.resets = sm.resets();
                row.keyframes = sm.stats().keyframes;
                rows.push_back(row);
            }
        }
    }
    std::printf("\n%-7s %-16s %6s %7s %9s %9s %9s %10s %10s %7s %6s %9s\n", "sensor", "estimator",
                "scans", "points", "ATE_m", "scan_p50", "scan_p99", "solve_p50", "solve_p99",
                "keyfr", "resets", "allocs99");
    for (const auto& r : rows) {
        std::printf("%-7s %-16s %6d %7.0f %9.4f %9.2f %9.2f %10.2f %10.2f %7llu %6llu %9.0f\n",
                    r.sensor.c_str(), r.estimator.c_str(), r.scans, r.points, r.ate_m,
                    pct(r.scan_ms, 0.5), pct(r.scan_ms, 0.99), pct(r.solve_ms, 0.5),
                    pct(r.solve_ms, 0.99), r.keyframes, r.resets, pct(r.allocs, 0.99));
    }
    std::printf(
        "(times in ms, wall clock on this machine; solve = Ceres' own total time per keyframe; "
        "allocs99 = p99 of operator new calls per processed scan)\n");
    return 0;
}
