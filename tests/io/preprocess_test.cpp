#include "plumb/io/preprocess.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include "../../io/src/common/voxel_downsample.hpp"  // private to io/: both grids, side by side
#include "common/counting_new.hpp"
#include "support/io_test_source.hpp"

namespace plumb::io {
namespace {

core::LidarPoint make_point(float x, float y, float z, float time_s, float intensity = 10.0F,
                            std::uint16_t ring = 0) {
    core::LidarPoint p;
    p.x_m = x;
    p.y_m = y;
    p.z_m = z;
    p.time_s = time_s;
    p.intensity = intensity;
    p.ring = ring;
    return p;
}

PreprocessConfig plain_config() {
    PreprocessConfig cfg;
    cfg.blind_m = 0.5;
    cfg.det_range_m = 100.0;
    cfg.point_filter_num = 1;
    cfg.filter_size_surf_m = 0.0;  // off unless a test turns it on
    return cfg;
}

// One run of a fresh preprocessor with room for `capacity` points.
PreprocessStats preprocess_once(const PreprocessConfig& cfg, std::size_t capacity,
                                const core::Scan& in, core::Scan* out) {
    Preprocessor pre(cfg, capacity);
    return pre.run(in, out);
}

// Random points in a box, times spread over one 0.1 s sweep in random order.
core::Scan random_scan(std::size_t n, float half_extent_m, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> coord(-half_extent_m, half_extent_m);
    std::uniform_real_distribution<float> t(0.0F, 0.1F);
    std::uniform_real_distribution<float> inten(0.0F, 255.0F);
    core::Scan scan;
    scan.start_stamp_s = 1234.5;
    scan.duration_s = 0.1;
    for (std::size_t i = 0; i < n; ++i) {
        scan.points.push_back(make_point(coord(rng), coord(rng), coord(rng), t(rng), inten(rng),
                                         static_cast<std::uint16_t>(i % 16)));
    }
    return scan;
}

std::tuple<std::int64_t, std::int64_t, std::int64_t> leaf_of(const core::LidarPoint& p,
                                                             float leaf_m) {
    const float inv = 1.0F / leaf_m;
    return {static_cast<std::int64_t>(std::floor(p.x_m * inv)),
            static_cast<std::int64_t>(std::floor(p.y_m * inv)),
            static_cast<std::int64_t>(std::floor(p.z_m * inv))};
}

bool same_bits(const core::Scan& a, const core::Scan& b) {
    return a.points.size() == b.points.size() &&
           std::memcmp(a.points.data(), b.points.data(),
                       a.points.size() * sizeof(core::LidarPoint)) == 0;
}

TEST(Preprocess, NonFinitePointsAreRemovedAndCounted) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    core::Scan in;
    for (int i = 0; i < 10; ++i) in.points.push_back(make_point(2.0F + i, 1.0F, 0.5F, 0.01F * i));
    in.points[1].x_m = nan;
    in.points[4].y_m = inf;
    in.points[6].z_m = -inf;
    in.points[8].time_s = nan;
    in.points[9].intensity = nan;
    // Infinite intensity and time are not finite either; the largest float is (and far).
    in.points.push_back(make_point(3.0F, 1.0F, 0.5F, 0.2F, inf));
    in.points.push_back(make_point(3.0F, 1.0F, 0.5F, -inf));
    in.points.push_back(make_point(std::numeric_limits<float>::max(), 1.0F, 0.5F, 0.3F));
    core::Scan out;
    const PreprocessStats s = preprocess_once(plain_config(), 100, in, &out);
    EXPECT_EQ(s.points_in, 13U);
    EXPECT_EQ(s.nonfinite, 7U);
    EXPECT_EQ(s.far, 1U);
    EXPECT_EQ(s.points_kept, 5U);
    EXPECT_EQ(s.points_down, 5U);
    ASSERT_EQ(out.points.size(), 5U);
    const float expected_x[] = {2.0F, 4.0F, 5.0F, 7.0F, 9.0F};  // indices 0, 2, 3, 5, 7
    for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(out.points[i].x_m, expected_x[i]);
}

TEST(Preprocess, BlindAndFarPointsAreRemovedWithInclusiveBounds) {
    core::Scan in;
    const float ranges[] = {0.3F, 0.5F, 1.0F, 99.9F, 100.0F, 100.5F, 250.0F};
    for (int i = 0; i < 7; ++i) in.points.push_back(make_point(0.0F, ranges[i], 0.0F, 0.01F * i));
    core::Scan out;
    const PreprocessStats s = preprocess_once(plain_config(), 100, in, &out);
    EXPECT_EQ(s.blind, 1U);
    EXPECT_EQ(s.far, 2U);
    ASSERT_EQ(out.points.size(), 4U);
    EXPECT_EQ(out.points.front().y_m, 0.5F);
    EXPECT_EQ(out.points.back().y_m, 100.0F);
}

TEST(Preprocess, PointFilterNumTakesEveryNthRawPoint) {
    core::Scan in;
    for (int i = 0; i < 100; ++i) in.points.push_back(make_point(1.0F + i, 0.0F, 0.0F, 1e-3F * i));
    PreprocessConfig cfg = plain_config();
    cfg.point_filter_num = 3;
    Preprocessor pre(cfg, 1000);
    core::Scan out;
    PreprocessStats s = pre.run(in, &out);
    EXPECT_EQ(s.points_kept, 34U);  // indices 0, 3, ..., 99
    ASSERT_EQ(out.points.size(), 34U);
    for (std::size_t k = 0; k < out.points.size(); ++k) {
        EXPECT_EQ(out.points[k].x_m, 1.0F + 3.0F * k);
    }
    // The index counts raw points (FAST-LIO2): a rejected point at index 3 is not replaced by 4.
    in.points[3].x_m = 0.1F;
    s = pre.run(in, &out);
    EXPECT_EQ(s.blind, 1U);
    EXPECT_EQ(s.points_kept, 33U);
    EXPECT_EQ(out.points[1].x_m, 7.0F);
}

TEST(Preprocess, KeepsHeaderAndSortsByTime) {
    core::Scan in;
    in.start_stamp_s = 100.25;
    in.duration_s = 0.0995;
    in.has_point_time = false;
    for (int i = 0; i < 50; ++i) {
        in.points.push_back(make_point(5.0F, 0.2F * i, 1.0F, 0.002F * (49 - i), 1.0F * i,
                                       static_cast<std::uint16_t>(i)));
    }
    in.points.push_back(make_point(6.0F, 0.0F, 1.0F, 0.05F));  // same time as another point
    core::Scan out;
    preprocess_once(plain_config(), 100, in, &out);
    EXPECT_EQ(out.start_stamp_s, 100.25);
    EXPECT_EQ(out.duration_s, 0.0995);
    EXPECT_FALSE(out.has_point_time);
    ASSERT_EQ(out.points.size(), 51U);
    for (std::size_t i = 1; i < out.points.size(); ++i) {
        EXPECT_LE(out.points[i - 1].time_s, out.points[i].time_s);
    }
    // Without downsampling every point keeps its own fields, ring included.
    EXPECT_EQ(out.points.front().time_s, 0.0F);
    EXPECT_EQ(out.points.front().ring, 49);
    EXPECT_EQ(out.points.back().time_s, 0.002F * 49);
    EXPECT_EQ(out.points.back().ring, 0);
}

TEST(Preprocess, VoxelLeafHoldsAtMostOnePointAndItIsTheCentroid) {
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.5;
    core::Scan in = random_scan(20000, 20.0F, 7);
    // One hand-made leaf [10, 10.5) x [10, 10.5) x [10, 10.5) with three known points.
    in.points.push_back(make_point(10.1F, 10.1F, 10.1F, 0.01F, 30.0F));
    in.points.push_back(make_point(10.2F, 10.4F, 10.3F, 0.02F, 60.0F));
    in.points.push_back(make_point(10.3F, 10.1F, 10.2F, 0.06F, 90.0F));
    // Remove random points that fall into that leaf, so the centroid is known.
    std::vector<core::LidarPoint> pts;
    for (const auto& p : in.points) {
        const bool hand_made = p.intensity == 30.0F || p.intensity == 60.0F || p.intensity == 90.0F;
        if (hand_made || leaf_of(p, 0.5F) != std::make_tuple(20, 20, 20)) pts.push_back(p);
    }
    in.points = pts;

    std::set<std::tuple<std::int64_t, std::int64_t, std::int64_t>> occupied;
    for (const auto& p : in.points) {
        const double r = std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m);
        if (r >= cfg.blind_m && r <= cfg.det_range_m) occupied.insert(leaf_of(p, 0.5F));
    }
    core::Scan out;
    const PreprocessStats s = preprocess_once(cfg, 50000, in, &out);
    EXPECT_EQ(s.points_down, out.points.size());
    EXPECT_LT(s.points_down, s.points_kept);
    // Exactly one output point per occupied leaf, inside that leaf.
    EXPECT_EQ(out.points.size(), occupied.size());
    std::set<std::tuple<std::int64_t, std::int64_t, std::int64_t>> seen;
    for (const auto& p : out.points) {
        EXPECT_TRUE(seen.insert(leaf_of(p, 0.5F)).second) << "two points in one leaf";
        EXPECT_EQ(occupied.count(leaf_of(p, 0.5F)), 1U);
    }
    bool found = false;
    for (const auto& p : out.points) {
        if (leaf_of(p, 0.5F) != std::make_tuple(20, 20, 20)) continue;
        found = true;
        EXPECT_NEAR(p.x_m, 10.2, 1e-5);
        EXPECT_NEAR(p.y_m, 10.2, 1e-5);
        EXPECT_NEAR(p.z_m, 10.2, 1e-5);
        EXPECT_NEAR(p.intensity, 60.0, 1e-4);
        EXPECT_NEAR(p.time_s, 0.03, 1e-7);
    }
    EXPECT_TRUE(found);
    for (std::size_t i = 1; i < out.points.size(); ++i) {
        EXPECT_LE(out.points[i - 1].time_s, out.points[i].time_s);
    }
}

TEST(Preprocess, ZeroLeafDisablesDownsampling) {
    const core::Scan in = random_scan(5000, 10.0F, 3);
    Preprocessor pre(plain_config(), 10000);
    core::Scan out;
    const PreprocessStats s = pre.run(in, &out);
    EXPECT_EQ(s.points_down, s.points_kept);
    EXPECT_EQ(s.points_in, s.points_kept + s.blind);
    EXPECT_EQ(pre.leaf_m(), 0.0);
}

TEST(Preprocess, ExtentBeyondPclIndexRangeIsStillDownsampled) {
    // A 1 cm leaf over +-90 m is 18000^3 leaves: PCL alone would warn and pass the cloud through.
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.01;
    cfg.det_range_m = 200.0;
    core::Scan in = random_scan(4000, 90.0F, 11);
    const std::size_t originals = in.points.size();
    for (std::size_t i = 0; i < originals; ++i) {
        // A twin in the same 1 cm leaf: floor to the leaf corner, then move 2 mm and 7 mm in.
        core::LidarPoint p = in.points[i];
        const auto [ix, iy, iz] = leaf_of(p, 0.01F);
        in.points[i].x_m = (ix + 0.2F) * 0.01F;
        in.points[i].y_m = (iy + 0.2F) * 0.01F;
        in.points[i].z_m = (iz + 0.2F) * 0.01F;
        p.x_m = (ix + 0.7F) * 0.01F;
        p.y_m = (iy + 0.7F) * 0.01F;
        p.z_m = (iz + 0.7F) * 0.01F;
        in.points.push_back(p);
    }
    core::Scan out;
    const PreprocessStats s = preprocess_once(cfg, 20000, in, &out);
    EXPECT_EQ(s.points_kept, 2 * originals);
    EXPECT_EQ(s.points_down, originals);
    std::set<std::tuple<std::int64_t, std::int64_t, std::int64_t>> seen;
    for (const auto& p : out.points) {
        EXPECT_TRUE(seen.insert(leaf_of(p, 0.01F)).second) << "two points in one leaf";
    }
}

TEST(Preprocess, CapacityOverflowIsCountedNotGrown) {
    core::Scan in;
    for (int i = 0; i < 25; ++i) in.points.push_back(make_point(1.0F + i, 0.0F, 0.0F, 1e-3F * i));
    core::Scan out;
    const PreprocessStats s = preprocess_once(plain_config(), 10, in, &out);
    EXPECT_EQ(s.points_kept, 10U);
    EXPECT_EQ(s.over_capacity, 15U);
    EXPECT_EQ(out.points.size(), 10U);
}

TEST(Preprocess, SameInputGivesBitIdenticalOutput) {
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.5;
    cfg.point_filter_num = 2;
    core::Scan in = random_scan(30000, 30.0F, 5);
    // Many equal times, so the order among them must come from the tie-break.
    for (std::size_t i = 0; i < in.points.size(); i += 3) in.points[i].time_s = 0.05F;
    Preprocessor a(cfg, 40000);
    Preprocessor b(cfg, 40000);
    core::Scan out_a;
    core::Scan out_b;
    core::Scan again;
    a.run(in, &out_a);
    b.run(in, &out_b);
    a.run(random_scan(1000, 5.0F, 9), &again);  // a run in between must not leave state behind
    a.run(in, &again);
    EXPECT_GT(out_a.points.size(), 1000U);
    EXPECT_TRUE(same_bits(out_a, out_b));
    EXPECT_TRUE(same_bits(out_a, again));
}

// The radix time sort gives std::sort's bytes: with ties in time (broken by x, y, z,
// intensity, ring), exact duplicates, negative times, and points that differ only in the sign
// of a zero (equivalent under the comparator but not equal in bytes: std::sort decides).
TEST(Preprocess, TimeOrderHasStdSortsBytes) {
    PreprocessConfig cfg = plain_config();
    cfg.blind_m = 0.0;
    const auto earlier = [](const core::LidarPoint& a, const core::LidarPoint& b) {
        return std::tie(a.time_s, a.x_m, a.y_m, a.z_m, a.intensity, a.ring) <
               std::tie(b.time_s, b.x_m, b.y_m, b.z_m, b.intensity, b.ring);
    };
    for (const bool signed_zeros : {false, true}) {
        core::Scan in = random_scan(20000, 30.0F, signed_zeros ? 61 : 60);
        for (std::size_t i = 0; i < in.points.size(); i += 3) {
            in.points[i].time_s = 0.001F * static_cast<float>(i % 40);  // many equal times
        }
        for (std::size_t i = 1; i < in.points.size(); i += 97) in.points[i] = in.points[i - 1];
        for (std::size_t i = 5; i < in.points.size(); i += 101) in.points[i].time_s *= -1.0F;
        in.points[7].time_s = -0.0F;
        in.points[8].time_s = 0.0F;
        if (signed_zeros) {
            // 300 twins at one time, equal but for the sign of x = 0, spread over the scan.
            for (std::size_t k = 0; k < 300; ++k) {
                core::LidarPoint& a = in.points[20 + 61 * k];
                core::LidarPoint& b = in.points[50 + 61 * k];
                a.time_s = 0.0505F;
                a.x_m = (k % 2 == 0) ? 0.0F : -0.0F;
                b = a;
                b.x_m = -a.x_m;
            }
        }
        std::vector<core::LidarPoint> expected = in.points;
        std::sort(expected.begin(), expected.end(), earlier);
        core::Scan out;
        const PreprocessStats st = preprocess_once(cfg, 30000, in, &out);
        EXPECT_EQ(st.points_down, in.points.size());
        ASSERT_EQ(out.points.size(), expected.size());
        EXPECT_EQ(std::memcmp(out.points.data(), expected.data(),
                              expected.size() * sizeof(core::LidarPoint)),
                  0)
            << "signed zeros " << signed_zeros;
    }
}

TEST(Preprocess, InPlaceRunIsAllowed) {
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.5;
    const core::Scan in = random_scan(5000, 10.0F, 21);
    Preprocessor pre(cfg, 10000);
    core::Scan expected;
    pre.run(in, &expected);
    core::Scan scan = in;
    pre.run(scan, &scan);
    EXPECT_TRUE(same_bits(scan, expected));
}

// Emits `scans` copies of the same random scan between IMU samples.
class TwoScanSource final : public test::TestSource {
  public:
    explicit TwoScanSource(int scans) : TestSource("two"), scans_(scans) {}
    bool next(SourceEvent* event) override {
        if (emitted_ >= 2 * scans_) return false;
        if (emitted_++ % 2 == 0) {
            event->kind = EventKind::kImu;
            event->imu.stamp_s = 1234.0 + emitted_;
        } else {
            event->kind = EventKind::kScan;
            event->scan = random_scan(5000, 30.0F, 17);
            event->scan.points[10].x_m = std::nanf("");
        }
        return true;
    }

  private:
    int scans_;
    int emitted_ = 0;
};

TEST(PreprocessSource, GivesThePreprocessorsOutputAndItsFacts) {
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.5;
    cfg.point_filter_num = 2;
    Preprocessor reference(cfg, 100000);
    core::Scan expected;
    core::Scan raw = random_scan(5000, 30.0F, 17);
    raw.points[10].x_m = std::nanf("");
    const PreprocessStats st = reference.run(raw, &expected);

    TwoScanSource inner(3);
    PreprocessSource pre(inner, cfg, 100000);
    EXPECT_EQ(pre.describe(), "two");
    SourceEvent e;
    int scans = 0;
    int imu = 0;
    while (pre.next(&e)) {
        if (e.kind == EventKind::kImu) {
            ++imu;
            continue;
        }
        ++scans;
        ASSERT_TRUE(e.scan_preprocessed);
        EXPECT_EQ(e.scan_prep.points_raw, 5000U);
        EXPECT_EQ(e.scan_prep.points_nonfinite, st.nonfinite);
        EXPECT_GE(e.scan_prep.pre_ms, 0.0);
        ASSERT_EQ(e.scan.points.size(), expected.points.size());
        EXPECT_EQ(std::memcmp(e.scan.points.data(), expected.points.data(),
                              expected.points.size() * sizeof(core::LidarPoint)),
                  0);
        EXPECT_EQ(e.scan.start_stamp_s, expected.start_stamp_s);
    }
    EXPECT_EQ(scans, 3);
    EXPECT_EQ(imu, 3);
    EXPECT_EQ(st.nonfinite, 1U);
    EXPECT_LT(expected.points.size(), 2500U);  // decimated and downsampled
}

// ---- plumb's voxel grid against PCL's VoxelGrid (preprocess.voxel_impl) ----

// Both downsamplers on the same cloud: same points, same order, same bits, same passes.
void expect_grids_agree(const std::vector<core::LidarPoint>& cloud, float leaf_m,
                        const std::string& what) {
    detail::VoxelDownsampler plumb_grid(cloud.size());
    detail::PclVoxelDownsampler pcl_grid(cloud.size());
    std::vector<core::LidarPoint> ours;
    std::vector<core::LidarPoint> pcl;
    plumb_grid.run(cloud, leaf_m, &ours);
    pcl_grid.run(cloud, leaf_m, &pcl);
    ASSERT_EQ(ours.size(), pcl.size()) << what;
    EXPECT_EQ(plumb_grid.last_passes(), pcl_grid.last_passes()) << what;
    for (std::size_t i = 0; i < ours.size(); ++i) {
        if (std::memcmp(&ours[i], &pcl[i], sizeof(core::LidarPoint)) != 0) {
            ADD_FAILURE() << what << ": point " << i << " of " << ours.size() << " differs: plumb ("
                          << ours[i].x_m << ", " << ours[i].y_m << ", " << ours[i].z_m << ", "
                          << ours[i].intensity << ", " << ours[i].time_s << ") pcl (" << pcl[i].x_m
                          << ", " << pcl[i].y_m << ", " << pcl[i].z_m << ", " << pcl[i].intensity
                          << ", " << pcl[i].time_s << ")";
            return;
        }
    }
}

// Points clustered in a few leaves, so that a leaf holds hundreds and the order inside it (which
// decides the float sums) matters; some exactly on leaf boundaries, some duplicated.
std::vector<core::LidarPoint> clustered_cloud(std::size_t n, float leaf_m, float centre_m,
                                              std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> cell(-3, 3);
    std::uniform_real_distribution<float> in_leaf(0.0F, 1.0F);
    std::uniform_real_distribution<float> t(0.0F, 0.1F);
    std::uniform_real_distribution<float> inten(0.0F, 255.0F);
    std::vector<core::LidarPoint> out;
    const int base = static_cast<int>(std::floor(centre_m / leaf_m));
    while (out.size() < n) {
        const float fx = in_leaf(rng);
        core::LidarPoint p =
            make_point(static_cast<float>(base + cell(rng)) * leaf_m + fx * leaf_m,
                       static_cast<float>(cell(rng)) * leaf_m + in_leaf(rng) * leaf_m,
                       -static_cast<float>(cell(rng)) * leaf_m, t(rng), inten(rng));
        if (out.size() % 7 == 0) p.x_m = static_cast<float>(base + cell(rng)) * leaf_m;  // boundary
        out.push_back(p);
        if (out.size() % 5 == 0) out.push_back(p);  // an exact duplicate
    }
    out.resize(n);
    return out;
}

// A spinning 16-ring sensor in a box room with a floor: dense near, sparse far, times by azimuth.
std::vector<core::LidarPoint> ring_scan(float room_half_m, float sensor_z_m, float yaw0_rad) {
    std::vector<core::LidarPoint> out;
    constexpr int kAzimuths = 1800;
    constexpr float kPi = 3.14159265F;
    for (int a = 0; a < kAzimuths; ++a) {
        const float az = yaw0_rad + 2.0F * kPi * static_cast<float>(a) / kAzimuths;
        for (int ring = 0; ring < 16; ++ring) {
            const float el = (-15.0F + 2.0F * static_cast<float>(ring)) * kPi / 180.0F;
            const float dx = std::cos(el) * std::cos(az);
            const float dy = std::cos(el) * std::sin(az);
            const float dz = std::sin(el);
            float r = std::numeric_limits<float>::max();
            if (dx != 0.0F) r = std::min(r, room_half_m / std::abs(dx));
            if (dy != 0.0F) r = std::min(r, room_half_m / std::abs(dy));
            if (dz < 0.0F) r = std::min(r, sensor_z_m / -dz);
            out.push_back(make_point(
                r * dx, r * dy, sensor_z_m + r * dz, 0.1F * static_cast<float>(a) / kAzimuths,
                static_cast<float>((a * 7 + ring * 13) % 256), static_cast<std::uint16_t>(ring)));
        }
    }
    return out;
}

TEST(VoxelGrid, MatchesPclBitForBitOnRandomClouds) {
    // Sizes around integer_sort's switch from pdqsort (1000), leaves from 5 cm to 2 m, boxes
    // from 1 m to 400 m, centred at the origin and far on the negative side.
    std::uint32_t seed = 100;
    for (const std::size_t n : {1U, 2U, 17U, 999U, 1000U, 1001U, 6000U, 25000U}) {
        for (const float leaf : {0.05F, 0.1F, 0.37F, 0.5F, 2.0F}) {
            for (const float half : {1.0F, 30.0F, 200.0F}) {
                for (const float offset : {0.0F, -731.3F}) {
                    core::Scan s = random_scan(n, half, ++seed);
                    for (auto& p : s.points) {
                        p.x_m += offset;
                        p.z_m -= 0.5F * offset;
                    }
                    expect_grids_agree(s.points, leaf,
                                       "random n " + std::to_string(n) + " leaf " +
                                           std::to_string(leaf) + " half " + std::to_string(half) +
                                           " offset " + std::to_string(offset));
                }
            }
        }
    }
}

TEST(VoxelGrid, MatchesPclBitForBitWithManyPointsPerLeaf) {
    std::uint32_t seed = 200;
    for (const std::size_t n : {500U, 3000U, 40000U}) {
        for (const float leaf : {0.1F, 0.5F, 1.0F}) {
            for (const float centre : {0.0F, -55.5F, 1234.0F}) {
                expect_grids_agree(clustered_cloud(n, leaf, centre, ++seed), leaf,
                                   "clustered n " + std::to_string(n) + " leaf " +
                                       std::to_string(leaf) + " centre " + std::to_string(centre));
            }
        }
    }
}

TEST(VoxelGrid, MatchesPclBitForBitOnRingScans) {
    for (const float leaf : {0.2F, 0.5F, 1.0F}) {
        for (const float room : {4.0F, 25.0F, 90.0F}) {
            expect_grids_agree(
                ring_scan(room, 1.7F, 0.3F), leaf,
                "ring scan room " + std::to_string(room) + " leaf " + std::to_string(leaf));
        }
    }
}

TEST(VoxelGrid, MatchesPclBitForBitOnHugeExtents) {
    // +-50 km at 1 cm, and +-90 m at 1 mm: beyond a 32-bit leaf index, so both cut blocks.
    std::mt19937 rng(5);
    for (const auto& [half, leaf] : {std::pair<float, float>{5e4F, 0.01F}, {90.0F, 0.001F}}) {
        core::Scan s = random_scan(3000, half, 300);
        // Pairs and clusters inside one leaf, so blocks hold leaves with several points.
        const std::size_t originals = s.points.size();
        for (std::size_t i = 0; i < originals; i += 3) {
            core::LidarPoint p = s.points[i];
            p.x_m = std::nextafter(p.x_m, 0.0F);
            p.time_s = 0.5F * p.time_s;
            s.points.push_back(p);
            s.points.push_back(s.points[i]);
        }
        std::shuffle(s.points.begin(), s.points.end(), rng);
        detail::VoxelDownsampler grid(s.points.size());
        std::vector<core::LidarPoint> out;
        grid.run(s.points, leaf, &out);
        EXPECT_GT(grid.last_passes(), 1U);
        expect_grids_agree(s.points, leaf, "blocks half " + std::to_string(half));
    }
    // A line along x over 4e7 leaves, flat in y and z: still one pass, but its x indices pass
    // 2^24, where float stops holding every integer (PCL's float subtraction then rounds).
    core::Scan line = random_scan(5000, 1.0F, 301);
    std::uniform_real_distribution<float> along(-2e5F, 2e5F);
    for (auto& p : line.points) {
        p.x_m = along(rng);
        p.y_m = 0.5F + 0.005F * (p.y_m > 0.0F);  // one leaf in y and one in z
        p.z_m = -0.003F;
    }
    for (std::size_t i = 0; i < 2000; ++i) line.points.push_back(line.points[i * 2]);
    detail::VoxelDownsampler grid(line.points.size());
    std::vector<core::LidarPoint> out;
    grid.run(line.points, 0.01F, &out);
    EXPECT_EQ(grid.last_passes(), 1U);
    expect_grids_agree(line.points, 0.01F, "line over 4e7 leaves");
}

// KITTI HDL-64E frames (../shared/testdata/real/kitti00) through the whole preprocessor with
// each grid: the same bytes and the same counts. Time is taken from the azimuth as a spinning
// sensor's would be.
TEST(VoxelGrid, PreprocessorOutputIsTheSameWithEitherGridOnKittiScans) {
    const std::string dir = std::string(PLUMB_SHARED_TESTDATA) + "/real/kitti00";
    if (!std::ifstream(dir + "/000000.bin").good()) {
        GTEST_SKIP() << "no " << dir << "/000000.bin (real KITTI scans, ../shared/testdata)";
    }
    PreprocessConfig cfg = plain_config();
    cfg.blind_m = 2.5;
    cfg.point_filter_num = 2;
    cfg.filter_size_surf_m = 0.5;
    PreprocessConfig cfg_pcl = cfg;
    cfg_pcl.voxel_impl = "pcl";
    for (int frame = 0; frame < 6; frame += 5) {
        char name[32];
        std::snprintf(name, sizeof(name), "/%06d.bin", frame);
        std::ifstream in(dir + name, std::ios::binary);
        core::Scan scan;
        scan.start_stamp_s = 100.0;
        scan.duration_s = 0.1;
        float xyzi[4];
        while (in.read(reinterpret_cast<char*>(xyzi), sizeof(xyzi))) {
            const float az = std::atan2(xyzi[1], xyzi[0]);
            scan.points.push_back(
                make_point(xyzi[0], xyzi[1], xyzi[2], 0.05F + 0.05F * az / 3.14159265F, xyzi[3]));
        }
        ASSERT_GT(scan.points.size(), 100000U) << dir + name;
        for (const float leaf : {0.5F, 0.2F}) {
            cfg.filter_size_surf_m = cfg_pcl.filter_size_surf_m = leaf;
            Preprocessor ours(cfg, 200000);
            Preprocessor pcl(cfg_pcl, 200000);
            core::Scan out_ours;
            core::Scan out_pcl;
            const PreprocessStats a = ours.run(scan, &out_ours);
            const PreprocessStats b = pcl.run(scan, &out_pcl);
            EXPECT_EQ(a.points_kept, b.points_kept);
            EXPECT_EQ(a.blind, b.blind);
            EXPECT_EQ(a.points_down, b.points_down);
            EXPECT_GT(a.points_down, 5000U);
            EXPECT_TRUE(same_bits(out_ours, out_pcl)) << name << " leaf " << leaf;
            expect_grids_agree(scan.points, leaf, std::string("kitti") + name);
        }
    }
}

TEST(VoxelGrid, PreprocessingAllocatesNothingAfterWarmUp) {
    PreprocessConfig cfg = plain_config();
    cfg.filter_size_surf_m = 0.5;
    cfg.point_filter_num = 2;
    Preprocessor pre(cfg, 40000);
    std::vector<core::Scan> scans;
    for (std::uint32_t k = 0; k < 6; ++k) scans.push_back(random_scan(30000, 40.0F, 40 + k));
    core::Scan out;
    out.points.reserve(40000);
    pre.run(scans[0], &out);  // warm-up: integer_sort's bin cache finds its size
    const std::size_t before = test_support::g_allocations.load();
    std::size_t down = 0;
    for (const core::Scan& s : scans) down += pre.run(s, &out).points_down;
    EXPECT_EQ(test_support::g_allocations.load(), before);
    EXPECT_GT(down, 6U * 5000U);  // the scans did go through the grid
}

}  // namespace
}  // namespace plumb::io
