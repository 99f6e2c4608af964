// Encoders <-> decoders for every LiDAR layout, the drivers' exact field layouts, and every
// malformed-cloud case the decoders must refuse with a counted, named rejection.
#include "plumb/io/decode.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "plumb/io/encode.hpp"

namespace plumb::io {
namespace {

constexpr std::int64_t kStampNs = 1700000000123456789;  // a 2023 stamp: float64 precision matters
constexpr const char* kTopic = "/points";

// A deterministic 10 Hz sweep: 16 rings x 40 columns, times spread over 0.1 s.
core::Scan make_scan(int rings = 16, int columns = 40) {
    core::Scan scan;
    scan.start_stamp_s = static_cast<double>(kStampNs) * 1e-9;
    for (int c = 0; c < columns; ++c) {
        for (int r = 0; r < rings; ++r) {
            const double azimuth = 2.0 * M_PI * c / columns;
            const double elevation = (-15.0 + 2.0 * r) * M_PI / 180.0;
            const double range_m = 5.0 + 0.37 * r + 0.11 * c;
            core::LidarPoint p;
            p.x_m = static_cast<float>(range_m * std::cos(elevation) * std::cos(azimuth));
            p.y_m = static_cast<float>(range_m * std::cos(elevation) * std::sin(azimuth));
            p.z_m = static_cast<float>(range_m * std::sin(elevation));
            p.intensity = static_cast<float>((7 * c + 13 * r) % 256);  // integral: Livox is uint8
            p.ring = static_cast<std::uint16_t>(r);
            p.time_s = static_cast<float>(0.1 * c / columns + 1e-5 * r);
            scan.points.push_back(p);
        }
    }
    scan.duration_s = scan.points.back().time_s;
    return scan;
}

Header make_header() {
    Header h;
    h.seq = 7;
    h.stamp_ns = kStampNs;
    h.frame_id = "lidar";
    return h;
}

PreprocessConfig config_for(LidarType type, TimeUnit unit) {
    PreprocessConfig cfg;
    cfg.lidar_type = type;
    cfg.timestamp_unit = unit;
    return cfg;
}

const PointField* find_field(const PointCloud2Msg& m, const std::string& name) {
    for (const auto& f : m.fields) {
        if (f.name == name) return &f;
    }
    return nullptr;
}

void expect_field(const PointCloud2Msg& m, const std::string& name, std::uint32_t offset,
                  PointFieldType type) {
    const PointField* f = find_field(m, name);
    ASSERT_NE(f, nullptr) << name;
    EXPECT_EQ(f->offset, offset) << name;
    EXPECT_EQ(f->datatype, static_cast<std::uint8_t>(type)) << name;
    EXPECT_EQ(f->count, 1U) << name;
}

// Compares decoded points with the source scan; times within `time_tol_s`.
void expect_same_points(const core::Scan& in, const core::Scan& out, double time_tol_s,
                        bool check_ring = true) {
    ASSERT_EQ(out.points.size(), in.points.size());
    for (std::size_t i = 0; i < in.points.size(); ++i) {
        const auto& a = in.points[i];
        const auto& b = out.points[i];
        ASSERT_EQ(a.x_m, b.x_m) << i;
        ASSERT_EQ(a.y_m, b.y_m) << i;
        ASSERT_EQ(a.z_m, b.z_m) << i;
        ASSERT_EQ(a.intensity, b.intensity) << i;
        if (check_ring) {
            ASSERT_EQ(a.ring, b.ring) << i;
        }
        ASSERT_NEAR(a.time_s, b.time_s, time_tol_s) << i;
    }
}

template <class T>
T read_at(const PointCloud2Msg& m, std::size_t point, std::uint32_t offset) {
    T v;
    std::memcpy(&v, m.data.data() + point * m.point_step + offset, sizeof(T));
    return v;
}

// decode_pointcloud2 of msg under cfg succeeds with nothing rejected or counted.
::testing::AssertionResult decodes_cleanly(const PointCloud2Msg& msg, const PreprocessConfig& cfg,
                                           core::Scan* out) {
    Diagnostics diag;
    if (!decode_pointcloud2(msg, cfg, kTopic, out, &diag)) {
        return ::testing::AssertionFailure() << "decode_pointcloud2 refused the cloud";
    }
    if (diag.total() != 0U) {
        return ::testing::AssertionFailure() << diag.total() << " diagnostics, expected none";
    }
    return ::testing::AssertionSuccess();
}

TEST(EncodeDecode, VelodyneLayoutAndRoundTrip) {
    const core::Scan scan = make_scan();
    const PointCloud2Msg msg = encode_velodyne(scan, make_header());
    // velodyne_pointcloud's PointcloudXYZIRT: fields appended without padding.
    EXPECT_EQ(msg.point_step, 22U);
    EXPECT_EQ(msg.fields.size(), 6U);
    expect_field(msg, "x", 0, PointFieldType::kFloat32);
    expect_field(msg, "y", 4, PointFieldType::kFloat32);
    expect_field(msg, "z", 8, PointFieldType::kFloat32);
    expect_field(msg, "intensity", 12, PointFieldType::kFloat32);
    expect_field(msg, "ring", 16, PointFieldType::kUint16);
    expect_field(msg, "time", 18, PointFieldType::kFloat32);
    EXPECT_EQ(msg.width, scan.points.size());
    EXPECT_EQ(msg.height, 1U);
    EXPECT_EQ(msg.row_step, 22U * scan.points.size());
    EXPECT_EQ(msg.data.size(), msg.row_step);
    EXPECT_TRUE(msg.is_dense);
    EXPECT_EQ(read_at<std::uint16_t>(msg, 37, 16), scan.points[37].ring);

    core::Scan out;
    ASSERT_TRUE(decodes_cleanly(msg, config_for(LidarType::kVelodyne, TimeUnit::kSecond), &out));
    EXPECT_DOUBLE_EQ(out.start_stamp_s, static_cast<double>(kStampNs) * 1e-9);
    EXPECT_TRUE(out.has_point_time);
    expect_same_points(scan, out, 0.0);
    EXPECT_NEAR(out.duration_s, scan.duration_s, 1e-7);
}

TEST(EncodeDecode, OusterLayoutAndRoundTrip) {
    const core::Scan scan = make_scan(64, 16);
    const PointCloud2Msg msg = encode_ouster(scan, make_header());
    EXPECT_EQ(msg.point_step, 48U);
    expect_field(msg, "x", 0, PointFieldType::kFloat32);
    expect_field(msg, "y", 4, PointFieldType::kFloat32);
    expect_field(msg, "z", 8, PointFieldType::kFloat32);
    expect_field(msg, "intensity", 16, PointFieldType::kFloat32);
    expect_field(msg, "t", 20, PointFieldType::kUint32);
    expect_field(msg, "reflectivity", 24, PointFieldType::kUint16);
    expect_field(msg, "ring", 26, PointFieldType::kUint16);
    expect_field(msg, "ambient", 28, PointFieldType::kUint16);
    expect_field(msg, "range", 32, PointFieldType::kUint32);
    // t is ns from the scan start; range is mm.
    const auto& p = scan.points[100];
    EXPECT_EQ(read_at<std::uint32_t>(msg, 100, 20),
              static_cast<std::uint32_t>(std::llround(static_cast<double>(p.time_s) * 1e9)));
    const double range_mm =
        1000.0 * std::sqrt(double(p.x_m) * p.x_m + double(p.y_m) * p.y_m + double(p.z_m) * p.z_m);
    EXPECT_NEAR(read_at<std::uint32_t>(msg, 100, 32), range_mm, 0.5);

    core::Scan out;
    ASSERT_TRUE(decodes_cleanly(msg, config_for(LidarType::kOuster, TimeUnit::kNanosecond), &out));
    expect_same_points(scan, out, 1e-9);
}

TEST(EncodeDecode, HesaiAbsoluteTimesBecomeOffsets) {
    const core::Scan scan = make_scan(32, 20);
    const PointCloud2Msg msg = encode_hesai(scan, make_header());
    EXPECT_EQ(msg.point_step, 48U);
    expect_field(msg, "intensity", 16, PointFieldType::kFloat32);
    expect_field(msg, "timestamp", 24, PointFieldType::kFloat64);
    expect_field(msg, "ring", 32, PointFieldType::kUint16);
    EXPECT_NEAR(read_at<double>(msg, 5, 24),
                static_cast<double>(kStampNs) * 1e-9 + scan.points[5].time_s, 1e-6);

    core::Scan out;
    ASSERT_TRUE(decodes_cleanly(msg, config_for(LidarType::kHesai, TimeUnit::kSecond), &out));
    // float64 at 1.7e9 s resolves 0.24 us; the offsets survive to that precision.
    expect_same_points(scan, out, 5e-7);
    EXPECT_NEAR(out.start_stamp_s, static_cast<double>(kStampNs) * 1e-9, 5e-7);
}

TEST(EncodeDecode, LivoxRoundTrip) {
    const core::Scan scan = make_scan(6, 50);
    const LivoxCustomMsg msg = encode_livox(scan, make_header());
    EXPECT_EQ(msg.timebase_ns, static_cast<std::uint64_t>(kStampNs));
    EXPECT_EQ(msg.point_num, scan.points.size());
    ASSERT_EQ(msg.points.size(), scan.points.size());
    EXPECT_EQ(msg.points[9].tag, 0x10);
    EXPECT_EQ(msg.points[9].line, scan.points[9].ring);
    EXPECT_EQ(msg.points[9].reflectivity, static_cast<std::uint8_t>(scan.points[9].intensity));
    EXPECT_EQ(msg.points[9].offset_time_ns,
              static_cast<std::uint32_t>(std::llround(double(scan.points[9].time_s) * 1e9)));

    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_livox(msg, "/livox/lidar", &out, &diag));
    EXPECT_EQ(diag.total(), 0U);
    EXPECT_DOUBLE_EQ(out.start_stamp_s, static_cast<double>(kStampNs) * 1e-9);
    expect_same_points(scan, out, 1e-9);
}

TEST(EncodeDecode, ImuRoundTrip) {
    core::ImuSample s;
    s.stamp_s = static_cast<double>(kStampNs) * 1e-9;
    s.gyr_radps = {0.01, -0.02, 0.3};
    s.acc_mps2 = {0.1, 0.2, 9.81};
    const ImuMsg msg = encode_imu(s, make_header());
    EXPECT_EQ(msg.orientation_covariance[0], -1.0);  // REP 145: no orientation
    core::ImuSample out;
    Diagnostics diag;
    ASSERT_TRUE(decode_imu(msg, "/imu", &out, &diag));
    EXPECT_DOUBLE_EQ(out.stamp_s, static_cast<double>(kStampNs) * 1e-9);
    EXPECT_EQ(out.gyr_radps, s.gyr_radps);
    EXPECT_EQ(out.acc_mps2, s.acc_mps2);
}

TEST(Decode, ImuNonfiniteIsRejected) {
    ImuMsg msg;
    msg.header = make_header();
    msg.linear_acceleration_mps2 = {0.0, std::nan(""), 9.8};
    core::ImuSample out;
    Diagnostics diag;
    EXPECT_FALSE(decode_imu(msg, "/imu", &out, &diag));
    EXPECT_EQ(diag.count_of(kImuNonfinite), 1U);
    ASSERT_EQ(diag.messages().size(), 1U);
    EXPECT_NE(diag.messages()[0].find("/imu @ t=1700000000.123457"), std::string::npos)
        << diag.messages()[0];
}

// A generic driver: float64 coordinates, time in microseconds in a field named by config, and
// fields stored in an unusual order.
TEST(Decode, GenericLayoutWithConfiguredFieldAndUnit) {
    PointCloud2Msg msg;
    msg.header = make_header();
    msg.fields = {{"offset_us", 0, static_cast<std::uint8_t>(PointFieldType::kUint32), 1},
                  {"x", 4, static_cast<std::uint8_t>(PointFieldType::kFloat64), 1},
                  {"y", 12, static_cast<std::uint8_t>(PointFieldType::kFloat64), 1},
                  {"z", 20, static_cast<std::uint8_t>(PointFieldType::kFloat64), 1},
                  {"intensity", 28, static_cast<std::uint8_t>(PointFieldType::kUint8), 1},
                  {"ring", 29, static_cast<std::uint8_t>(PointFieldType::kUint8), 1}};
    msg.point_step = 30;
    msg.width = 3;
    msg.row_step = 90;
    msg.data.assign(90, 0);
    for (int i = 0; i < 3; ++i) {
        std::uint8_t* p = msg.data.data() + 30 * i;
        const std::uint32_t t_us = 25000U * static_cast<std::uint32_t>(i);
        const double xyz[3] = {1.5 * i, -2.0, 0.25};
        std::memcpy(p, &t_us, 4);
        std::memcpy(p + 4, xyz, 24);
        p[28] = static_cast<std::uint8_t>(100 + i);
        p[29] = static_cast<std::uint8_t>(3 * i);
    }
    PreprocessConfig cfg = config_for(LidarType::kGeneric, TimeUnit::kMicrosecond);
    cfg.time_field = "offset_us";
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    ASSERT_EQ(out.points.size(), 3U);
    EXPECT_FLOAT_EQ(out.points[2].x_m, 3.0F);
    EXPECT_FLOAT_EQ(out.points[2].y_m, -2.0F);
    EXPECT_FLOAT_EQ(out.points[2].intensity, 102.0F);
    EXPECT_EQ(out.points[2].ring, 6);
    EXPECT_FLOAT_EQ(out.points[1].time_s, 0.025F);
    EXPECT_NEAR(out.duration_s, 0.05, 1e-9);
}

// A driver that stamps the scan end gives negative offsets: the start moves to the first point.
TEST(Decode, NegativeOffsetsMoveTheStartBack) {
    core::Scan scan = make_scan(4, 10);
    for (auto& p : scan.points) p.time_s -= 0.1F;
    const PointCloud2Msg msg = encode_velodyne(scan, make_header());
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, config_for(LidarType::kVelodyne, TimeUnit::kSecond), kTopic,
                                   &out, &diag));
    const double min_t = scan.points.front().time_s;
    EXPECT_NEAR(out.start_stamp_s, static_cast<double>(kStampNs) * 1e-9 + min_t, 1e-9);
    EXPECT_FLOAT_EQ(out.points.front().time_s, 0.0F);
    EXPECT_NEAR(out.points.back().time_s, scan.points.back().time_s - min_t, 1e-6);
    EXPECT_NEAR(out.duration_s, scan.points.back().time_s - min_t, 1e-6);
}

TEST(Decode, MissingTimeFieldIsRejectedUnlessAllowed) {
    const PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
    // An Ouster config named "t", which a Velodyne cloud does not have (a named field is never
    // replaced by detection; point_time_test covers the detection when none is named).
    PreprocessConfig cfg = config_for(LidarType::kOuster, TimeUnit::kNanosecond);
    cfg.time_field = "t";
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudMissingTimeField), 1U);
    ASSERT_EQ(diag.messages().size(), 1U);
    EXPECT_NE(diag.messages()[0].find("/points @ t=1700000000.123457"), std::string::npos);
    EXPECT_NE(diag.messages()[0].find("'t'"), std::string::npos) << diag.messages()[0];
    EXPECT_NE(diag.messages()[0].find("time:float32"), std::string::npos);

    Diagnostics allowed;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &allowed, true));
    EXPECT_FALSE(out.has_point_time);
    EXPECT_EQ(out.points.size(), msg.width);
    EXPECT_EQ(out.duration_s, 0.0);
    for (const auto& p : out.points) ASSERT_EQ(p.time_s, 0.0F);
    EXPECT_EQ(allowed.count_of(kCloudNoPointTime), 1U);
    EXPECT_EQ(allowed.count_of(kCloudMissingTimeField), 0U);
}

TEST(Decode, WrongFieldTypesAreRejected) {
    const PreprocessConfig cfg = config_for(LidarType::kVelodyne, TimeUnit::kSecond);
    core::Scan out;
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.fields[0].datatype = static_cast<std::uint8_t>(PointFieldType::kUint8);  // x
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadFieldType), 1U);
        EXPECT_NE(diag.messages()[0].find("x:uint8"), std::string::npos) << diag.messages()[0];
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.fields[5].datatype = 9;  // time: not a PointField datatype
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadFieldType), 1U);
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.fields.erase(msg.fields.begin() + 2);  // no z
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudMissingXyz), 1U);
    }
}

TEST(Decode, BadPointStepAndDataSizeAreRejected) {
    const PreprocessConfig cfg = config_for(LidarType::kVelodyne, TimeUnit::kSecond);
    core::Scan out;
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.point_step = 20;  // time at 18 (4 bytes) no longer fits
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadPointStep), 1U);
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.point_step = 0;
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadPointStep), 1U);
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.data.resize(msg.data.size() - 1);  // last point cut short
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadDataSize), 1U);
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.width = std::numeric_limits<std::uint32_t>::max();  // overflow bait
        msg.height = std::numeric_limits<std::uint32_t>::max();
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBadDataSize), 1U);
    }
    {
        PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
        msg.is_bigendian = true;
        Diagnostics diag;
        EXPECT_FALSE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
        EXPECT_EQ(diag.count_of(kCloudBigEndian), 1U);
    }
}

TEST(Decode, OrganizedCloudWithRowPadding) {
    const core::Scan scan = make_scan(2, 5);  // 10 points as 2 rows of 5
    PointCloud2Msg flat = encode_velodyne(scan, make_header());
    PointCloud2Msg msg = flat;
    msg.height = 2;
    msg.width = 5;
    msg.row_step = 5 * 22 + 6;  // padding at each row end
    msg.data.assign(2 * msg.row_step, 0xAB);
    for (int row = 0; row < 2; ++row) {
        std::memcpy(msg.data.data() + row * msg.row_step, flat.data.data() + row * 5 * 22, 5 * 22);
    }
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, config_for(LidarType::kVelodyne, TimeUnit::kSecond), kTopic,
                                   &out, &diag));
    expect_same_points(scan, out, 0.0);
}

TEST(Decode, NonfinitePointsAreDroppedAndCounted) {
    core::Scan scan = make_scan(4, 10);
    scan.points[3].x_m = std::numeric_limits<float>::quiet_NaN();
    scan.points[17].z_m = std::numeric_limits<float>::infinity();
    scan.points[25].time_s = std::numeric_limits<float>::quiet_NaN();
    const PointCloud2Msg msg = encode_velodyne(scan, make_header());
    EXPECT_FALSE(msg.is_dense);
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, config_for(LidarType::kVelodyne, TimeUnit::kSecond), kTopic,
                                   &out, &diag));
    EXPECT_EQ(out.points.size(), scan.points.size() - 3);
    EXPECT_EQ(diag.count_of(kCloudNonfinitePoints), 3U);
    for (const auto& p : out.points) {
        ASSERT_TRUE(std::isfinite(p.x_m) && std::isfinite(p.z_m) && std::isfinite(p.time_s));
    }

    core::Scan all_nan = make_scan(1, 3);
    for (auto& p : all_nan.points) p.y_m = std::numeric_limits<float>::quiet_NaN();
    Diagnostics diag2;
    EXPECT_FALSE(decode_pointcloud2(encode_velodyne(all_nan, make_header()),
                                    config_for(LidarType::kVelodyne, TimeUnit::kSecond), kTopic,
                                    &out, &diag2));
    EXPECT_EQ(diag2.count_of(kCloudEmpty), 1U);
    EXPECT_EQ(diag2.count_of(kCloudNonfinitePoints), 3U);

    LivoxCustomMsg livox = encode_livox(make_scan(2, 4), make_header());
    livox.points[1].x_m = std::numeric_limits<float>::quiet_NaN();
    Diagnostics diag3;
    ASSERT_TRUE(decode_livox(livox, "/livox/lidar", &out, &diag3));
    EXPECT_EQ(out.points.size(), 7U);
    EXPECT_EQ(diag3.count_of(kCloudNonfinitePoints), 1U);
}

// Ouster's ns read with the default unit (s) spans ~1e8 s: refused, naming the unit.
TEST(Decode, TimeUnitMismatchIsRejected) {
    const PointCloud2Msg msg = encode_ouster(make_scan(), make_header());
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, config_for(LidarType::kOuster, TimeUnit::kSecond), kTopic,
                                    &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudTimeOutOfRange), 1U);
    EXPECT_NE(diag.messages()[0].find("timestamp_unit"), std::string::npos);

    LivoxCustomMsg livox = encode_livox(make_scan(2, 4), make_header());
    livox.points[2].offset_time_ns = 3000000000U;  // 3 s into a 0.1 s sweep
    Diagnostics diag2;
    EXPECT_FALSE(decode_livox(livox, "/livox/lidar", &out, &diag2));
    EXPECT_EQ(diag2.count_of(kCloudTimeOutOfRange), 1U);
}

TEST(Decode, EmptyCloudIsRejected) {
    core::Scan empty;
    const PointCloud2Msg msg = encode_velodyne(empty, make_header());
    core::Scan out;
    Diagnostics diag;
    EXPECT_FALSE(decode_pointcloud2(msg, config_for(LidarType::kVelodyne, TimeUnit::kSecond),
                                    kTopic, &out, &diag));
    EXPECT_EQ(diag.count_of(kCloudEmpty), 1U);
}

TEST(Decode, DecodeReusesTheScanBuffer) {
    const PointCloud2Msg msg = encode_velodyne(make_scan(), make_header());
    const PreprocessConfig cfg = config_for(LidarType::kVelodyne, TimeUnit::kSecond);
    core::Scan out;
    Diagnostics diag;
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    const core::LidarPoint* buffer = out.points.data();
    ASSERT_TRUE(decode_pointcloud2(msg, cfg, kTopic, &out, &diag));
    EXPECT_EQ(out.points.data(), buffer);
    EXPECT_EQ(out.points.size(), msg.width);
}

// ---- The specialised point loop (float32 x, y, z) against the generic one (float64 x, y, z) ----

// One field of a hand-made cloud: its name, type and the value of point i (as double).
struct TestField {
    std::string name;
    PointFieldType type;
};

template <class T>
void put(std::uint8_t* p, double v) {
    const T t = static_cast<T>(v);
    std::memcpy(p, &t, sizeof(T));
}

void put_value(std::uint8_t* p, PointFieldType type, double v) {
    switch (type) {
        case PointFieldType::kInt8:
            return put<std::int8_t>(p, v);
        case PointFieldType::kUint8:
            return put<std::uint8_t>(p, v);
        case PointFieldType::kInt16:
            return put<std::int16_t>(p, v);
        case PointFieldType::kUint16:
            return put<std::uint16_t>(p, v);
        case PointFieldType::kInt32:
            return put<std::int32_t>(p, v);
        case PointFieldType::kUint32:
            return put<std::uint32_t>(p, v);
        case PointFieldType::kFloat32:
            return put<float>(p, v);
        case PointFieldType::kFloat64:
            return put<double>(p, v);
    }
}

std::uint32_t type_size(PointFieldType type) {
    switch (type) {
        case PointFieldType::kInt8:
        case PointFieldType::kUint8:
            return 1;
        case PointFieldType::kInt16:
        case PointFieldType::kUint16:
            return 2;
        case PointFieldType::kInt32:
        case PointFieldType::kUint32:
        case PointFieldType::kFloat32:
            return 4;
        case PointFieldType::kFloat64:
            return 8;
    }
    return 0;
}

// A cloud of `values.size()` points with `fields` packed in order after a 3-byte pad (so that
// nothing is aligned), x, y, z first with type `xyz`.
PointCloud2Msg pack_cloud(PointFieldType xyz, const std::vector<TestField>& rest,
                          const std::vector<std::vector<double>>& values) {
    PointCloud2Msg msg;
    msg.header = make_header();
    std::uint32_t offset = 3;
    std::vector<TestField> fields = {{"x", xyz}, {"y", xyz}, {"z", xyz}};
    fields.insert(fields.end(), rest.begin(), rest.end());
    for (const TestField& f : fields) {
        msg.fields.push_back({f.name, offset, static_cast<std::uint8_t>(f.type), 1});
        offset += type_size(f.type);
    }
    msg.point_step = offset + 1;
    msg.width = static_cast<std::uint32_t>(values.size());
    msg.height = 1;
    msg.row_step = msg.width * msg.point_step;
    msg.data.assign(msg.row_step, 0x5A);
    for (std::size_t i = 0; i < values.size(); ++i) {
        for (std::size_t k = 0; k < fields.size(); ++k) {
            put_value(msg.data.data() + i * msg.point_step + msg.fields[k].offset, fields[k].type,
                      values[i][k]);
        }
    }
    return msg;
}

TEST(Decode, SpecialisedAndGenericPointLoopsGiveTheSameScan) {
    // Velodyne float time, Ouster uint32 ns, float64 offsets, Hesai float64 absolute, an
    // absolute float32, and none; every intensity and ring type the fast loop takes, and an
    // int16 intensity it does not. The twin with float64 x, y, z (the same values) always takes
    // the generic loop, and must give the same bytes, stamps and counts.
    struct TimeCase {
        std::string field;
        PointFieldType type;
        bool absolute;
        TimeUnit unit;
        double scale;  // value per second
        double base;   // added to the offset
    };
    const double stamp_s = static_cast<double>(kStampNs) * 1e-9;
    const std::vector<TimeCase> times = {
        {"time", PointFieldType::kFloat32, false, TimeUnit::kSecond, 1.0, -0.02},
        {"t", PointFieldType::kUint32, false, TimeUnit::kNanosecond, 1e9, 0.0},
        {"time", PointFieldType::kFloat64, false, TimeUnit::kMillisecond, 1e3, 0.0},
        {"timestamp", PointFieldType::kFloat64, true, TimeUnit::kSecond, 1.0, stamp_s},
        {"time", PointFieldType::kFloat32, true, TimeUnit::kSecond, 1.0, 3.0},
        {"", PointFieldType::kFloat32, false, TimeUnit::kSecond, 1.0, 0.0},
    };
    const std::vector<std::pair<std::string, PointFieldType>> intensities = {
        {"intensity", PointFieldType::kFloat32},
        {"intensity", PointFieldType::kUint16},
        {"intensity", PointFieldType::kUint8},
        {"intensity", PointFieldType::kInt16},
        {"", PointFieldType::kFloat32}};
    const std::vector<std::pair<std::string, PointFieldType>> rings = {
        {"ring", PointFieldType::kUint16}, {"ring", PointFieldType::kUint8}, {"", {}}};
    const double inf = std::numeric_limits<double>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    int compared = 0;
    int refused = 0;  // the same way by both: absolute times far from the header under auto
    for (const TimeCase& tc : times) {
        for (const auto& [iname, itype] : intensities) {
            for (const auto& [rname, rtype] : rings) {
                for (const char* stamp : {"auto", "first_point", "last_point"}) {
                    std::vector<TestField> rest;
                    if (!tc.field.empty()) rest.push_back({tc.field, tc.type});
                    if (!iname.empty()) rest.push_back({iname, itype});
                    if (!rname.empty()) rest.push_back({rname, rtype});
                    std::vector<std::vector<double>> values;
                    for (int i = 0; i < 300; ++i) {
                        const double a = 0.021 * i;
                        std::vector<double> v = {
                            static_cast<double>(static_cast<float>(7.3 * std::cos(a))),
                            static_cast<double>(static_cast<float>(-4.1 * std::sin(a))),
                            static_cast<double>(static_cast<float>(0.01 * i - 1.0))};
                        if (i == 17) v[0] = nan;
                        if (i == 40) v[2] = -inf;
                        if (i == 41) v[1] = 3.4e38;  // finite float, 4e38 would not be one
                        if (!tc.field.empty()) {
                            double t = tc.base + 1e-4 * ((i * 37) % 300);
                            if (i == 99 && tc.type != PointFieldType::kUint32) t = nan;
                            v.push_back(t * tc.scale);
                        }
                        if (!iname.empty()) {
                            double inten = (i * 13) % 250;
                            if (itype == PointFieldType::kFloat32 && i == 5) inten = nan;
                            if (itype == PointFieldType::kFloat32 && i == 6) inten = inf;
                            if (itype == PointFieldType::kFloat32 && i == 7) inten = -3.5;
                            if (itype == PointFieldType::kInt16 && i == 8) inten = -300;
                            v.push_back(inten);
                        }
                        if (!rname.empty()) v.push_back(i % 64);
                        values.push_back(v);
                    }
                    PreprocessConfig cfg = config_for(LidarType::kGeneric, tc.unit);
                    cfg.time_field = tc.field.empty() ? "time" : tc.field;
                    cfg.time_absolute = tc.absolute;
                    cfg.scan_stamp = stamp;
                    const PointCloud2Msg fast = pack_cloud(PointFieldType::kFloat32, rest, values);
                    const PointCloud2Msg generic =
                        pack_cloud(PointFieldType::kFloat64, rest, values);
                    core::Scan a;
                    core::Scan b;
                    Diagnostics da;
                    Diagnostics db;
                    const bool ok_a = decode_pointcloud2(fast, cfg, kTopic, &a, &da, true);
                    const bool ok_b = decode_pointcloud2(generic, cfg, kTopic, &b, &db, true);
                    const std::string what = "time '" + tc.field + "' intensity '" + iname +
                                             "' ring '" + rname + "' " + stamp;
                    ASSERT_EQ(ok_a, ok_b) << what;
                    EXPECT_EQ(da.total(), db.total()) << what;
                    EXPECT_EQ(da.count_of(kCloudTimeOutOfRange), db.count_of(kCloudTimeOutOfRange))
                        << what;
                    if (!ok_a) {
                        ++refused;
                        continue;
                    }
                    EXPECT_EQ(da.count_of(kCloudNonfinitePoints),
                              db.count_of(kCloudNonfinitePoints))
                        << what;
                    EXPECT_EQ(da.total(), db.total()) << what;
                    EXPECT_GE(da.count_of(kCloudNonfinitePoints), 2U) << what;
                    ASSERT_EQ(a.points.size(), b.points.size()) << what;
                    EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(),
                                          a.points.size() * sizeof(core::LidarPoint)),
                              0)
                        << what;
                    EXPECT_EQ(a.start_stamp_s, b.start_stamp_s) << what;
                    EXPECT_EQ(a.duration_s, b.duration_s) << what;
                    EXPECT_EQ(a.has_point_time, b.has_point_time) << what;
                    ++compared;
                }
            }
        }
    }
    EXPECT_EQ(compared + refused, 6 * 5 * 3 * 3);
    EXPECT_EQ(refused, 5 * 3);  // the float32 absolute times at 3 s, header at 1.7e9 s, auto
}

}  // namespace
}  // namespace plumb::io
