// The estimator itself: after a fixed warm-up (a static start and a few scans of the synthetic
// hall, so the filter is initialised and has a map), the input is a program of IMU samples,
// small scans, duplicates, time jumps, copies of real-looking scans and polls, with NaNs, huge
// values and out-of-order stamps. Invariants after every poll: the state is finite (a bad
// solve is a counted rejection or a reset, never a corrupt state), P is symmetric and positive
// definite on the layout's blocks, and nothing after the warm-up allocates on the heap.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "core/synthetic_rig.hpp"
#include "fuzz_bytes.hpp"
#include "plumb/core/estimator.hpp"

namespace {
std::atomic<std::size_t> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
// libFuzzer itself allocates with the nothrow forms; they must pair with the deletes above.
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
    return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
    return std::malloc(size == 0 ? 1 : size);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace plumb;
using core::testing::SyntheticRig;

namespace {

constexpr std::size_t kMaxFuzzPoints = 255;

struct Fixture {
    core::EstimatorConfig config;
    std::vector<core::ImuSample> warm_imu;
    std::vector<core::Scan> warm_scans;
    std::vector<core::Scan> library;  // rig scans a program may copy in
    Fixture() {
        SyntheticRig rig(7, true);
        config = core::testing::rig_config(rig, core::LayoutId::kOnline);
        config.max_scan_points = 2000;
        config.map.capacity_voxels = 8000;
        for (int i = 0; i <= 260; ++i) warm_imu.push_back(rig.imu(0.005 * i));
        for (int k = 0; k < 3; ++k) warm_scans.push_back(rig.scan(1.0 + 0.1 * k, 40));
        for (int k = 0; k < 4; ++k) library.push_back(rig.scan(1.3 + 0.1 * k, 40));
    }
};

// A special value in place of a component: NaN, infinities, huge, tiny.
double special(std::uint8_t code) {
    switch (code % 5) {
        case 0:
            return std::numeric_limits<double>::quiet_NaN();
        case 1:
            return std::numeric_limits<double>::infinity();
        case 2:
            return -std::numeric_limits<double>::infinity();
        case 3:
            return 1e30;
        default:
            return 1e-300;
    }
}

void check(const core::Estimator& est) {
    if (!est.initialized()) return;
    const core::NavState& s = est.state();
    if (!s.pos_world_m.allFinite() || !s.R_world_imu.allFinite() || !s.vel_world_mps.allFinite() ||
        !s.bias_gyr_radps.allFinite() || !s.bias_acc_mps2.allFinite() ||
        !s.gravity_world_mps2.allFinite() || !s.R_imu_lidar.allFinite() ||
        !s.t_imu_lidar_m.allFinite()) {
        std::abort();
    }
    const Eigen::Matrix<double, 23, 23> p = est.covariance_full();
    if (!p.allFinite()) std::abort();
    const double scale = p.cwiseAbs().maxCoeff();
    if ((p - p.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (scale > 1.0 ? scale : 1.0)) {
        std::abort();
    }
    // Positive definite on the live blocks (removed blocks are zero rows and columns).
    Eigen::Matrix<double, 23, 23> live = p;
    for (int i = 0; i < 23; ++i) {
        if (p(i, i) == 0.0 && p.row(i).cwiseAbs().maxCoeff() == 0.0) live(i, i) = 1.0;
    }
    const Eigen::LLT<Eigen::Matrix<double, 23, 23>> llt(live);
    if (llt.info() != Eigen::Success) {
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 23, 23>> eig(live);
        std::fprintf(stderr, "P not positive definite: eigenvalues %.3e .. %.3e, max |P| %.3e\n",
                     eig.eigenvalues().minCoeff(), eig.eigenvalues().maxCoeff(), scale);
        std::abort();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const Fixture fx;
    static core::Scan scan = [] {
        core::Scan s;
        s.points.reserve(2000);
        return s;
    }();
    core::Estimator est(fx.config);
    core::UpdateResult result;
    const auto drain = [&] {
        while (est.poll(&result)) check(est);
        check(est);
    };
    for (const core::ImuSample& s : fx.warm_imu) est.add_imu(s);
    for (const core::Scan& s : fx.warm_scans) {
        est.add_scan(s);
        drain();
    }
    fuzz::ByteReader in(data, size);
    double clock_s = fx.warm_imu.back().stamp_s;
    core::ImuSample last = fx.warm_imu.back();
    g_allocations.store(0);
    g_counting.store(true);
    int ops = 0;
    while (!in.empty() && ops++ < 2000) {
        const std::uint8_t op = in.u8();
        switch (op % 6) {
            case 0: {  // an IMU sample, possibly with one special component
                clock_s += in.u16() * 1e-5;
                core::ImuSample s;
                s.stamp_s = clock_s;
                for (int i = 0; i < 3; ++i)
                    s.gyr_radps(i) = static_cast<std::int16_t>(in.u16()) * 1e-3;
                for (int i = 0; i < 3; ++i)
                    s.acc_mps2(i) = static_cast<std::int16_t>(in.u16()) * 1e-3;
                if ((op & 8U) != 0) {
                    const int c = (op >> 4) % 6;
                    const double v = special(in.u8());
                    if (c < 3)
                        s.gyr_radps(c) = v;
                    else
                        s.acc_mps2(c - 3) = v;
                }
                est.add_imu(s);
                last = s;
                break;
            }
            case 1: {  // a small scan of fuzzed points
                const std::size_t n = in.u8();
                scan.start_stamp_s = clock_s + static_cast<std::int16_t>(in.u16()) * 1e-3;
                scan.duration_s = in.u16() * 1e-4;
                scan.has_point_time = (op & 8U) == 0;
                scan.points.resize(n < kMaxFuzzPoints ? n : kMaxFuzzPoints);
                for (core::LidarPoint& p : scan.points) {
                    p.x_m = static_cast<std::int16_t>(in.u16()) * 0.01F;
                    p.y_m = static_cast<std::int16_t>(in.u16()) * 0.01F;
                    p.z_m = static_cast<std::int16_t>(in.u16()) * 0.01F;
                    const std::uint8_t t = in.u8();
                    p.time_s = t == 255 ? std::numeric_limits<float>::quiet_NaN()
                                        : static_cast<float>(scan.duration_s * t / 254.0);
                }
                est.add_scan(scan);
                break;
            }
            case 2:
                est.add_imu(last);
                break;  // a duplicate stamp
            case 3: {   // a jump of the clock, either way
                clock_s += static_cast<std::int32_t>(in.u32()) * 1e-3;
                break;
            }
            case 4: {  // a copy of a real-looking scan at the current time
                scan = fx.library[in.u8() % fx.library.size()];
                scan.start_stamp_s = clock_s - 0.1;
                est.add_scan(scan);
                break;
            }
            default:
                drain();
                break;
        }
        if ((op & 128U) != 0) drain();
    }
    drain();
    while (est.flush(&result)) check(est);
    g_counting.store(false);
    if (g_allocations.load() != 0) std::abort();  // the hot path allocated
    return 0;
}
