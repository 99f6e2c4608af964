// BagSource: event order and content from written bags, topic errors, and every bad-input case
// (duplicate / backwards IMU stamps, LiDAR stamps going back, clouds without the time field,
// NaN points, undecodable messages, truncated and corrupt files), each counted with topic and
// time while the stream goes on.
#include "plumb/io/bag_source.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "plumb/io/decode.hpp"
#include "plumb/io/encode.hpp"
#include "plumb/io/modifiers.hpp"
#include "support/messages.hpp"

namespace plumb::io {
namespace {

namespace fs = std::filesystem;

constexpr std::int64_t kT0 = 1650000000000000000;
constexpr std::int64_t kMs = 1000000;

std::string temp_path(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / "plumb_bag_source_test";
    fs::create_directories(dir);
    return (dir / name).string();
}

using test::header_at;

core::Scan sweep(int k) {
    core::Scan scan;
    for (int i = 0; i < 100; ++i) {
        core::LidarPoint p;
        const double a = 2.0 * M_PI * i / 100.0;
        p.x_m = static_cast<float>((10.0 + k) * std::cos(a));
        p.y_m = static_cast<float>((10.0 + k) * std::sin(a));
        p.z_m = static_cast<float>(0.01 * i);
        p.intensity = static_cast<float>(i);
        p.ring = static_cast<std::uint16_t>(i % 16);
        p.time_s = static_cast<float>(0.001 * i);
        scan.points.push_back(p);
    }
    return scan;
}

ImuMsg imu_at(std::int64_t stamp_ns, double gz = 0.1) {
    core::ImuSample s;
    s.gyr_radps = {0.0, 0.0, gz};
    s.acc_mps2 = {0.0, 0.0, 9.81};
    return encode_imu(s, header_at(stamp_ns, "imu"));
}

// An Ouster cloud whose time field is renamed to a name no driver uses: a cloud without time.
PointCloud2Msg without_time(const core::Scan& scan, const Header& header) {
    PointCloud2Msg msg = encode_ouster(scan, header);
    for (auto& f : msg.fields) {
        if (f.name == "t") f.name = "tick";
    }
    return msg;
}

PlumbConfig velodyne_config() {
    PlumbConfig cfg;
    cfg.common.lid_topic = "/velodyne_points";
    cfg.common.imu_topic = "/imu/data";
    cfg.preprocess.lidar_type = LidarType::kVelodyne;
    cfg.preprocess.timestamp_unit = TimeUnit::kSecond;
    return cfg;
}

// 1 s of data: IMU at 100 Hz, scans at 10 Hz (stamped at their start), ground truth at 10 Hz.
std::string write_good_bag(const std::string& name, bool livox = false,
                           BagCompression c = BagCompression::kLz4) {
    const std::string path = temp_path(name);
    auto w = BagWriter::open(path, c);
    EXPECT_TRUE(w.ok()) << w.error();
    for (int i = 0; i < 100; ++i) {
        EXPECT_TRUE(w->write("/imu/data", imu_at(kT0 + i * 10 * kMs, 0.01 * i)).ok());
    }
    for (int k = 0; k < 10; ++k) {
        const std::int64_t t = kT0 + k * 100 * kMs + 5 * kMs;
        if (livox) {
            EXPECT_TRUE(w->write("/livox/lidar", encode_livox(sweep(k), header_at(t))).ok());
        } else {
            EXPECT_TRUE(w->write("/velodyne_points", encode_velodyne(sweep(k), header_at(t))).ok());
        }
        PoseStampedMsg gt;
        gt.header = header_at(t + 2 * kMs, "world");
        gt.position_m = {0.1 * k, 0.0, 0.0};
        EXPECT_TRUE(w->write("/gt", gt).ok());
    }
    EXPECT_TRUE(w->close().ok());
    return path;
}

struct Drained {
    std::vector<SourceEvent> events;
    int imu = 0;
    int scans = 0;
    int gt = 0;
};

Drained drain(BagSource* source) {
    Drained d;
    SourceEvent e;
    while (source->next(&e)) {
        d.events.push_back(e);
        if (e.kind == EventKind::kImu) ++d.imu;
        if (e.kind == EventKind::kScan) ++d.scans;
        if (e.kind == EventKind::kGroundTruth) ++d.gt;
    }
    return d;
}

bool has_message(const Diagnostics& d, const std::string& needle) {
    for (const auto& m : d.messages()) {
        if (m.find(needle) != std::string::npos) return true;
    }
    return false;
}

TEST(BagSource, DeliversEveryStreamInRecordOrder) {
    const std::string path = write_good_bag("good.bag");
    PlumbConfig cfg = velodyne_config();
    cfg.common.gt_topic = "/gt";
    cfg.common.time_offset_lidar_to_imu_s = 0.002;
    auto source = BagSource::open(path, cfg);
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_FALSE((*source)->lidar_is_livox());
    EXPECT_NE((*source)->describe().find("/velodyne_points (sensor_msgs/PointCloud2, 10)"),
              std::string::npos)
        << (*source)->describe();

    const Drained d = drain(source->get());
    EXPECT_EQ(d.imu, 100);
    EXPECT_EQ(d.scans, 10);
    EXPECT_EQ(d.gt, 10);
    EXPECT_EQ((*source)->diagnostics().total(), 0U);
    EXPECT_EQ((*source)->scan_count(), 10U);
    EXPECT_EQ((*source)->imu_count(), 100U);

    const double t0 = static_cast<double>(kT0) * 1e-9;
    int scan_index = 0;
    for (const auto& e : d.events) {
        if (e.kind == EventKind::kScan) {
            // Header stamp (scan start) + the configured LiDAR-to-IMU offset.
            EXPECT_NEAR(e.scan.start_stamp_s, t0 + 0.1 * scan_index + 0.005 + 0.002, 1e-6);
            EXPECT_EQ(e.scan.points.size(), 100U);
            EXPECT_NEAR(e.scan.duration_s, 0.099, 1e-6);
            EXPECT_FLOAT_EQ(e.scan.points[25].y_m, static_cast<float>(10.0 + scan_index));
            ++scan_index;
        } else if (e.kind == EventKind::kImu) {
            EXPECT_DOUBLE_EQ(e.imu.acc_mps2.z(), 9.81);
            EXPECT_FALSE(e.imu_orientation_valid);  // encode_imu marks it absent
        } else {
            EXPECT_NEAR(e.ground_truth.pos_world_m.x(), 0.1 * (scan_index - 1), 1e-12);
        }
    }
    // IMU events come out in stamp order (the record order of this bag).
    double last_imu = 0.0;
    for (const auto& e : d.events) {
        if (e.kind != EventKind::kImu) continue;
        EXPECT_GT(e.imu.stamp_s, last_imu);
        last_imu = e.imu.stamp_s;
    }
    EXPECT_NEAR(event_stamp_s(d.events.back()), t0 + 0.99, 1e-6);
}

// An empty IMU topic (layout lidar_only) reads the scans only, though the bag has IMU.
TEST(BagSource, EmptyImuTopicReadsScansOnly) {
    const std::string path = write_good_bag("no_imu.bag");
    PlumbConfig cfg = velodyne_config();
    cfg.common.imu_topic = "";
    auto source = BagSource::open(path, cfg);
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_NE((*source)->describe().find("imu none"), std::string::npos) << (*source)->describe();
    const Drained d = drain(source->get());
    EXPECT_EQ(d.imu, 0);
    EXPECT_EQ(d.scans, 10);
    EXPECT_EQ((*source)->diagnostics().total(), 0U);
    EXPECT_EQ((*source)->imu_count(), 0U);
}

TEST(BagSource, LivoxTopicIsDetectedFromTheDatatype) {
    const std::string path = write_good_bag("livox.bag", /*livox=*/true, BagCompression::kBz2);
    PlumbConfig cfg = velodyne_config();
    cfg.common.lid_topic = "/livox/lidar";
    cfg.preprocess.lidar_type = LidarType::kLivox;
    auto source = BagSource::open(path, cfg);
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_TRUE((*source)->lidar_is_livox());
    const Drained d = drain(source->get());
    EXPECT_EQ(d.scans, 10);
    EXPECT_EQ(d.imu, 100);
    EXPECT_EQ(d.gt, 0);  // gt_topic not set: not read
    for (const auto& e : d.events) {
        if (e.kind != EventKind::kScan) continue;
        EXPECT_EQ(e.scan.points.size(), 100U);
        EXPECT_NEAR(e.scan.points[40].time_s, 0.040, 1e-6);
        EXPECT_FLOAT_EQ(e.scan.points[40].intensity, 40.0F);
    }
}

TEST(BagSource, MissingOrMistypedTopicsAreErrorsListingTheBag) {
    const std::string path = write_good_bag("topics.bag");
    {
        PlumbConfig cfg = velodyne_config();
        cfg.common.lid_topic = "/points_raw";
        auto source = BagSource::open(path, cfg);
        ASSERT_FALSE(source.ok());
        EXPECT_NE(source.error().find("LiDAR topic '/points_raw'"), std::string::npos);
        EXPECT_NE(source.error().find("/imu/data (sensor_msgs/Imu, 100)"), std::string::npos)
            << source.error();
        EXPECT_NE(source.error().find("/velodyne_points (sensor_msgs/PointCloud2, 10)"),
                  std::string::npos);
    }
    {
        PlumbConfig cfg = velodyne_config();
        cfg.common.imu_topic = "/imu";
        auto source = BagSource::open(path, cfg);
        ASSERT_FALSE(source.ok());
        EXPECT_NE(source.error().find("IMU topic '/imu'"), std::string::npos) << source.error();
    }
    {
        PlumbConfig cfg = velodyne_config();
        cfg.common.imu_topic = "/gt";  // a PoseStamped topic
        auto source = BagSource::open(path, cfg);
        ASSERT_FALSE(source.ok());
        EXPECT_NE(source.error().find("geometry_msgs/PoseStamped"), std::string::npos);
    }
    {
        PlumbConfig cfg = velodyne_config();
        cfg.common.gt_topic = "/vicon";  // replay goes on without ground truth
        auto source = BagSource::open(path, cfg);
        ASSERT_TRUE(source.ok()) << source.error();
        EXPECT_EQ((*source)->diagnostics().count_of(kGtTopicMissing), 1U);
        EXPECT_TRUE(has_message((*source)->diagnostics(), "/vicon"));
        const Drained d = drain(source->get());
        EXPECT_EQ(d.scans, 10);
        EXPECT_EQ(d.gt, 0);
    }
    {
        auto source = BagSource::open(temp_path("nope.bag"), velodyne_config());
        ASSERT_FALSE(source.ok());
        EXPECT_NE(source.error().find("nope.bag"), std::string::npos);
    }
}

// Recorded (arrival) order differs from header stamps here, as with a real recorder: a
// duplicate IMU stamp, one going back, and a LiDAR scan whose stamp jumps back.
TEST(BagSource, NonIncreasingStampsAreRejectedAndCounted) {
    const std::string path = temp_path("stamps.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        const std::int64_t stamps_ms[] = {0, 10, 20, 20, 30, 25, 40, 50};
        for (int i = 0; i < 8; ++i) {
            ASSERT_TRUE(
                w->write("/imu/data", imu_at(kT0 + stamps_ms[i] * kMs), kT0 + i * 10 * kMs + 1)
                    .ok());
        }
        const std::int64_t scan_ms[] = {0, 100, 50, 200, 200};
        for (int k = 0; k < 5; ++k) {
            ASSERT_TRUE(w->write("/velodyne_points",
                                 encode_velodyne(sweep(k), header_at(kT0 + scan_ms[k] * kMs)),
                                 kT0 + k * 100 * kMs + 5)
                            .ok());
        }
    }
    auto source = BagSource::open(path, velodyne_config());
    ASSERT_TRUE(source.ok()) << source.error();
    const Drained d = drain(source->get());
    EXPECT_EQ(d.imu, 6);    // 20 (second) and 25 refused
    EXPECT_EQ(d.scans, 3);  // 50 (back) and the second 200 (duplicate) refused
    const Diagnostics& diag = (*source)->diagnostics();
    EXPECT_EQ(diag.count_of(kImuTimeNotIncreasing), 2U);
    EXPECT_EQ(diag.count_of(kLidarTimeNotIncreasing), 2U);
    EXPECT_TRUE(has_message(diag, "/imu/data @ t=1650000000.020000 s: duplicate stamp"));
    EXPECT_TRUE(has_message(diag, "/imu/data @ t=1650000000.025000 s: stamp goes back by 0.005"));
    EXPECT_TRUE(has_message(
        diag, "/velodyne_points @ t=1650000000.050000 s: scan start goes back by 0.05"));
    EXPECT_TRUE(has_message(diag, "/velodyne_points @ t=1650000000.200000 s: duplicate"));
    // What was delivered is strictly increasing per stream.
    double last_imu = 0.0;
    double last_scan = 0.0;
    for (const auto& e : d.events) {
        if (e.kind == EventKind::kImu) {
            EXPECT_GT(e.imu.stamp_s, last_imu);
            last_imu = e.imu.stamp_s;
        } else if (e.kind == EventKind::kScan) {
            EXPECT_GT(e.scan.start_stamp_s, last_scan);
            last_scan = e.scan.start_stamp_s;
        }
    }
}

// Clouds without the configured time field, with NaN points or wrong field types, and bytes
// on the LiDAR topic that are not a PointCloud2: each counted, replay continues.
TEST(BagSource, BadCloudsAreSkippedAndCounted) {
    const std::string path = temp_path("bad_clouds.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        for (int i = 0; i < 50; ++i)
            ASSERT_TRUE(w->write("/imu/data", imu_at(kT0 + i * 10 * kMs)).ok());
        ASSERT_TRUE(
            w->write("/velodyne_points", encode_velodyne(sweep(0), header_at(kT0 + 1))).ok());
        // No time field under any name a driver uses (an Ouster `t` would be detected).
        ASSERT_TRUE(
            w->write("/velodyne_points", without_time(sweep(1), header_at(kT0 + 100 * kMs))).ok());
        // Three NaN points.
        core::Scan nan_scan = sweep(2);
        for (int i : {3, 30, 60}) nan_scan.points[i].x_m = std::numeric_limits<float>::quiet_NaN();
        ASSERT_TRUE(
            w->write("/velodyne_points", encode_velodyne(nan_scan, header_at(kT0 + 200 * kMs)))
                .ok());
        // x stored as uint16.
        PointCloud2Msg bad_type = encode_velodyne(sweep(3), header_at(kT0 + 300 * kMs));
        bad_type.fields[0].datatype = static_cast<std::uint8_t>(PointFieldType::kUint16);
        ASSERT_TRUE(w->write("/velodyne_points", bad_type).ok());
        // A std_msgs/String on the LiDAR topic: rosbag files it under the topic's existing
        // PointCloud2 connection, so the bytes are labelled PointCloud2 and do not parse.
        ASSERT_TRUE(w->write("/velodyne_points", "not a cloud", kT0 + 350 * kMs).ok());
        ASSERT_TRUE(
            w->write("/velodyne_points", encode_velodyne(sweep(4), header_at(kT0 + 400 * kMs)))
                .ok());
    }
    auto source = BagSource::open(path, velodyne_config());
    ASSERT_TRUE(source.ok()) << source.error();
    const Drained d = drain(source->get());
    EXPECT_EQ(d.imu, 50);
    EXPECT_EQ(d.scans, 3);  // sweeps 0, 2 (NaNs dropped) and 4
    const Diagnostics& diag = (*source)->diagnostics();
    EXPECT_EQ(diag.count_of(kCloudMissingTimeField), 1U);
    EXPECT_EQ(diag.count_of(kCloudNonfinitePoints), 3U);
    EXPECT_EQ(diag.count_of(kCloudBadFieldType), 1U);
    EXPECT_EQ(diag.count_of(kMessageUndecodable), 1U);
    EXPECT_TRUE(has_message(diag, "/velodyne_points @ t=1650000000.100000 s: no per-point time"));
    EXPECT_TRUE(has_message(diag,
                            "/velodyne_points @ t=1650000000.350000 s: cannot deserialize "
                            "sensor_msgs/PointCloud2 (15 bytes)"));
    int scan_index = 0;
    for (const auto& e : d.events) {
        if (e.kind != EventKind::kScan) continue;
        EXPECT_EQ(e.scan.points.size(), scan_index == 1 ? 97U : 100U);
        ++scan_index;
    }
}

TEST(BagSource, DeskewFallbackDeliversCloudsWithoutTime) {
    const std::string path = temp_path("no_time.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(kT0)).ok());
        ASSERT_TRUE(w->write("/velodyne_points", without_time(sweep(0), header_at(kT0 + 1))).ok());
    }
    PlumbConfig cfg = velodyne_config();
    cfg.estimator.deskew_yaw_fallback = true;
    auto source = BagSource::open(path, cfg);
    ASSERT_TRUE(source.ok());
    const Drained d = drain(source->get());
    ASSERT_EQ(d.scans, 1);
    EXPECT_FALSE(d.events.back().scan.has_point_time);
    EXPECT_EQ((*source)->diagnostics().count_of(kCloudNoPointTime), 1U);
}

TEST(BagSource, NonfiniteImuIsRejected) {
    const std::string path = temp_path("nan_imu.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(kT0)).ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(kT0 + 10 * kMs, std::nan(""))).ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(kT0 + 20 * kMs)).ok());
        ASSERT_TRUE(
            w->write("/velodyne_points", encode_velodyne(sweep(0), header_at(kT0 + 1))).ok());
    }
    auto source = BagSource::open(path, velodyne_config());
    ASSERT_TRUE(source.ok());
    const Drained d = drain(source->get());
    EXPECT_EQ(d.imu, 2);
    EXPECT_EQ((*source)->diagnostics().count_of(kImuNonfinite), 1U);
    EXPECT_TRUE(has_message((*source)->diagnostics(), "/imu/data @ t=1650000000.010000"));
}

std::vector<char> slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(BagSource, TruncatedBagIsAClearOpenError) {
    const std::string full = write_good_bag("to_cut.bag", false, BagCompression::kNone);
    const std::vector<char> bytes = slurp(full);
    const std::string cut = temp_path("cut.bag");
    {
        std::ofstream out(cut, std::ios::binary | std::ios::trunc);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
    }
    auto source = BagSource::open(cut, velodyne_config());
    ASSERT_FALSE(source.ok());
    EXPECT_NE(source.error().find(cut), std::string::npos);
    EXPECT_NE(source.error().find("truncated"), std::string::npos) << source.error();
}

// librosbag reads chunks lazily: damage after open() (a disk error, a file being overwritten)
// surfaces in next(), which ends the stream with a counted kBagTruncated instead of throwing.
TEST(BagSource, DamageFoundWhileReadingEndsTheStreamCounted) {
    const std::string path = write_good_bag("damaged_later.bag", false, BagCompression::kBz2);
    auto source = BagSource::open(path, velodyne_config());
    ASSERT_TRUE(source.ok()) << source.error();
    {
        std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(4200);  // inside the first chunk's compressed data
        const std::vector<char> zeros(200, 0);
        f.write(zeros.data(), static_cast<std::streamsize>(zeros.size()));
    }
    const Drained d = drain(source->get());
    EXPECT_LT(d.events.size(), 120U);
    const Diagnostics& diag = (*source)->diagnostics();
    EXPECT_EQ(diag.count_of(kBagTruncated), 1U);
    EXPECT_TRUE(has_message(diag, "reading stopped after")) << diag.messages().size();
    SourceEvent e;
    EXPECT_FALSE((*source)->next(&e));  // stays ended
    EXPECT_EQ(diag.count_of(kBagTruncated), 1U);
}

}  // namespace
}  // namespace plumb::io

namespace plumb::io {
namespace {

// 1 s at 100 Hz IMU and 10 Hz scans, recorded at the true times; the header stamps are the true
// times plus `imu_header_offset_ns` (IMU) and either zero or the true times (scans).
std::string write_clock_bag(const std::string& name, std::int64_t imu_header_offset_ns,
                            bool zero_scan_stamps) {
    const std::string path = temp_path(name);
    auto w = BagWriter::open(path);
    EXPECT_TRUE(w.ok()) << w.error();
    for (int i = 0; i < 100; ++i) {
        const std::int64_t t = kT0 + i * 10 * kMs;
        EXPECT_TRUE(w->write("/imu/data", imu_at(t + imu_header_offset_ns), t + 1).ok());
    }
    for (int k = 0; k < 10; ++k) {
        const std::int64_t start = kT0 + k * 100 * kMs;
        const std::int64_t record = start + 100 * kMs;  // arrives at the sweep's end
        EXPECT_TRUE(w->write("/velodyne_points",
                             encode_velodyne(sweep(k), header_at(zero_scan_stamps ? 0 : start)),
                             record)
                        .ok());
    }
    EXPECT_TRUE(w->close().ok());
    return path;
}

TEST(BagSource, ZeroScanStampsNameTheRecordTimeOption) {
    const std::string path = write_clock_bag("zero_stamps.bag", 0, true);
    PlumbConfig cfg = velodyne_config();
    {
        auto source = BagSource::open(path, cfg);
        ASSERT_TRUE(source.ok()) << source.error();
        const Drained d = drain(source->get());
        EXPECT_EQ(d.scans, 0);
        const Diagnostics& diag = (*source)->diagnostics();
        // The first zero stamp is far from the IMU clock, the others repeat it.
        EXPECT_EQ(diag.count_of(kLidarImuClockOffset), 1U);
        EXPECT_EQ(diag.count_of(kLidarTimeNotIncreasing), 9U);
        EXPECT_TRUE(has_message(diag,
                                "duplicate scan start stamp; the header stamps are zero; if this "
                                "driver's header stamps are not usable, set common.lid_stamp: "
                                "record_time"));
    }
    cfg.common.lid_stamp = "record_time";
    auto source = BagSource::open(path, cfg);
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_NE((*source)->describe().find("lidar stamps: bag record time"), std::string::npos);
    const Drained d = drain(source->get());
    EXPECT_EQ(d.scans, 10);
    EXPECT_EQ((*source)->diagnostics().total(), 0U);
    int k = 0;
    for (const auto& e : d.events) {
        if (e.kind != EventKind::kScan) continue;
        // The record time stands in for the header stamp: the sweep's end here.
        EXPECT_NEAR(e.scan.start_stamp_s, (kT0 + k * 100 * kMs + 100 * kMs) * 1e-9, 1e-6);
        ++k;
    }
}

TEST(BagSource, GrossClockOffsetIsRefusedNamingTheOffset) {
    // IMU headers on a sensor clock 1000.25 s behind the LiDAR's.
    const std::int64_t offset_ns = -1000250 * kMs;
    const std::string path = write_clock_bag("clock_offset.bag", offset_ns, false);
    PlumbConfig cfg = velodyne_config();
    {
        auto source = BagSource::open(path, cfg);
        ASSERT_TRUE(source.ok()) << source.error();
        const Drained d = drain(source->get());
        EXPECT_EQ(d.imu, 100);
        EXPECT_EQ(d.scans, 0);
        const Diagnostics& diag = (*source)->diagnostics();
        EXPECT_EQ(diag.count_of(kLidarImuClockOffset), 10U);
        // The estimate (a scan's end against the newest IMU sample at its arrival) is within one
        // IMU period of the true 1000.25 s.
        EXPECT_TRUE(has_message(diag, "the LiDAR clock is 1000.25"));
        EXPECT_TRUE(has_message(diag, "s ahead of the IMU clock"));
        EXPECT_TRUE(has_message(diag, "set common.time_offset_lidar_to_imu: -1000.25"));
    }
    // Either remedy the message names gets every scan through.
    PlumbConfig with_offset = cfg;
    with_offset.common.time_offset_lidar_to_imu_s = -1000.25;
    PlumbConfig with_record = cfg;
    with_record.common.imu_stamp = "record_time";
    for (const PlumbConfig* c : {&with_offset, &with_record}) {
        auto source = BagSource::open(path, *c);
        ASSERT_TRUE(source.ok()) << source.error();
        const Drained d = drain(source->get());
        EXPECT_EQ(d.scans, 10);
        EXPECT_EQ(d.imu, 100);
        EXPECT_EQ((*source)->diagnostics().total(), 0U);
    }
    // Within one scan period the clocks count as agreeing (latency, sync error).
    const std::string near = write_clock_bag("clock_near.bag", -60 * kMs, false);
    auto source = BagSource::open(near, cfg);
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_EQ(drain(source->get()).scans, 10);
}

TEST(BagSource, DescribeNamesTheDetectedPointTimeLayout) {
    const std::string path = temp_path("luminar_layout.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(kT0)).ok());
        ASSERT_TRUE(
            w->write("/velodyne_points", encode_luminar(sweep(0), header_at(kT0 + 1))).ok());
    }
    auto source = BagSource::open(path, velodyne_config());
    ASSERT_TRUE(source.ok()) << source.error();
    EXPECT_NE((*source)->describe().find("per-point time: time_sec (uint32, s) + time_nsec (ns), "
                                         "absolute, detected (the cloud has no field 'time')"),
              std::string::npos)
        << (*source)->describe();
    EXPECT_EQ((*source)->point_time_layout().encoding, PointTimeEncoding::kSplit);
    const Drained d = drain(source->get());
    ASSERT_EQ(d.scans, 1);
    EXPECT_NEAR(d.events.back().scan.duration_s, 0.099, 1e-6);
}

}  // namespace
}  // namespace plumb::io
