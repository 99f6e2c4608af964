// BagReader / BagWriter: the rosbag.js format fixtures (three compressions, unsorted chunks, an
// empty bag), write -> read round trips of every type and compression, truncated and corrupt
// files, and a cross-check against Debian's python3-rosbag.
#include "plumb/io/bag.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "plumb/io/encode.hpp"
#include "support/messages.hpp"

namespace plumb::io {
namespace {

namespace fs = std::filesystem;

const std::string kBags = std::string(PLUMB_SHARED_TESTDATA) + "/bags";

#define SKIP_WITHOUT_FIXTURES()                                                              \
    if (!fs::exists(kBags + "/example.bag")) {                                               \
        GTEST_SKIP() << "fixtures absent: " << kBags << " (../shared/testdata not present)"; \
    }

std::string temp_path(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / "plumb_bag_test";
    fs::create_directories(dir);
    return (dir / name).string();
}

struct Record {
    std::string topic;
    std::string datatype;
    std::int64_t time_ns;
    std::vector<std::uint8_t> raw;
};

std::vector<Record> read_all(const BagReader& reader, const std::vector<std::string>& topics = {}) {
    std::vector<Record> out;
    const Status st = reader.visit(topics, [&](const BagMessage& m) {
        out.push_back({m.topic(), m.datatype(), m.time_ns(), m.raw()});
        return true;
    });
    EXPECT_TRUE(st.ok()) << st.error();
    return out;
}

// --- fixtures -------------------------------------------------------------------------------

TEST(BagFixtures, TopicsAndCountsOfTheExampleBag) {
    SKIP_WITHOUT_FIXTURES();
    auto reader = BagReader::open(kBags + "/example.bag");
    ASSERT_TRUE(reader.ok()) << reader.error();
    const std::map<std::string, std::uint64_t> expected = {{"/tf", 2688},
                                                           {"/turtle1/pose", 1344},
                                                           {"/turtle2/pose", 1344},
                                                           {"/turtle1/color_sensor", 1351},
                                                           {"/turtle2/color_sensor", 1344},
                                                           {"/turtle1/cmd_vel", 357},
                                                           {"/turtle2/cmd_vel", 208},
                                                           {"/rosout", 10},
                                                           {"/tf_static", 1}};
    std::map<std::string, std::uint64_t> got;
    for (const auto& t : reader->topics()) got[t.topic] = t.count;
    EXPECT_EQ(got, expected);
    EXPECT_EQ(reader->message_count(), 8647U);
    const auto pose = reader->topic("/turtle1/pose");
    ASSERT_TRUE(pose.has_value());
    EXPECT_EQ(pose->datatype, "turtlesim/Pose");
    EXPECT_EQ(pose->md5sum, "863b248d5016ca62ea2e895ae5265cf9");
}

TEST(BagFixtures, ThreeCompressionsGiveIdenticalMessages) {
    SKIP_WITHOUT_FIXTURES();
    auto plain = BagReader::open(kBags + "/example.bag");
    auto bz2 = BagReader::open(kBags + "/example-bz2.bag");
    auto lz4 = BagReader::open(kBags + "/example-lz4.bag");
    ASSERT_TRUE(plain.ok()) << plain.error();
    ASSERT_TRUE(bz2.ok()) << bz2.error();
    ASSERT_TRUE(lz4.ok()) << lz4.error();
    const auto a = read_all(*plain);
    const auto b = read_all(*bz2);
    const auto c = read_all(*lz4);
    ASSERT_EQ(a.size(), 8647U);
    ASSERT_EQ(b.size(), a.size());
    ASSERT_EQ(c.size(), a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].topic, b[i].topic) << i;
        ASSERT_EQ(a[i].topic, c[i].topic) << i;
        ASSERT_EQ(a[i].time_ns, b[i].time_ns) << i;
        ASSERT_EQ(a[i].time_ns, c[i].time_ns) << i;
        ASSERT_EQ(a[i].raw, b[i].raw) << i << " " << a[i].topic;
        ASSERT_EQ(a[i].raw, c[i].raw) << i << " " << a[i].topic;
        if (i > 0) {
            ASSERT_LE(a[i - 1].time_ns, a[i].time_ns) << i;
        }
    }
}

// turtlesim/Pose is five float32 (x, y, theta, linear_velocity, angular_velocity). The first
// message's values and record time are what python3-rosbag reads from the same file.
TEST(BagFixtures, FirstTurtlePoseContent) {
    SKIP_WITHOUT_FIXTURES();
    for (const char* name : {"/example.bag", "/example-bz2.bag", "/example-lz4.bag"}) {
        auto reader = BagReader::open(kBags + name);
        ASSERT_TRUE(reader.ok()) << reader.error();
        BagCursor cursor = reader->read({"/turtle1/pose"});
        EXPECT_EQ(cursor.size(), 1344U);
        BagMessage m;
        ASSERT_TRUE(cursor.next(&m)) << cursor.error();
        ASSERT_EQ(m.raw().size(), 20U);
        float v[5];
        std::memcpy(v, m.raw().data(), sizeof(v));
        EXPECT_EQ(v[0], 5.544444561004639F) << name;
        EXPECT_EQ(v[1], 5.544444561004639F) << name;
        EXPECT_EQ(v[2], 0.0F);
        EXPECT_EQ(m.time_ns(), 1396293888056045055);
        // Not one of plumb's types: every typed accessor refuses it.
        EXPECT_FALSE(m.as_imu().has_value());
        EXPECT_FALSE(m.as_pointcloud2().has_value());
        EXPECT_FALSE(m.as_string().has_value());
    }
}

TEST(BagFixtures, UnsortedChunksAreReadInTimeOrder) {
    SKIP_WITHOUT_FIXTURES();
    auto reader = BagReader::open(kBags + "/example-unsorted-chunks.bag");
    ASSERT_TRUE(reader.ok()) << reader.error();
    std::vector<std::string> texts;
    std::vector<std::int64_t> times;
    ASSERT_TRUE(reader
                    ->visit({"foo"},
                            [&](const BagMessage& m) {
                                const auto s = m.as_string();
                                EXPECT_TRUE(s.has_value());
                                texts.push_back(s.value_or(""));
                                times.push_back(m.time_ns());
                                return true;
                            })
                    .ok());
    EXPECT_EQ(texts, (std::vector<std::string>{"1", "2", "3"}));
    EXPECT_EQ(times, (std::vector<std::int64_t>{1000000000, 2000000000, 3000000000}));
}

TEST(BagFixtures, NoMessagesBagReadsEmpty) {
    SKIP_WITHOUT_FIXTURES();
    auto reader = BagReader::open(kBags + "/no-messages.bag");
    ASSERT_TRUE(reader.ok()) << reader.error();
    EXPECT_TRUE(reader->topics().empty());
    EXPECT_EQ(reader->message_count(), 0U);
    BagCursor cursor = reader->read();
    BagMessage m;
    EXPECT_FALSE(cursor.next(&m));
    EXPECT_FALSE(cursor.failed()) << cursor.error();
}

TEST(BagFixtures, VisitStopsWhenTheCallbackSaysSo) {
    SKIP_WITHOUT_FIXTURES();
    auto reader = BagReader::open(kBags + "/example-lz4.bag");
    ASSERT_TRUE(reader.ok());
    int seen = 0;
    ASSERT_TRUE(reader->visit({}, [&](const BagMessage&) { return ++seen < 10; }).ok());
    EXPECT_EQ(seen, 10);
}

// --- round trips ----------------------------------------------------------------------------

using test::header_at;

core::Scan small_scan(int k) {
    core::Scan scan;
    for (int i = 0; i < 50; ++i) {
        core::LidarPoint p;
        p.x_m = 1.0F + 0.5F * i + 0.01F * k;
        p.y_m = -2.0F + 0.25F * i;
        p.z_m = 0.1F * (i % 7);
        p.intensity = static_cast<float>((i * 5 + k) % 200);
        p.ring = static_cast<std::uint16_t>(i % 16);
        p.time_s = 0.002F * i;
        scan.points.push_back(p);
    }
    return scan;
}

ImuMsg imu_at(std::int64_t stamp_ns, int k) {
    core::ImuSample s;
    s.gyr_radps = {0.001 * k, -0.002 * k, 0.3};
    s.acc_mps2 = {0.1, 0.05 * k, 9.81};
    ImuMsg m = encode_imu(s, header_at(stamp_ns, "imu", static_cast<std::uint32_t>(k)));
    m.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitZ()));
    m.angular_velocity_covariance[4] = 1e-4 * k;
    m.linear_acceleration_covariance[8] = 2e-3;
    return m;
}

PoseStampedMsg pose_at(std::int64_t stamp_ns, int k) {
    PoseStampedMsg m;
    m.header = header_at(stamp_ns, "world", static_cast<std::uint32_t>(k));
    m.position_m = {1.0 * k, 2.0, -0.5 * k};
    m.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitX()));
    return m;
}

OdometryMsg odom_at(std::int64_t stamp_ns, int k) {
    OdometryMsg m;
    m.header = header_at(stamp_ns, "odom", static_cast<std::uint32_t>(k));
    m.child_frame_id = "base_link";
    m.position_m = {0.5 * k, -1.0, 0.25};
    m.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d::UnitY()));
    for (int i = 0; i < 36; ++i) m.pose_covariance[i] = 0.01 * i + k;
    m.linear_velocity_mps = {1.0, 0.1 * k, 0.0};
    m.angular_velocity_radps = {0.0, 0.0, 0.05 * k};
    m.twist_covariance[0] = 0.5;
    m.twist_covariance[35] = 0.25 * k;
    return m;
}

constexpr std::int64_t kT0 = 1600000000000000000;
constexpr int kN = 5;

void write_everything(BagWriter* w) {
    for (int k = 0; k < kN; ++k) {
        const std::int64_t t = kT0 + k * 100000000LL;
        ASSERT_TRUE(w->write("/velodyne_points",
                             encode_velodyne(small_scan(k), header_at(t, "velodyne", k)))
                        .ok());
        ASSERT_TRUE(
            w->write("/ouster/points", encode_ouster(small_scan(k), header_at(t + 1, "os", k)))
                .ok());
        ASSERT_TRUE(
            w->write("/livox/lidar", encode_livox(small_scan(k), header_at(t + 2, "livox", k)))
                .ok());
        ASSERT_TRUE(w->write("/imu/data", imu_at(t + 3, k)).ok());
        ASSERT_TRUE(w->write("/gt/pose", pose_at(t + 4, k)).ok());
        ASSERT_TRUE(w->write("/gt/odom", odom_at(t + 5, k)).ok());
        ASSERT_TRUE(w->write("/chatter", "hello " + std::to_string(k), t + 6).ok());
    }
}

void expect_quat_eq(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
    EXPECT_EQ(a.coeffs(), b.coeffs());
}

class BagRoundTrip : public ::testing::TestWithParam<BagCompression> {};

TEST_P(BagRoundTrip, EveryTypeReadsBackExactly) {
    const std::string path =
        temp_path("round_trip_" + std::to_string(static_cast<int>(GetParam())) + ".bag");
    {
        auto w = BagWriter::open(path, GetParam());
        ASSERT_TRUE(w.ok()) << w.error();
        write_everything(&*w);
        ASSERT_TRUE(w->close().ok());
    }
    auto reader = BagReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.error();
    std::map<std::string, BagTopicInfo> topics;
    for (const auto& t : reader->topics()) topics[t.topic] = t;
    ASSERT_EQ(topics.size(), 7U);
    EXPECT_EQ(topics["/velodyne_points"].datatype, kPointCloud2Type);
    EXPECT_EQ(topics["/velodyne_points"].md5sum, "1158d486dd51d683ce2f1be655c3c181");
    EXPECT_EQ(topics["/livox/lidar"].datatype, kLivoxCustomType);
    EXPECT_EQ(topics["/livox/lidar"].md5sum, kLivoxCustomMd5);
    EXPECT_EQ(topics["/imu/data"].datatype, kImuType);
    EXPECT_EQ(topics["/imu/data"].md5sum, "6a62c6daae103f4ff57a132d6f95cec2");
    EXPECT_EQ(topics["/gt/pose"].datatype, kPoseStampedType);
    EXPECT_EQ(topics["/gt/odom"].datatype, kOdometryType);
    EXPECT_EQ(topics["/chatter"].datatype, kStringType);
    for (const auto& [name, info] : topics)
        EXPECT_EQ(info.count, static_cast<unsigned>(kN)) << name;

    int index = 0;
    std::int64_t last_time = 0;
    const Status st = reader->visit({}, [&](const BagMessage& m) {
        const int k = index / 7;
        const std::int64_t t = kT0 + k * 100000000LL;
        EXPECT_GE(m.time_ns(), last_time);
        last_time = m.time_ns();
        ++index;
        if (m.topic() == "/velodyne_points" || m.topic() == "/ouster/points") {
            const bool velodyne = m.topic() == "/velodyne_points";
            const PointCloud2Msg expected =
                velodyne ? encode_velodyne(small_scan(k), header_at(t, "velodyne", k))
                         : encode_ouster(small_scan(k), header_at(t + 1, "os", k));
            const auto got = m.as_pointcloud2();
            EXPECT_TRUE(got.has_value());
            if (!got) return false;
            EXPECT_EQ(m.time_ns(), expected.header.stamp_ns);  // record time = header stamp
            EXPECT_EQ(got->header.stamp_ns, expected.header.stamp_ns);
            EXPECT_EQ(got->header.frame_id, expected.header.frame_id);
            EXPECT_EQ(got->header.seq, expected.header.seq);
            EXPECT_EQ(got->width, expected.width);
            EXPECT_EQ(got->point_step, expected.point_step);
            EXPECT_EQ(got->row_step, expected.row_step);
            EXPECT_EQ(got->is_dense, expected.is_dense);
            EXPECT_EQ(got->data, expected.data);
            EXPECT_EQ(got->fields.size(), expected.fields.size());
            for (std::size_t i = 0; i < expected.fields.size() && i < got->fields.size(); ++i) {
                EXPECT_EQ(got->fields[i].name, expected.fields[i].name);
                EXPECT_EQ(got->fields[i].offset, expected.fields[i].offset);
                EXPECT_EQ(got->fields[i].datatype, expected.fields[i].datatype);
            }
        } else if (m.topic() == "/livox/lidar") {
            const LivoxCustomMsg expected =
                encode_livox(small_scan(k), header_at(t + 2, "livox", k));
            const auto got = m.as_livox();
            EXPECT_TRUE(got.has_value());
            if (!got) return false;
            EXPECT_EQ(m.raw().size(), 4U + 8 + 4 + 5 + 8 + 4 + 1 + 3 + 4 + 19 * 50);
            EXPECT_EQ(got->header.stamp_ns, expected.header.stamp_ns);
            EXPECT_EQ(got->header.frame_id, "livox");
            EXPECT_EQ(got->timebase_ns, expected.timebase_ns);
            EXPECT_EQ(got->point_num, expected.point_num);
            EXPECT_EQ(got->points.size(), expected.points.size());
            for (std::size_t i = 0; i < expected.points.size() && i < got->points.size(); ++i) {
                EXPECT_EQ(got->points[i].offset_time_ns, expected.points[i].offset_time_ns);
                EXPECT_EQ(got->points[i].x_m, expected.points[i].x_m);
                EXPECT_EQ(got->points[i].y_m, expected.points[i].y_m);
                EXPECT_EQ(got->points[i].z_m, expected.points[i].z_m);
                EXPECT_EQ(got->points[i].reflectivity, expected.points[i].reflectivity);
                EXPECT_EQ(got->points[i].tag, expected.points[i].tag);
                EXPECT_EQ(got->points[i].line, expected.points[i].line);
            }
        } else if (m.topic() == "/imu/data") {
            const ImuMsg expected = imu_at(t + 3, k);
            const auto got = m.as_imu();
            EXPECT_TRUE(got.has_value());
            if (!got) return false;
            EXPECT_EQ(got->header.stamp_ns, expected.header.stamp_ns);
            expect_quat_eq(got->orientation, expected.orientation);
            EXPECT_EQ(got->orientation_covariance, expected.orientation_covariance);
            EXPECT_EQ(got->angular_velocity_radps, expected.angular_velocity_radps);
            EXPECT_EQ(got->angular_velocity_covariance, expected.angular_velocity_covariance);
            EXPECT_EQ(got->linear_acceleration_mps2, expected.linear_acceleration_mps2);
            EXPECT_EQ(got->linear_acceleration_covariance, expected.linear_acceleration_covariance);
            EXPECT_FALSE(m.as_pose_stamped().has_value());  // wrong type refused
        } else if (m.topic() == "/gt/pose") {
            const PoseStampedMsg expected = pose_at(t + 4, k);
            const auto got = m.as_pose_stamped();
            EXPECT_TRUE(got.has_value());
            if (!got) return false;
            EXPECT_EQ(got->header.frame_id, "world");
            EXPECT_EQ(got->position_m, expected.position_m);
            expect_quat_eq(got->orientation, expected.orientation);
        } else if (m.topic() == "/gt/odom") {
            const OdometryMsg expected = odom_at(t + 5, k);
            const auto got = m.as_odometry();
            EXPECT_TRUE(got.has_value());
            if (!got) return false;
            EXPECT_EQ(got->child_frame_id, "base_link");
            EXPECT_EQ(got->position_m, expected.position_m);
            expect_quat_eq(got->orientation, expected.orientation);
            EXPECT_EQ(got->pose_covariance, expected.pose_covariance);
            EXPECT_EQ(got->linear_velocity_mps, expected.linear_velocity_mps);
            EXPECT_EQ(got->angular_velocity_radps, expected.angular_velocity_radps);
            EXPECT_EQ(got->twist_covariance, expected.twist_covariance);
        } else if (m.topic() == "/chatter") {
            EXPECT_EQ(m.as_string().value_or("?"), "hello " + std::to_string(k));
            EXPECT_EQ(m.time_ns(), t + 6);
        } else {
            ADD_FAILURE() << "unexpected topic " << m.topic();
        }
        return true;
    });
    EXPECT_TRUE(st.ok()) << st.error();
    EXPECT_EQ(index, 7 * kN);
}

INSTANTIATE_TEST_SUITE_P(Compressions, BagRoundTrip,
                         ::testing::Values(BagCompression::kNone, BagCompression::kBz2,
                                           BagCompression::kLz4));

TEST(BagWriter, ExplicitRecordTimeOrdersTheBag) {
    const std::string path = temp_path("record_time.bag");
    {
        auto w = BagWriter::open(path);
        ASSERT_TRUE(w.ok());
        // Header stamps go 3, 1, 2 s; record times 1, 2, 3 s.
        ASSERT_TRUE(w->write("/imu", imu_at(3000000000, 0), 1000000000).ok());
        ASSERT_TRUE(w->write("/imu", imu_at(1000000000, 1), 2000000000).ok());
        ASSERT_TRUE(w->write("/imu", imu_at(2000000000, 2), 3000000000).ok());
    }
    auto reader = BagReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.error();
    std::vector<std::int64_t> stamps;
    ASSERT_TRUE(reader
                    ->visit({"/imu"},
                            [&](const BagMessage& m) {
                                stamps.push_back(m.as_imu()->header.stamp_ns);
                                return true;
                            })
                    .ok());
    EXPECT_EQ(stamps, (std::vector<std::int64_t>{3000000000, 1000000000, 2000000000}));
}

TEST(BagWriter, RefusesTimeZeroAndWritesAfterClose) {
    const std::string path = temp_path("refusals.bag");
    auto w = BagWriter::open(path);
    ASSERT_TRUE(w.ok());
    const Status zero = w->write("/imu", imu_at(0, 0));
    EXPECT_FALSE(zero.ok());
    EXPECT_NE(zero.error().find("/imu @ t=0.000000000"), std::string::npos) << zero.error();
    ASSERT_TRUE(w->write("/imu", imu_at(kT0, 0)).ok());
    ASSERT_TRUE(w->close().ok());
    const Status late = w->write("/imu", imu_at(kT0 + 1, 1));
    EXPECT_FALSE(late.ok());
    EXPECT_NE(late.error().find("after close"), std::string::npos);
    auto reader = BagReader::open(path);
    ASSERT_TRUE(reader.ok());
    EXPECT_EQ(reader->message_count(), 1U);
}

TEST(BagWriter, UnwritablePathIsAnError) {
    auto w = BagWriter::open("/nonexistent-dir/x.bag");
    ASSERT_FALSE(w.ok());
    EXPECT_NE(w.error().find("/nonexistent-dir/x.bag"), std::string::npos) << w.error();
}

// --- bad files ------------------------------------------------------------------------------

std::vector<char> slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::string& path, const std::vector<char>& bytes, std::size_t n) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(n));
}

std::string write_sample_bag(const std::string& name, BagCompression c) {
    const std::string path = temp_path(name);
    auto w = BagWriter::open(path, c);
    EXPECT_TRUE(w.ok());
    for (int k = 0; k < 40; ++k) {
        const std::int64_t t = kT0 + k * 10000000LL;
        EXPECT_TRUE(w->write("/imu", imu_at(t, k)).ok());
        EXPECT_TRUE(
            w->write("/points", encode_velodyne(small_scan(k), header_at(t + 1, "v", k))).ok());
    }
    EXPECT_TRUE(w->close().ok());
    return path;
}

// open(path) refuses the file, with an error holding every fragment.
void expect_open_refused(const std::string& path, std::initializer_list<std::string> fragments) {
    auto reader = BagReader::open(path);
    ASSERT_FALSE(reader.ok());
    for (const std::string& f : fragments) {
        EXPECT_NE(reader.error().find(f), std::string::npos) << reader.error();
    }
}

TEST(BagBadFiles, MissingFileNamesThePath) {
    expect_open_refused("/tmp/definitely-not-here.bag",
                        {"/tmp/definitely-not-here.bag", "missing"});
}

TEST(BagBadFiles, NotABag) {
    const std::string path = temp_path("not_a_bag.bag");
    spit(path, std::vector<char>(1000, 'x'), 1000);
    expect_open_refused(path, {"not a readable ROS1 bag"});
}

// A bag cut in half has lost its index (written at close): open() fails with a clear message.
TEST(BagBadFiles, TruncatedBagFailsToOpenClearly) {
    for (const BagCompression c :
         {BagCompression::kNone, BagCompression::kBz2, BagCompression::kLz4}) {
        const std::string full = write_sample_bag("full.bag", c);
        const std::vector<char> bytes = slurp(full);
        ASSERT_GT(bytes.size(), 1000U);
        const std::string cut = temp_path("half.bag");
        spit(cut, bytes, bytes.size() / 2);
        expect_open_refused(cut, {cut, "truncated"});
    }
}

// Cutting anywhere, or overwriting bytes anywhere, never crashes: open() fails or the pass
// ends with an error; every message delivered before that is intact.
TEST(BagBadFiles, CutsAndCorruptionNeverCrash) {
    for (const BagCompression c :
         {BagCompression::kNone, BagCompression::kBz2, BagCompression::kLz4}) {
        const std::string full = write_sample_bag("full_fuzz.bag", c);
        const std::vector<char> bytes = slurp(full);
        const std::string bad = temp_path("bad.bag");
        int opened = 0;
        int read_failures = 0;
        for (int step = 1; step < 40; ++step) {
            const std::size_t at = bytes.size() * step / 40;
            for (const bool cut : {true, false}) {
                std::vector<char> copy = bytes;
                if (!cut) {
                    for (std::size_t i = at; i < std::min(copy.size(), at + 64); ++i) {
                        copy[i] = static_cast<char>(0xA5 ^ (i * 31));
                    }
                }
                spit(bad, copy, cut ? at : copy.size());
                auto reader = BagReader::open(bad);
                if (!reader) continue;
                ++opened;
                BagCursor cursor = reader->read();
                BagMessage m;
                while (cursor.next(&m)) {
                    // Typed access to a damaged message refuses instead of throwing.
                    if (m.topic() == "/imu") (void)m.as_imu();
                    if (m.topic() == "/points") (void)m.as_pointcloud2();
                }
                if (cursor.failed()) {
                    ++read_failures;
                    EXPECT_NE(cursor.error().find("reading stopped"), std::string::npos);
                }
            }
        }
        // Corrupting message bytes in the middle leaves the index intact: some of those opened.
        EXPECT_GT(opened, 0) << static_cast<int>(c);
        (void)read_failures;
    }
}

// Overwriting a compressed chunk breaks its decompression. The structure check refuses the file
// at open(), naming the offset; without it, librosbag's own decompressor throws and the pass
// stops with an error that says how many messages came before.
TEST(BagBadFiles, CorruptCompressedChunkIsReportedNotThrown) {
    for (const BagCompression c : {BagCompression::kBz2, BagCompression::kLz4}) {
        const std::string full = write_sample_bag("chunk.bag", c);
        std::vector<char> bytes = slurp(full);
        // The first chunk starts after the 4096-byte file header record; hit its data.
        for (std::size_t i = 4200; i < 4400 && i < bytes.size(); ++i) bytes[i] = 0;
        const std::string bad = temp_path("bad_chunk.bag");
        spit(bad, bytes, bytes.size());

        expect_open_refused(bad, {bad, "does not decompress"});

        auto unchecked = BagReader::open(bad, /*verify_structure=*/false);
        ASSERT_TRUE(unchecked.ok()) << unchecked.error();
        BagCursor cursor = unchecked->read();
        BagMessage m;
        int n = 0;
        while (cursor.next(&m)) ++n;
        EXPECT_TRUE(cursor.failed()) << static_cast<int>(c) << " read " << n;
        EXPECT_NE(cursor.error().find("reading stopped after " + std::to_string(n) + " messages"),
                  std::string::npos)
            << cursor.error();
        EXPECT_LT(n, 80);
    }
}

// Overwritten index entries would send librosbag into the middle of a record (it crashed there
// before the structure check); now open() refuses the file.
TEST(BagBadFiles, CorruptIndexIsRefusedAtOpen) {
    const std::string full = write_sample_bag("index.bag", BagCompression::kNone);
    std::vector<char> bytes = slurp(full);
    const std::size_t at = bytes.size() * 37 / 40;  // inside the index records at the end
    for (std::size_t i = at; i < at + 64; ++i) bytes[i] = static_cast<char>(0xA5 ^ (i * 31));
    const std::string bad = temp_path("bad_index.bag");
    spit(bad, bytes, bytes.size());
    expect_open_refused(bad, {"corrupt or truncated"});
}

// A header field inside a record header or inside a connection record's data that claims more
// bytes than its header holds made cpp_common's ros::Header::parse read past its buffer (found
// by tests/fuzz/bag_fuzz); the structure check now refuses such a file before librosbag sees it.
TEST(BagBadFiles, LyingHeaderFieldLengthsAreRefusedAtOpen) {
    const std::string full = write_sample_bag("fields.bag", BagCompression::kNone);
    const std::vector<char> bytes = slurp(full);
    // In a connection record's data (every copy: in the chunk and in the index section).
    std::vector<char> conn = bytes;
    const std::string type_field = "type=sensor_msgs/Imu";
    std::size_t hits = 0;
    for (std::size_t at = 0;
         (at = std::string(conn.begin(), conn.end()).find(type_field, at)) != std::string::npos;
         at += type_field.size()) {
        ASSERT_GE(at, 4U);
        const std::uint32_t huge = 0x7FFFFFF0U;
        std::memcpy(&conn[at - 4], &huge, 4);
        ++hits;
    }
    ASSERT_GE(hits, 1U);
    const std::string bad_conn = temp_path("bad_connection.bag");
    spit(bad_conn, conn, conn.size());
    expect_open_refused(bad_conn, {"connection record"});
    // In a record header: the file header's first field.
    std::vector<char> head = bytes;
    const std::size_t first_field = 13 + 4;  // after the magic line and the header length
    const std::uint32_t huge = 0x00FFFFFFU;
    std::memcpy(&head[first_field], &huge, 4);
    const std::string bad_head = temp_path("bad_header.bag");
    spit(bad_head, head, head.size());
    expect_open_refused(bad_head, {"unparsable record header"});
    // The same with a version line librosbag also reads as 2.0: still checked.
    std::vector<char> bent(head.begin(), head.begin() + 12);
    const std::string junk = "junk";
    bent.insert(bent.end(), junk.begin(), junk.end());
    bent.insert(bent.end(), head.begin() + 12, head.end());
    const std::string bad_bent = temp_path("bad_bent_version.bag");
    spit(bad_bent, bent, bent.size());
    expect_open_refused(bad_bent, {"unparsable record header"});
    // Another format version is refused by name.
    std::vector<char> old_version = bytes;
    old_version[9] = '1';
    old_version[11] = '2';
    const std::string bad_version = temp_path("bad_version.bag");
    spit(bad_version, old_version, old_version.size());
    expect_open_refused(bad_version, {"version 1.2 is not supported"});
}

// --- python3-rosbag cross-check ---------------------------------------------------------------

// A minimal JSON reader for the script's output (objects, arrays, numbers, strings, literals).
struct Json {
    std::variant<std::nullptr_t, bool, double, std::string, std::vector<Json>,
                 std::map<std::string, Json>>
        v;
    const Json& operator[](const std::string& k) const {
        static const Json null{};
        const auto* obj = std::get_if<std::map<std::string, Json>>(&v);
        if (!obj) return null;
        const auto it = obj->find(k);
        return it == obj->end() ? null : it->second;
    }
    const Json& operator[](std::size_t i) const {
        static const Json null{};
        const auto* arr = std::get_if<std::vector<Json>>(&v);
        return arr && i < arr->size() ? (*arr)[i] : null;
    }
    double num() const {
        const auto* d = std::get_if<double>(&v);
        return d ? *d : std::nan("");
    }
    std::string str() const {
        const auto* s = std::get_if<std::string>(&v);
        return s ? *s : std::string("<not a string>");
    }
    bool is_object() const { return std::holds_alternative<std::map<std::string, Json>>(v); }
};

class JsonParser {
  public:
    explicit JsonParser(const std::string& text) : s_(text) {}
    bool parse(Json* out) {
        const bool ok = value(out);
        skip();
        return ok && i_ == s_.size();
    }

  private:
    void skip() {
        while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    bool value(Json* out) {
        skip();
        if (i_ >= s_.size()) return false;
        const char c = s_[i_];
        if (c == '{') {
            std::map<std::string, Json> obj;
            ++i_;
            skip();
            if (s_[i_] == '}') {
                ++i_;
                out->v = obj;
                return true;
            }
            while (true) {
                Json key;
                skip();
                if (!string(&key)) return false;
                skip();
                if (s_[i_++] != ':') return false;
                Json val;
                if (!value(&val)) return false;
                obj[key.str()] = val;
                skip();
                if (s_[i_] == ',') {
                    ++i_;
                    continue;
                }
                if (s_[i_++] != '}') return false;
                out->v = obj;
                return true;
            }
        }
        if (c == '[') {
            std::vector<Json> arr;
            ++i_;
            skip();
            if (s_[i_] == ']') {
                ++i_;
                out->v = arr;
                return true;
            }
            while (true) {
                Json val;
                if (!value(&val)) return false;
                arr.push_back(val);
                skip();
                if (s_[i_] == ',') {
                    ++i_;
                    continue;
                }
                if (s_[i_++] != ']') return false;
                out->v = arr;
                return true;
            }
        }
        if (c == '"') return string(out);
        for (const auto& [word, val] : {std::pair<const char*, Json>{"true", Json{true}},
                                        {"false", Json{false}},
                                        {"null", Json{}}}) {
            if (s_.compare(i_, std::strlen(word), word) == 0) {
                i_ += std::strlen(word);
                *out = val;
                return true;
            }
        }
        std::size_t used = 0;
        const double d = std::stod(s_.substr(i_, 64), &used);
        i_ += used;
        out->v = d;
        return used > 0;
    }
    bool string(Json* out) {
        if (s_[i_] != '"') return false;
        ++i_;
        std::string r;
        while (i_ < s_.size() && s_[i_] != '"') {
            if (s_[i_] == '\\') {
                ++i_;
                const char e = s_[i_];
                r += e == 'n' ? '\n' : e == 't' ? '\t' : e;  // enough for this output
            } else {
                r += s_[i_];
            }
            ++i_;
        }
        ++i_;
        out->v = r;
        return true;
    }
    const std::string& s_;
    std::size_t i_ = 0;
};

std::string run_crosscheck(const std::string& bag) {
    const std::string cmd = std::string(PLUMB_PYTHON) + " " + PLUMB_SOURCE_DIR +
                            "/tests/io/rosbag_crosscheck.py " + bag + " 2>&1";
    std::string out;
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return out;
    char buf[4096];
    while (std::fgets(buf, sizeof(buf), pipe)) out += buf;
    pclose(pipe);
    return out;
}

bool python_rosbag_available() {
    const std::string cmd = std::string(PLUMB_PYTHON) + " -c 'import rosbag' 2>/dev/null";
    return std::system(cmd.c_str()) == 0;
}

TEST(BagCrossCheck, PythonRosbagReadsWhatBagWriterWrites) {
    if (!python_rosbag_available()) GTEST_SKIP() << PLUMB_PYTHON << " has no rosbag module";
    const std::string path = temp_path("crosscheck.bag");
    constexpr int kScans = 4;
    constexpr int kImu = 40;
    std::vector<PointCloud2Msg> clouds;
    std::vector<LivoxCustomMsg> livox;
    std::vector<ImuMsg> imus;
    std::vector<PoseStampedMsg> poses;
    {
        auto w = BagWriter::open(path, BagCompression::kLz4);
        ASSERT_TRUE(w.ok()) << w.error();
        for (int k = 0; k < kScans; ++k) {
            const std::int64_t t = kT0 + k * 100000000LL;
            clouds.push_back(encode_velodyne(small_scan(k), header_at(t, "velodyne", k)));
            livox.push_back(encode_livox(small_scan(k + 10), header_at(t + 50, "livox", k)));
            poses.push_back(pose_at(t + 20, k));
            ASSERT_TRUE(w->write("/velodyne_points", clouds.back()).ok());
            ASSERT_TRUE(w->write("/livox/lidar", livox.back()).ok());
            ASSERT_TRUE(w->write("/ground_truth", poses.back()).ok());
        }
        for (int k = 0; k < kImu; ++k) {
            imus.push_back(imu_at(kT0 + k * 10000000LL + 7, k));
            ASSERT_TRUE(w->write("/imu/data", imus.back()).ok());
        }
    }
    const std::string text = run_crosscheck(path);
    Json root;
    ASSERT_TRUE(JsonParser(text).parse(&root)) << text;
    const Json& topics = root["topics"];
    ASSERT_TRUE(topics.is_object()) << text;

    const Json& cloud = topics["/velodyne_points"];
    EXPECT_EQ(cloud["type"].str(), "sensor_msgs/PointCloud2");
    EXPECT_EQ(cloud["count"].num(), kScans);
    EXPECT_EQ(cloud["read"].num(), kScans);
    EXPECT_EQ(cloud["md5sum"].str(), cloud["md5sum_from_definition"].str());
    for (const auto& [which, msg] :
         {std::pair<const char*, const PointCloud2Msg*>{"first", &clouds.front()},
          {"last", &clouds.back()}}) {
        const Json& rec = cloud[which];
        EXPECT_EQ(rec["time_ns"].num(), static_cast<double>(msg->header.stamp_ns));
        EXPECT_EQ(rec["msg"]["header"]["frame_id"].str(), "velodyne");
        EXPECT_EQ(rec["msg"]["header"]["stamp"].num(), static_cast<double>(msg->header.stamp_ns));
        EXPECT_EQ(rec["msg"]["width"].num(), msg->width);
        EXPECT_EQ(rec["msg"]["point_step"].num(), 22);
        EXPECT_EQ(rec["msg"]["data"]["len"].num(), static_cast<double>(msg->data.size()));
        float x, y, z, intensity, time;
        std::uint16_t ring;
        std::memcpy(&x, msg->data.data() + 0, 4);
        std::memcpy(&y, msg->data.data() + 4, 4);
        std::memcpy(&z, msg->data.data() + 8, 4);
        std::memcpy(&intensity, msg->data.data() + 12, 4);
        std::memcpy(&ring, msg->data.data() + 16, 2);
        std::memcpy(&time, msg->data.data() + 18, 4);
        const Json& p = rec["msg"]["first_point"];
        EXPECT_EQ(p["x"].num(), x);
        EXPECT_EQ(p["y"].num(), y);
        EXPECT_EQ(p["z"].num(), z);
        EXPECT_EQ(p["intensity"].num(), intensity);
        EXPECT_EQ(p["ring"].num(), ring);
        EXPECT_EQ(p["time"].num(), time);
    }

    const Json& lv = topics["/livox/lidar"];
    EXPECT_EQ(lv["type"].str(), kLivoxCustomType);
    EXPECT_EQ(lv["count"].num(), kScans);
    EXPECT_EQ(lv["md5sum"].str(), kLivoxCustomMd5);
    // genpy rebuilt the class from our stored definition and arrived at the same MD5.
    EXPECT_EQ(lv["md5sum_from_definition"].str(), kLivoxCustomMd5);
    for (const auto& [which, msg] :
         {std::pair<const char*, const LivoxCustomMsg*>{"first", &livox.front()},
          {"last", &livox.back()}}) {
        const Json& m = lv[which]["msg"];
        EXPECT_EQ(m["timebase"].num(), static_cast<double>(msg->timebase_ns));
        EXPECT_EQ(m["point_num"].num(), msg->point_num);
        EXPECT_EQ(m["points"]["len"].num(), static_cast<double>(msg->points.size()));
        const Json& p1 = m["points"]["head"][1];
        EXPECT_EQ(p1["offset_time"].num(), msg->points[1].offset_time_ns);
        EXPECT_EQ(p1["x"].num(), msg->points[1].x_m);
        EXPECT_EQ(p1["y"].num(), msg->points[1].y_m);
        EXPECT_EQ(p1["z"].num(), msg->points[1].z_m);
        EXPECT_EQ(p1["reflectivity"].num(), msg->points[1].reflectivity);
        EXPECT_EQ(p1["tag"].num(), msg->points[1].tag);
        EXPECT_EQ(p1["line"].num(), msg->points[1].line);
    }

    const Json& imu = topics["/imu/data"];
    EXPECT_EQ(imu["type"].str(), "sensor_msgs/Imu");
    EXPECT_EQ(imu["count"].num(), kImu);
    EXPECT_EQ(imu["read"].num(), kImu);
    for (const auto& [which, msg] :
         {std::pair<const char*, const ImuMsg*>{"first", &imus.front()}, {"last", &imus.back()}}) {
        const Json& m = imu[which]["msg"];
        EXPECT_EQ(imu[which]["time_ns"].num(), static_cast<double>(msg->header.stamp_ns));
        EXPECT_EQ(m["angular_velocity"]["x"].num(), msg->angular_velocity_radps.x());
        EXPECT_EQ(m["angular_velocity"]["y"].num(), msg->angular_velocity_radps.y());
        EXPECT_EQ(m["angular_velocity"]["z"].num(), msg->angular_velocity_radps.z());
        EXPECT_EQ(m["linear_acceleration"]["y"].num(), msg->linear_acceleration_mps2.y());
        EXPECT_EQ(m["linear_acceleration"]["z"].num(), msg->linear_acceleration_mps2.z());
        EXPECT_EQ(m["orientation"]["z"].num(), msg->orientation.z());
        EXPECT_EQ(m["orientation"]["w"].num(), msg->orientation.w());
        EXPECT_EQ(m["orientation_covariance"][0].num(), -1.0);
        EXPECT_EQ(m["angular_velocity_covariance"][4].num(), msg->angular_velocity_covariance[4]);
    }

    const Json& gt = topics["/ground_truth"];
    EXPECT_EQ(gt["type"].str(), "geometry_msgs/PoseStamped");
    EXPECT_EQ(gt["count"].num(), kScans);
    const Json& last_pose = gt["last"]["msg"]["pose"];
    EXPECT_EQ(last_pose["position"]["x"].num(), poses.back().position_m.x());
    EXPECT_EQ(last_pose["position"]["z"].num(), poses.back().position_m.z());
    EXPECT_EQ(last_pose["orientation"]["x"].num(), poses.back().orientation.x());
    EXPECT_EQ(last_pose["orientation"]["w"].num(), poses.back().orientation.w());
    EXPECT_EQ(gt["first"]["msg"]["header"]["frame_id"].str(), "world");
}

// The script reads the rosbag.js fixture the same way our reader does.
TEST(BagCrossCheck, PythonRosbagAgreesOnTheFixture) {
    SKIP_WITHOUT_FIXTURES();
    if (!python_rosbag_available()) GTEST_SKIP() << PLUMB_PYTHON << " has no rosbag module";
    const std::string text = run_crosscheck(kBags + "/example-bz2.bag");
    Json root;
    ASSERT_TRUE(JsonParser(text).parse(&root)) << text.substr(0, 2000);
    auto reader = BagReader::open(kBags + "/example-bz2.bag");
    ASSERT_TRUE(reader.ok());
    for (const auto& t : reader->topics()) {
        const Json& py = root["topics"][t.topic];
        EXPECT_EQ(py["type"].str(), t.datatype) << t.topic;
        EXPECT_EQ(py["md5sum"].str(), t.md5sum) << t.topic;
        EXPECT_EQ(py["count"].num(), static_cast<double>(t.count)) << t.topic;
    }
    BagCursor cursor = reader->read({"/turtle2/pose"});
    BagMessage m, last;
    ASSERT_TRUE(cursor.next(&m));
    float first[5];
    std::memcpy(first, m.raw().data(), sizeof(first));
    do last = m;
    while (cursor.next(&m));
    float final_values[5];
    std::memcpy(final_values, last.raw().data(), sizeof(final_values));
    const Json& py = root["topics"]["/turtle2/pose"];
    EXPECT_EQ(py["first"]["msg"]["x"].num(), first[0]);
    EXPECT_EQ(py["first"]["msg"]["theta"].num(), first[2]);
    EXPECT_EQ(py["last"]["msg"]["x"].num(), final_values[0]);
    EXPECT_EQ(py["last"]["msg"]["y"].num(), final_values[1]);
    EXPECT_EQ(py["last"]["msg"]["linear_velocity"].num(), final_values[3]);
    EXPECT_EQ(py["last"]["time_ns"].num(), static_cast<double>(last.time_ns()));
}

// A serialized PointCloud2 whose field count or data length claims more than the message holds
// is refused before anything is allocated for it (roscpp would resize first: 2^32 fields of
// strings, or 4 GB of data). Found by tests/fuzz/pointcloud2_fuzz.
TEST(BagMessageTest, LyingPointCloud2LengthsAreRefusedUpFront) {
    const auto u32 = [](std::vector<std::uint8_t>* b, std::uint32_t v) {
        for (int i = 0; i < 4; ++i) b->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    // seq, stamp, frame_id "", height 1, width 1, then the field count.
    std::vector<std::uint8_t> head;
    for (std::uint32_t v : {0U, 5U, 0U, 0U, 1U, 1U}) u32(&head, v);
    std::vector<std::uint8_t> fields_lie = head;
    u32(&fields_lie, 0xFFFFFFF0U);
    fields_lie.resize(fields_lie.size() + 64, 0);
    const std::string md5 = ros1_md5sum(kPointCloud2Type);
    ASSERT_FALSE(md5.empty());
    PointCloud2Msg cloud;
    EXPECT_FALSE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, fields_lie).to_pointcloud2(&cloud));
    // No fields, is_bigendian, point_step, row_step, then a data length of 4 GB with 3 bytes.
    std::vector<std::uint8_t> data_lie = head;
    u32(&data_lie, 0);
    data_lie.push_back(0);
    u32(&data_lie, 1);
    u32(&data_lie, 1);
    u32(&data_lie, 0xFFFFFFFFU);
    data_lie.insert(data_lie.end(), {1, 2, 3});
    EXPECT_FALSE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, data_lie).to_pointcloud2(&cloud));
    // The same message with its true length of 3 decodes.
    std::vector<std::uint8_t> honest(data_lie.begin(), data_lie.end() - 7);
    u32(&honest, 3);
    honest.insert(honest.end(), {1, 2, 3, 1});
    ASSERT_TRUE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, honest).to_pointcloud2(&cloud));
    EXPECT_EQ(cloud.data, (std::vector<std::uint8_t>{1, 2, 3}));
    EXPECT_TRUE(cloud.is_dense);
    // A byte after is_dense is refused as roscpp refuses it (every byte must be used), and the
    // cloud read before stays as it was.
    std::vector<std::uint8_t> trailing = honest;
    trailing.push_back(0);
    EXPECT_FALSE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, trailing).to_pointcloud2(&cloud));
    EXPECT_EQ(cloud.data, (std::vector<std::uint8_t>{1, 2, 3}));
    // Reading into a cloud that held more points leaves exactly the new message's.
    std::vector<std::uint8_t> bigger(data_lie.begin(), data_lie.end() - 7);
    u32(&bigger, 5);
    bigger.insert(bigger.end(), {9, 8, 7, 6, 5, 0});
    ASSERT_TRUE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, bigger).to_pointcloud2(&cloud));
    EXPECT_EQ(cloud.data, (std::vector<std::uint8_t>{9, 8, 7, 6, 5}));
    EXPECT_FALSE(cloud.is_dense);
    ASSERT_TRUE(
        BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, honest).to_pointcloud2(&cloud));
    EXPECT_EQ(cloud.data, (std::vector<std::uint8_t>{1, 2, 3}));
    EXPECT_EQ(cloud.header.stamp_ns, 5000000000LL);
    EXPECT_EQ(cloud.width, 1U);
    EXPECT_EQ(cloud.point_step, 1U);
    // Nothing at all is not a message.
    EXPECT_FALSE(BagMessage::from_raw("/p", kPointCloud2Type, md5, 1, {}).to_pointcloud2(&cloud));
}

}  // namespace
}  // namespace plumb::io
