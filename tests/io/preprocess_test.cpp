#include "plumb/io/preprocess.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <tuple>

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
    core::Scan out;
    const PreprocessStats s = preprocess_once(plain_config(), 100, in, &out);
    EXPECT_EQ(s.points_in, 10U);
    EXPECT_EQ(s.nonfinite, 5U);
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

}  // namespace
}  // namespace plumb::io
