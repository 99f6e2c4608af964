// Per-point time layouts and scan stamp conventions of decode_pointcloud2: every layout a driver
// uses (float s offsets, ns/us integer offsets, absolute float64 s, split sec/nsec pairs) found
// by name when the configured field is absent, and the header stamp at the first point, the last
// point, or not used at all. Clouds come from plumb's own encoders (io/encode.hpp) or, for
// layouts without one, from tests/support/cloud_builder.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "plumb/io/decode.hpp"
#include "plumb/io/encode.hpp"
#include "support/cloud_builder.hpp"
#include "support/messages.hpp"

namespace plumb::io {
namespace {

using test::FieldSpec;
using test::header_at;

constexpr std::int64_t kStampNs = 1583971570015299642;  // the Luminar bag's first stamp
constexpr double kStampS = static_cast<double>(kStampNs) * 1e-9;
constexpr const char* kTopic = "/points";
constexpr int kPoints = 200;
constexpr double kSweepS = 0.0877;  // the Luminar sweep

// Point i at t_i = kSweepS * i / (kPoints - 1) after the scan start.
double point_time_s(std::size_t i) { return kSweepS * static_cast<double>(i) / (kPoints - 1); }

core::Scan sweep() {
    core::Scan scan;
    scan.start_stamp_s = kStampS;
    for (int i = 0; i < kPoints; ++i) {
        core::LidarPoint p;
        const double a = 2.0 * M_PI * i / kPoints;
        p.x_m = static_cast<float>(20.0 * std::cos(a));
        p.y_m = static_cast<float>(20.0 * std::sin(a));
        p.z_m = static_cast<float>(0.01 * i);
        p.intensity = static_cast<float>(i % 100);
        p.ring = static_cast<std::uint16_t>(i % 4);
        p.time_s = static_cast<float>(point_time_s(static_cast<std::size_t>(i)));
        scan.points.push_back(p);
    }
    scan.duration_s = point_time_s(kPoints - 1);
    return scan;
}

// The points x, y, z as float32 plus one time field in `type`, with time(i) as its value.
PointCloud2Msg cloud_with_time(const std::string& name, PointFieldType type, std::int64_t header_ns,
                               const std::function<double(std::size_t)>& t) {
    return test::build_cloud(header_at(header_ns),
                             {{"x", PointFieldType::kFloat32},
                              {"y", PointFieldType::kFloat32},
                              {"z", PointFieldType::kFloat32},
                              {name, type}},
                             kPoints, [&](std::size_t i, const std::string& field) {
                                 if (field == "x") return 10.0 + static_cast<double>(i);
                                 if (field == "y") return -1.0;
                                 if (field == "z") return 0.5;
                                 return t(i);
                             });
}

PreprocessConfig velodyne() {
    PreprocessConfig cfg;
    cfg.lidar_type = LidarType::kVelodyne;
    cfg.timestamp_unit = TimeUnit::kSecond;
    return cfg;
}

// The decoded times are the sweep's: the start, then each point's offset from it.
void expect_sweep_times(const core::Scan& out, double start_s, double tol_s) {
    ASSERT_EQ(out.points.size(), static_cast<std::size_t>(kPoints));
    EXPECT_NEAR(out.start_stamp_s, start_s, tol_s);
    EXPECT_NEAR(out.duration_s, kSweepS, tol_s);
    for (std::size_t i = 0; i < out.points.size(); i += 37) {
        EXPECT_NEAR(out.points[i].time_s, point_time_s(i), tol_s) << "point " << i;
    }
}

TEST(PointTime, LuminarSplitFieldsAreDetectedAndTheLastPointStampHandled) {
    const PointCloud2Msg msg = encode_luminar(sweep(), header_at(kStampNs));
    // The encoder stamps the header at the latest point, as the Luminar driver does.
    EXPECT_NEAR(static_cast<double>(msg.header.stamp_ns - kStampNs), 87.7e6, 10.0);
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(diag.total(), 0U);
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kSplit);
    EXPECT_EQ(layout.field, "time_sec");
    EXPECT_EQ(layout.nsec_field, "time_nsec");
    EXPECT_TRUE(layout.detected);
    // Absolute times: the scan starts at the first point, 87.7 ms before the header stamp.
    // Split integers keep 1 ns; the float offsets keep ~10 ns over a sweep.
    expect_sweep_times(out, kStampS, 1e-7);
    EXPECT_EQ(out.points[5].ring, 0);  // laser_id is not a ring field plumb reads
    const std::string line = describe_point_time(layout, velodyne());
    EXPECT_NE(line.find("time_sec (uint32, s) + time_nsec (ns), absolute"), std::string::npos)
        << line;
    EXPECT_NE(line.find("detected (the cloud has no field 'time')"), std::string::npos) << line;
}

TEST(PointTime, SplitPairConfiguredByNameFindsItsNanosecondField) {
    const PointCloud2Msg msg = encode_luminar(sweep(), header_at(kStampNs));
    PreprocessConfig cfg = velodyne();
    cfg.time_field = "time_sec";  // the _nsec partner is found by name
    PointTimeLayout layout = detect_point_time(msg, cfg);
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kSplit);
    EXPECT_EQ(layout.nsec_field, "time_nsec");
    EXPECT_FALSE(layout.detected);

    cfg.time_field_nsec = "time_nsec";
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    expect_sweep_times(out, kStampS, 1e-7);

    // A named nanosecond field the cloud lacks is a missing time field, named in the message.
    cfg.time_field_nsec = "time_ns";
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudMissingTimeField), 1U);
    EXPECT_NE(diag.messages().back().find("'time_sec' + 'time_ns'"), std::string::npos)
        << diag.messages().back();
}

TEST(PointTime, OusterNanosecondOffsetsAreDetectedWithTheirUnit) {
    // An Ouster cloud (uint32 t in ns) read with a Velodyne config (float s `time`): without
    // detection it was refused; the integer type says ns.
    const PointCloud2Msg msg = encode_ouster(sweep(), header_at(kStampNs));
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kOffset);
    EXPECT_EQ(layout.field, "t");
    EXPECT_EQ(layout.unit, TimeUnit::kNanosecond);
    expect_sweep_times(out, kStampS, 2e-9 + 1e-7);
}

TEST(PointTime, LivoxOffsetTimeNanosecondsAreDetected) {
    const PointCloud2Msg msg =
        cloud_with_time("offset_time", PointFieldType::kUint32, kStampNs,
                        [](std::size_t i) { return std::round(point_time_s(i) * 1e9); });
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.field, "offset_time");
    EXPECT_EQ(layout.unit, TimeUnit::kNanosecond);
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kOffset);
    expect_sweep_times(out, kStampS, 1e-7);
}

TEST(PointTime, FloatSecondOffsetsInTAreDetected) {
    const PointCloud2Msg msg =
        cloud_with_time("t", PointFieldType::kFloat32, kStampNs, point_time_s);
    PreprocessConfig cfg = velodyne();
    cfg.lidar_type = LidarType::kGeneric;  // looks for `time` first
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.unit, TimeUnit::kSecond);
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kOffset);
    expect_sweep_times(out, kStampS, 1e-7);
}

TEST(PointTime, HesaiAbsoluteFloat64SecondsAreDetectedByValue) {
    // A Hesai cloud read with a Velodyne config: `timestamp` float64 holds epoch seconds.
    const PointCloud2Msg msg = encode_hesai(sweep(), header_at(kStampNs));
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.field, "timestamp");
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kAbsolute);
    // float64 epoch seconds resolve ~0.2 us.
    expect_sweep_times(out, kStampS, 1e-6);
}

TEST(PointTime, AbsoluteFloat64NanosecondsAreToldApartByMagnitude) {
    // Epoch nanoseconds in a float64 `timestamp` (float64 resolves them to ~256 ns).
    const PointCloud2Msg msg =
        cloud_with_time("timestamp", PointFieldType::kFloat64, kStampNs, [](std::size_t i) {
            return static_cast<double>(kStampNs) + std::round(point_time_s(i) * 1e9);
        });
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.encoding, PointTimeEncoding::kAbsolute);
    EXPECT_EQ(layout.unit, TimeUnit::kNanosecond);
    expect_sweep_times(out, kStampS, 1e-6);
    // The same times in epoch milliseconds.
    const PointCloud2Msg ms =
        cloud_with_time("timestamp", PointFieldType::kFloat64, kStampNs,
                        [](std::size_t i) { return (kStampS + point_time_s(i)) * 1e3; });
    ASSERT_TRUE(decode_pointcloud2(ms, velodyne(), kTopic, &out, &diag, false, &layout));
    EXPECT_EQ(layout.unit, TimeUnit::kMillisecond);
    expect_sweep_times(out, kStampS, 1e-6);
}

TEST(PointTime, ANamedFieldIsNeverReplacedByDetection) {
    // The user named the field: a cloud without it is refused, not decoded from another field.
    const PointCloud2Msg msg = encode_ouster(sweep(), header_at(kStampNs));
    PreprocessConfig cfg = velodyne();
    cfg.time_field = "time";
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudMissingTimeField), 1U);
}

TEST(PointTime, FastLioTimestampUnitStillAppliesToTheConfiguredField) {
    // FAST-LIO2's velodyne.yaml uses timestamp_unit 2 (us) on `time`.
    const PointCloud2Msg msg = cloud_with_time("time", PointFieldType::kFloat32, kStampNs,
                                               [](std::size_t i) { return point_time_s(i) * 1e6; });
    PreprocessConfig cfg = velodyne();
    cfg.timestamp_unit = TimeUnit::kMicrosecond;
    core::Scan out;
    Diagnostics diag;
    PointTimeLayout layout;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag, false, &layout));
    EXPECT_FALSE(layout.detected);
    EXPECT_EQ(layout.unit, TimeUnit::kMicrosecond);
    expect_sweep_times(out, kStampS, 1e-7);
}

TEST(PointTime, LastPointStampWithPositiveOffsets) {
    // Offsets from the scan start, header stamped at the end of the sweep.
    const std::int64_t end_ns = kStampNs + 87700000;
    const PointCloud2Msg msg =
        cloud_with_time("time", PointFieldType::kFloat32, end_ns, point_time_s);
    PreprocessConfig cfg = velodyne();
    core::Scan out;
    Diagnostics diag;
    // auto reads the header as the start: every point 87.7 ms late.
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_NEAR(out.start_stamp_s, kStampS + kSweepS, 1e-7);
    cfg.scan_stamp = "last_point";
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    expect_sweep_times(out, kStampS, 1e-7);
}

TEST(PointTime, FirstPointStampWithOffsetsFromAnotherOrigin) {
    // Offsets from the start of a 0.1 s frame of which the cloud holds the last 12.3 ms onwards;
    // the header is the earliest point's time.
    const PointCloud2Msg msg =
        cloud_with_time("time", PointFieldType::kFloat32, kStampNs,
                        [](std::size_t i) { return 0.0123 + point_time_s(i); });
    PreprocessConfig cfg = velodyne();
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_NEAR(out.points.front().time_s, 0.0123, 1e-7);  // auto keeps the offsets as given
    cfg.scan_stamp = "first_point";
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    expect_sweep_times(out, kStampS, 1e-7);
}

TEST(PointTime, AbsoluteStampIgnoresAZeroHeader) {
    // Zero header stamps with absolute point times: auto would see a 53-year sweep.
    PointCloud2Msg msg = encode_luminar(sweep(), header_at(kStampNs));
    msg.header.stamp_ns = 0;
    PreprocessConfig cfg = velodyne();
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudTimeOutOfRange), 1U);
    EXPECT_NE(diag.messages()[0].find("set preprocess.scan_stamp: absolute"), std::string::npos)
        << diag.messages()[0];
    cfg.scan_stamp = "absolute";
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    expect_sweep_times(out, kStampS, 1e-7);

    // The same with absolute float64 seconds.
    PointCloud2Msg hesai = encode_hesai(sweep(), header_at(kStampNs));
    hesai.header.stamp_ns = 0;
    PreprocessConfig hcfg = cfg;
    hcfg.lidar_type = LidarType::kHesai;
    ASSERT_TRUE(decode_pointcloud2(hesai, hcfg, kTopic, &out, &diag));
    expect_sweep_times(out, kStampS, 1e-6);
}

TEST(PointTime, AbsoluteStampWithAnOffsetFieldIsRefused) {
    const PointCloud2Msg msg = encode_velodyne(sweep(), header_at(kStampNs));
    PreprocessConfig cfg = velodyne();
    cfg.scan_stamp = "absolute";
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudTimeLayoutMismatch), 1U);
    EXPECT_NE(diag.messages()[0].find("is an offset"), std::string::npos) << diag.messages()[0];
}

TEST(PointTime, UnitMismatchMessageNamesTheLayout) {
    // Ouster ns read as seconds (the configured unit): a sweep of 87 million seconds.
    const PointCloud2Msg msg = encode_ouster(sweep(), header_at(kStampNs));
    PreprocessConfig cfg = velodyne();
    cfg.lidar_type = LidarType::kOuster;
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudTimeOutOfRange), 1U);
    EXPECT_NE(diag.messages()[0].find("per-point time: t (uint32, s, offset"), std::string::npos)
        << diag.messages()[0];
}

}  // namespace
}  // namespace plumb::io
