// rosbag2 storage without ROS: the two recordings in ../shared/testdata/ros2 (written by other
// tools: an MCAP from a Nav2 simulation, a sqlite3 folder), files written by Rosbag2Writer read
// back, and damaged files (cut, wrong CRC, unknown compression, missing split file, empty
// metadata, short CDR), each a clear error or a counted skip with what came before delivered.
#include "plumb/io/rosbag2.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../../io/src/bag/rosbag2.hpp"  // bag_detail::crc32_update
#include "common/netns.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/dds.hpp"

namespace plumb::io {
namespace {

const std::string kRos2 = std::string(PLUMB_SHARED_TESTDATA) + "/ros2";
const std::string kMcap = kRos2 + "/nav2_turtlebot.mcap";
const std::string kTfDir = kRos2 + "/tf_example";

bool exists(const std::string& p) {
    struct stat st {};
    return ::stat(p.c_str(), &st) == 0;
}

class Rosbag2Test : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!rosbag2_cdr_available()) GTEST_SKIP() << "built without Cyclone DDS: no CDR codec";
        char tmpl[] = "/tmp/plumb_rosbag2_XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override {
        if (!dir_.empty()) std::system(("rm -rf '" + dir_ + "'").c_str());
    }
    std::string dir_;
};

std::uint64_t count_of(const BagReader& r, const std::string& topic) {
    const auto t = r.topic(topic);
    return t ? t->count : 0;
}

TEST_F(Rosbag2Test, Nav2McapFixtureHasTheReadmeCountsAndOdometry) {
    if (!exists(kMcap)) GTEST_SKIP() << kMcap << " not found (../shared/testdata is absent)";
    auto storage = detect_bag_storage(kMcap);
    ASSERT_TRUE(storage.ok()) << storage.error();
    EXPECT_EQ(*storage, BagStorage::kMcap);
    auto r = BagReader::open(kMcap);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->storage(), BagStorage::kMcap);
    EXPECT_EQ(r->message_count(), 8197U);
    EXPECT_EQ(count_of(*r, "/odom"), 2639U);
    EXPECT_EQ(count_of(*r, "/tf"), 5422U);
    EXPECT_EQ(count_of(*r, "/tf_static"), 1U);
    EXPECT_EQ(count_of(*r, "/amcl_pose"), 135U);
    EXPECT_EQ(r->start_ns(), 1778234353382747000LL);
    EXPECT_EQ(r->end_ns(), 1778234450738043000LL);
    const auto odom = r->topic("/odom");
    ASSERT_TRUE(odom);
    EXPECT_EQ(odom->type, "nav_msgs/msg/Odometry");
    EXPECT_EQ(odom->datatype, kOdometryType);
    EXPECT_EQ(odom->serialization_format, "cdr");

    // A full pass: every message once, log times inside the range, /odom decoded.
    BagCursor c = r->read({});
    BagMessage m;
    std::uint64_t n = 0;
    std::uint64_t odoms = 0;
    OdometryMsg first;
    OdometryMsg last;
    while (c.next(&m)) {
        ++n;
        EXPECT_GE(m.time_ns(), r->start_ns());
        EXPECT_LE(m.time_ns(), r->end_ns());
        if (m.topic() != "/odom") continue;
        const auto o = m.as_odometry();
        ASSERT_TRUE(o) << "odom " << odoms << " does not decode";
        if (odoms == 0) first = *o;
        last = *o;
        ++odoms;
    }
    EXPECT_FALSE(c.failed()) << c.error();
    EXPECT_EQ(n, 8197U);
    EXPECT_EQ(odoms, 2639U);
    EXPECT_EQ(first.header.stamp_ns, 928800000000LL);
    EXPECT_EQ(first.header.frame_id, "odom");
    EXPECT_EQ(first.child_frame_id, "base_link");
    EXPECT_DOUBLE_EQ(first.position_m.x(), -2.8019166340612314);
    EXPECT_DOUBLE_EQ(first.position_m.y(), 1.0977901491292252);
    EXPECT_DOUBLE_EQ(first.position_m.z(), 0.0);
    EXPECT_DOUBLE_EQ(first.orientation.z(), 0.08457359616958599);
    EXPECT_DOUBLE_EQ(first.orientation.w(), -0.9964172353140746);
    EXPECT_EQ(last.header.stamp_ns, 1025496000000LL);
    EXPECT_DOUBLE_EQ(last.position_m.x(), 0.21005680059713844);
    EXPECT_DOUBLE_EQ(last.position_m.y(), 1.7384547450994159);
    EXPECT_DOUBLE_EQ(last.orientation.z(), 0.3112033518579038);
    EXPECT_DOUBLE_EQ(last.orientation.w(), -0.9503433452139315);
}

TEST_F(Rosbag2Test, TfExampleSqliteFolderHasTheReadmeCountsAndStamps) {
    if (!exists(kTfDir)) GTEST_SKIP() << kTfDir << " not found (../shared/testdata is absent)";
    auto r = BagReader::open(kTfDir);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->storage(), BagStorage::kSqlite3);
    EXPECT_EQ(r->message_count(), 518U);
    EXPECT_EQ(count_of(*r, "/tf"), 517U);
    EXPECT_EQ(count_of(*r, "/tf_static"), 1U);
    EXPECT_EQ(r->start_ns(), 1714741164111822142LL);
    EXPECT_EQ(r->end_ns(), 1714741215796545476LL);
    EXPECT_EQ(r->topic("/tf")->type, "tf2_msgs/msg/TFMessage");
    std::int64_t first_tf = 0;
    std::int64_t last_tf = 0;
    std::int64_t prev = 0;
    std::uint64_t n = 0;
    const Status st = r->visit({"/tf"}, [&](const BagMessage& m) {
        EXPECT_GE(m.time_ns(), prev);
        prev = m.time_ns();
        if (n++ == 0) first_tf = m.time_ns();
        last_tf = m.time_ns();
        EXPECT_EQ(m.encoding(), "cdr");
        EXPECT_FALSE(m.as_odometry()) << "a TFMessage must not decode as Odometry";
        return true;
    });
    EXPECT_TRUE(st.ok()) << st.error();
    EXPECT_EQ(n, 517U);
    EXPECT_EQ(first_tf, 1714741164196592603LL);
    EXPECT_EQ(last_tf, 1714741215796545476LL);
    // The .db3 alone opens too (topics and counts from its own tables).
    auto db = BagReader::open(kTfDir + "/tf_example.db3");
    ASSERT_TRUE(db.ok()) << db.error();
    EXPECT_EQ(db->message_count(), 518U);
}

ImuMsg imu_at(std::int64_t stamp_ns, double ax) {
    ImuMsg m;
    m.header = Header{0, stamp_ns, "imu_link"};
    m.linear_acceleration_mps2 = Eigen::Vector3d(ax, 0.25, 9.81);
    m.angular_velocity_radps = Eigen::Vector3d(0.01, -0.02, 0.03);
    return m;
}

// n IMU messages at 100 Hz from 1 s, acc x = i.
void write_imu(const std::string& path, BagStorage s, int n,
               std::size_t chunk_bytes = Rosbag2Writer::kMcapChunkBytes) {
    auto w = Rosbag2Writer::open(path, s, chunk_bytes);
    ASSERT_TRUE(w.ok()) << w.error();
    for (int i = 0; i < n; ++i) {
        ASSERT_TRUE(w->write("/imu", imu_at(1'000'000'000LL + i * 10'000'000LL, i)).ok());
    }
    ASSERT_TRUE(w->close().ok());
}

std::vector<std::uint8_t> slurp(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const std::string& p, const std::vector<std::uint8_t>& b) {
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Reads every /imu message; returns how many decoded and whether the pass failed.
struct PassResult {
    std::uint64_t decoded = 0;
    bool failed = false;
    std::string error;
};
PassResult read_imu(const BagReader& r) {
    PassResult out;
    BagCursor c = r.read({"/imu"});
    BagMessage m;
    while (c.next(&m)) {
        const auto imu = m.as_imu();
        if (imu) {
            EXPECT_EQ(imu->linear_acceleration_mps2.x(), static_cast<double>(out.decoded));
            ++out.decoded;
        }
    }
    out.failed = c.failed();
    out.error = c.error();
    return out;
}

TEST_F(Rosbag2Test, WrittenMcapAndSqliteReadBackExactly) {
    for (const BagStorage s : {BagStorage::kMcap, BagStorage::kSqlite3}) {
        const std::string p = dir_ + (s == BagStorage::kMcap ? "/a.mcap" : "/a");
        write_imu(p, s, 50);
        auto r = BagReader::open(p);
        ASSERT_TRUE(r.ok()) << r.error();
        EXPECT_EQ(r->storage(), s);
        EXPECT_EQ(count_of(*r, "/imu"), 50U);
        EXPECT_EQ(r->topic("/imu")->type, "sensor_msgs/msg/Imu");
        EXPECT_EQ(r->start_ns(), 1'000'000'000LL);
        EXPECT_EQ(r->end_ns(), 1'490'000'000LL);
        const PassResult pr = read_imu(*r);
        EXPECT_EQ(pr.decoded, 50U) << to_string(s);
        EXPECT_FALSE(pr.failed) << pr.error;
    }
    // Same messages, same bytes.
    write_imu(dir_ + "/b.mcap", BagStorage::kMcap, 50);
    EXPECT_EQ(slurp(dir_ + "/a.mcap"), slurp(dir_ + "/b.mcap"));
}

// Ground truth as plumb's ROS1 bags carry it: geometry_msgs/PoseStamped, written and read back
// through the codec in both storages; Odometry on another topic still reads as Odometry (and
// not as a pose), so recordings of either type serve as ground truth.
TEST_F(Rosbag2Test, PoseStampedAndOdometryReadBackInBothStorages) {
    for (const BagStorage s : {BagStorage::kMcap, BagStorage::kSqlite3}) {
        const std::string p = dir_ + (s == BagStorage::kMcap ? "/gt.mcap" : "/gt");
        {
            auto w = Rosbag2Writer::open(p, s);
            ASSERT_TRUE(w.ok()) << w.error();
            for (int i = 0; i < 5; ++i) {
                PoseStampedMsg m;
                m.header = Header{0, 2'000'000'000LL + i * 100'000'000LL, "world"};
                m.position_m = Eigen::Vector3d(1.5 + i, -2.25, 0.125 * i);
                m.orientation = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
                ASSERT_TRUE(w->write("/ground_truth", m).ok());
            }
            OdometryMsg o;
            o.header = Header{0, 2'050'000'000LL, "odom"};
            o.child_frame_id = "imu_link";
            o.position_m = Eigen::Vector3d(7, 8, 9);
            ASSERT_TRUE(w->write("/odom", o).ok());
            ASSERT_TRUE(w->close().ok());
        }
        auto r = BagReader::open(p);
        ASSERT_TRUE(r.ok()) << r.error();
        const auto gt = r->topic("/ground_truth");
        ASSERT_TRUE(gt);
        EXPECT_EQ(gt->type, "geometry_msgs/msg/PoseStamped");
        EXPECT_EQ(gt->datatype, kPoseStampedType);
        EXPECT_EQ(gt->count, 5U);
        int poses = 0;
        int odoms = 0;
        const Status st = r->visit({}, [&](const BagMessage& m) {
            if (m.topic() == "/ground_truth") {
                const auto pose = m.as_pose_stamped();
                EXPECT_FALSE(m.as_odometry());
                if (!pose) return false;
                EXPECT_EQ(pose->header.stamp_ns, 2'000'000'000LL + poses * 100'000'000LL);
                EXPECT_EQ(pose->header.frame_id, "world");
                EXPECT_EQ(pose->position_m, Eigen::Vector3d(1.5 + poses, -2.25, 0.125 * poses));
                EXPECT_EQ(pose->orientation.coeffs(),
                          Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5).coeffs());
                ++poses;
            } else {
                const auto odom = m.as_odometry();
                EXPECT_FALSE(m.as_pose_stamped());
                if (!odom) return false;
                EXPECT_EQ(odom->child_frame_id, "imu_link");
                EXPECT_EQ(odom->position_m, Eigen::Vector3d(7, 8, 9));
                ++odoms;
            }
            return true;
        });
        EXPECT_TRUE(st.ok()) << st.error();
        EXPECT_EQ(poses, 5) << to_string(s);
        EXPECT_EQ(odoms, 1) << to_string(s);
    }
    // A PoseStamped whose CDR is cut short is refused, not misread.
    auto cut = BagMessage::from_cdr("/gt", "geometry_msgs/msg/PoseStamped", 1,
                                    {0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00});
    EXPECT_FALSE(cut.as_pose_stamped());
}

TEST_F(Rosbag2Test, McapChunksInLz4OrUncompressedReadBackExactly) {
    for (const std::string comp : {"lz4", ""}) {
        const std::string p = dir_ + "/c" + comp + ".mcap";
        {
            auto w = Rosbag2Writer::open(p, BagStorage::kMcap, 2000, comp);
            ASSERT_TRUE(w.ok()) << w.error();
            for (int i = 0; i < 30; ++i) {
                ASSERT_TRUE(w->write("/imu", imu_at(1'000'000'000LL + i * 10'000'000LL, i)).ok());
            }
            ASSERT_TRUE(w->close().ok());
        }
        auto r = BagReader::open(p);
        ASSERT_TRUE(r.ok()) << r.error();
        EXPECT_EQ(count_of(*r, "/imu"), 30U);
        const PassResult pr = read_imu(*r);
        EXPECT_EQ(pr.decoded, 30U) << "compression '" << comp << "'";
        EXPECT_FALSE(pr.failed) << pr.error;
    }
    EXPECT_FALSE(Rosbag2Writer::open(dir_ + "/x.mcap", BagStorage::kMcap, 2000, "bz2").ok());
}

TEST_F(Rosbag2Test, McapCutInsideTheChunkIsAnErrorAfterNothing) {
    write_imu(dir_ + "/a.mcap", BagStorage::kMcap, 50);
    std::vector<std::uint8_t> b = slurp(dir_ + "/a.mcap");
    b.resize(b.size() / 3);  // one chunk: cut inside it
    spit(dir_ + "/cut.mcap", b);
    auto r = BagReader::open(dir_ + "/cut.mcap");
    ASSERT_TRUE(r.ok()) << r.error();
    const PassResult pr = read_imu(*r);
    EXPECT_EQ(pr.decoded, 0U);
    EXPECT_TRUE(pr.failed);
    EXPECT_NE(pr.error.find("cut off"), std::string::npos) << pr.error;
}

// Many chunks of about 10 messages: a cut inside the fourth still delivers the first three.
TEST_F(Rosbag2Test, McapCutInsideALaterChunkDeliversTheChunksBeforeIt) {
    write_imu(dir_ + "/a.mcap", BagStorage::kMcap, 100, 3000);
    const std::vector<std::uint8_t> whole = slurp(dir_ + "/a.mcap");
    // Walk the top-level records to the fourth chunk.
    std::size_t at = 8;
    std::size_t chunks = 0;
    std::size_t fourth = 0;
    while (at + 9 <= whole.size()) {
        std::uint64_t len = 0;
        std::memcpy(&len, whole.data() + at + 1, 8);
        if (whole[at] == 0x06 && ++chunks == 4) {
            fourth = at;
            break;
        }
        at += 9 + static_cast<std::size_t>(len);
    }
    ASSERT_GT(fourth, 0U) << "fewer than four chunks";
    std::vector<std::uint8_t> b(whole.begin(), whole.begin() + static_cast<long>(fourth + 40));
    spit(dir_ + "/cut.mcap", b);
    auto r = BagReader::open(dir_ + "/cut.mcap");
    ASSERT_TRUE(r.ok()) << r.error();
    const std::uint64_t counted = count_of(*r, "/imu");  // the linear scan, up to the damage
    const PassResult pr = read_imu(*r);
    EXPECT_TRUE(pr.failed);
    EXPECT_GE(pr.decoded, 20U);
    EXPECT_LT(pr.decoded, 100U);
    EXPECT_EQ(pr.decoded, counted);
    EXPECT_NE(pr.error.find("cut off"), std::string::npos) << pr.error;
}

// PLUMB_MCAP_READ_AHEAD set for one scope (the MCAP reader reads it at each pass).
class ReadAheadEnv {
  public:
    explicit ReadAheadEnv(const char* value) {
        if (const char* old = std::getenv(kName)) old_ = old;
        ::setenv(kName, value, 1);
    }
    ReadAheadEnv(const ReadAheadEnv&) = delete;
    ReadAheadEnv& operator=(const ReadAheadEnv&) = delete;
    ~ReadAheadEnv() {
        if (old_.empty()) {
            ::unsetenv(kName);
        } else {
            ::setenv(kName, old_.c_str(), 1);
        }
    }

  private:
    static constexpr const char* kName = "PLUMB_MCAP_READ_AHEAD";
    std::string old_;
};

// Every message of a pass (time and bytes), and how the pass ended.
struct Messages {
    std::vector<std::pair<std::int64_t, std::vector<std::uint8_t>>> all;
    std::string error;
};
Messages read_all(const std::string& path) {
    Messages out;
    auto r = BagReader::open(path);
    EXPECT_TRUE(r.ok()) << r.error();
    if (!r) return out;
    BagCursor c = r->read({});
    BagMessage m;
    while (c.next(&m)) out.all.emplace_back(m.time_ns(), m.raw());
    out.error = c.error();
    return out;
}

// The chunk after the one being delivered is decompressed on a thread of its own, or on the
// caller's when it needs it (PLUMB_MCAP_READ_AHEAD, by default by the cores available): the
// same messages in the same order either way, and the same error at the same place on damage.
TEST_F(Rosbag2Test, McapReadsTheSameWithAndWithoutReadAhead) {
    write_imu(dir_ + "/a.mcap", BagStorage::kMcap, 200, 3000);  // about 20 chunks
    const std::vector<std::uint8_t> whole = slurp(dir_ + "/a.mcap");
    std::vector<std::uint8_t> cut(whole.begin(),
                                  whole.begin() + static_cast<long>(whole.size() / 2));
    spit(dir_ + "/cut.mcap", cut);
    Messages runs[2][2];
    for (const int ahead : {0, 1}) {
        const ReadAheadEnv env(ahead == 1 ? "1" : "0");
        EXPECT_EQ(bag_detail::mcap_read_ahead(), ahead == 1);
        runs[ahead][0] = read_all(dir_ + "/a.mcap");
        runs[ahead][1] = read_all(dir_ + "/cut.mcap");
    }
    ASSERT_EQ(runs[0][0].all.size(), 200U);
    EXPECT_TRUE(runs[0][0].error.empty()) << runs[0][0].error;
    EXPECT_EQ(runs[0][0].all, runs[1][0].all);
    EXPECT_EQ(runs[0][0].error, runs[1][0].error);
    EXPECT_GT(runs[0][1].all.size(), 50U);
    EXPECT_LT(runs[0][1].all.size(), 150U);
    EXPECT_NE(runs[0][1].error.find("cut off"), std::string::npos) << runs[0][1].error;
    EXPECT_EQ(runs[0][1].all, runs[1][1].all);
    EXPECT_EQ(runs[0][1].error, runs[1][1].error);
    for (std::size_t i = 1; i < runs[0][0].all.size(); ++i) {
        EXPECT_GT(runs[0][0].all[i].first, runs[0][0].all[i - 1].first) << i;
    }
}

TEST_F(Rosbag2Test, McapCutInsideTheSummaryOrWithoutFooterIsReadByLinearScan) {
    write_imu(dir_ + "/a.mcap", BagStorage::kMcap, 50);
    const std::vector<std::uint8_t> whole = slurp(dir_ + "/a.mcap");
    for (const std::size_t cut : {std::size_t{8 + 29}, std::size_t{60}}) {  // footer; summary
        std::vector<std::uint8_t> b(whole.begin(), whole.end() - static_cast<long>(cut));
        spit(dir_ + "/cut.mcap", b);
        auto r = BagReader::open(dir_ + "/cut.mcap");
        ASSERT_TRUE(r.ok()) << r.error();
        EXPECT_EQ(count_of(*r, "/imu"), 50U) << "cut " << cut;
        const PassResult pr = read_imu(*r);
        EXPECT_EQ(pr.decoded, 50U) << "cut " << cut;
        EXPECT_FALSE(pr.failed) << pr.error;
    }
}

// The offset of the first chunk record (opcode 0x06 after magic and header).
std::size_t first_chunk(const std::vector<std::uint8_t>& b) {
    std::uint64_t header_len = 0;
    std::memcpy(&header_len, b.data() + 9, 8);
    return 8 + 9 + static_cast<std::size_t>(header_len);
}

TEST_F(Rosbag2Test, McapWrongCrcAndUnknownCompressionStopTheChunkWithAClearError) {
    write_imu(dir_ + "/a.mcap", BagStorage::kMcap, 50);
    const std::vector<std::uint8_t> whole = slurp(dir_ + "/a.mcap");
    const std::size_t chunk = first_chunk(whole);
    ASSERT_EQ(whole[chunk], 0x06);
    // Chunk content: start u64, end u64, size u64, crc u32, compression string "zstd".
    std::vector<std::uint8_t> bad_crc = whole;
    bad_crc[chunk + 9 + 24] ^= 0xFF;
    spit(dir_ + "/crc.mcap", bad_crc);
    std::vector<std::uint8_t> bad_comp = whole;
    bad_comp[chunk + 9 + 28 + 4] = 'x';  // "xstd"
    spit(dir_ + "/comp.mcap", bad_comp);
    for (const auto& [file, words] : {std::pair<std::string, std::string>{"/crc.mcap", "CRC"},
                                      {"/comp.mcap", "compression 'xstd'"}}) {
        auto r = BagReader::open(dir_ + file);
        ASSERT_TRUE(r.ok()) << r.error();
        const PassResult pr = read_imu(*r);
        EXPECT_EQ(pr.decoded, 0U);
        EXPECT_TRUE(pr.failed) << file;
        EXPECT_NE(pr.error.find(words), std::string::npos) << pr.error;
    }
}

// Two split files listed in metadata.yaml: read in the listed order, counted together.
TEST_F(Rosbag2Test, SqliteSplitFilesAreReadInTheirListedOrder) {
    {
        auto w = Rosbag2Writer::open(dir_ + "/a", BagStorage::kSqlite3);
        ASSERT_TRUE(w.ok()) << w.error();
        for (int i = 0; i < 5; ++i) {
            ASSERT_TRUE(w->write("/imu", imu_at(1'000'000'000LL + i * 10'000'000LL, i)).ok());
        }
        ASSERT_TRUE(w->close().ok());
        auto w2 = Rosbag2Writer::open(dir_ + "/b", BagStorage::kSqlite3);
        ASSERT_TRUE(w2.ok()) << w2.error();
        for (int i = 5; i < 12; ++i) {
            ASSERT_TRUE(w2->write("/imu", imu_at(1'000'000'000LL + i * 10'000'000LL, i)).ok());
        }
        ASSERT_TRUE(w2->close().ok());
    }
    ASSERT_EQ(::mkdir((dir_ + "/ab").c_str(), 0755), 0);
    ASSERT_EQ(std::rename((dir_ + "/a/a_0.db3").c_str(), (dir_ + "/ab/ab_0.db3").c_str()), 0);
    ASSERT_EQ(std::rename((dir_ + "/b/b_0.db3").c_str(), (dir_ + "/ab/ab_1.db3").c_str()), 0);
    const std::string meta =
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
        "  relative_file_paths:\n    - ab_0.db3\n    - ab_1.db3\n";
    spit(dir_ + "/ab/metadata.yaml", std::vector<std::uint8_t>(meta.begin(), meta.end()));
    auto r = BagReader::open(dir_ + "/ab");
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(count_of(*r, "/imu"), 12U);
    EXPECT_EQ(r->start_ns(), 1'000'000'000LL);
    EXPECT_EQ(r->end_ns(), 1'110'000'000LL);
    const PassResult pr = read_imu(*r);  // checks acc x = 0, 1, ..., 11 in order
    EXPECT_EQ(pr.decoded, 12U);
    EXPECT_FALSE(pr.failed) << pr.error;
}

TEST_F(Rosbag2Test, SqliteMissingSplitAndEmptyMetadataAreClearErrors) {
    write_imu(dir_ + "/a", BagStorage::kSqlite3, 10);
    ASSERT_EQ(std::rename((dir_ + "/a/a_0.db3").c_str(), (dir_ + "/gone.db3").c_str()), 0);
    auto missing = BagReader::open(dir_ + "/a");
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("a_0.db3' is missing"), std::string::npos) << missing.error();
    spit(dir_ + "/a/metadata.yaml", {});
    auto empty = BagReader::open(dir_ + "/a");
    ASSERT_FALSE(empty.ok());
    EXPECT_NE(empty.error().find("metadata.yaml"), std::string::npos) << empty.error();
}

TEST_F(Rosbag2Test, ShortCdrIsRefusedAndTheMessagesAfterItStillDecode) {
    // Message 5 of 10 cut to 40 bytes: shorter than an Imu's CDR (header, 3 x 9 covariances...).
    std::vector<std::uint8_t> sound;
    {
        auto w = Rosbag2Writer::open(dir_ + "/one.mcap", BagStorage::kMcap);
        ASSERT_TRUE(w.ok()) << w.error();
        ASSERT_TRUE(w->write("/imu", imu_at(1'000'000'000LL, 0)).ok());
        ASSERT_TRUE(w->close().ok());
        auto r = BagReader::open(dir_ + "/one.mcap");
        ASSERT_TRUE(r.ok()) << r.error();
        BagCursor c = r->read({});
        BagMessage m;
        ASSERT_TRUE(c.next(&m));
        sound = m.raw();
    }
    ASSERT_GT(sound.size(), 300U);
    auto w = Rosbag2Writer::open(dir_ + "/a.mcap", BagStorage::kMcap);
    ASSERT_TRUE(w.ok()) << w.error();
    for (int i = 0; i < 10; ++i) {
        const std::int64_t t = 1'000'000'000LL + i * 10'000'000LL;
        if (i == 5) {
            const std::vector<std::uint8_t> cut(sound.begin(), sound.begin() + 40);
            ASSERT_TRUE(w->write_raw("/imu", "sensor_msgs/msg/Imu", t, cut).ok());
        } else {
            ASSERT_TRUE(w->write("/imu", imu_at(t, i)).ok());
        }
    }
    ASSERT_TRUE(w->close().ok());
    auto r = BagReader::open(dir_ + "/a.mcap");
    ASSERT_TRUE(r.ok()) << r.error();
    BagCursor c = r->read({});
    BagMessage m;
    std::vector<double> decoded;
    int refused = 0;
    while (c.next(&m)) {
        const auto imu = m.as_imu();
        if (imu) {
            decoded.push_back(imu->linear_acceleration_mps2.x());
        } else {
            ++refused;
        }
    }
    EXPECT_FALSE(c.failed()) << c.error();
    EXPECT_EQ(refused, 1);
    EXPECT_EQ(decoded, (std::vector<double>{0, 1, 2, 3, 4, 6, 7, 8, 9}));
    // The same bytes as a message of their own: refused, not a crash.
    EXPECT_FALSE(BagMessage::from_cdr("/imu", "sensor_msgs/msg/Imu", 1,
                                      std::vector<std::uint8_t>(sound.begin(), sound.begin() + 40))
                     .as_imu());
    EXPECT_FALSE(BagMessage::from_cdr("/imu", "sensor_msgs/msg/Imu", 1, {}).as_imu());
}

// The sockets this process holds, by inode, from /proc/self/fd.
std::vector<std::string> own_socket_inodes() {
    std::vector<std::string> out;
    for (int fd = 0; fd < 4096; ++fd) {
        char link[64] = {};
        const std::string path = "/proc/self/fd/" + std::to_string(fd);
        const ssize_t n = ::readlink(path.c_str(), link, sizeof(link) - 1);
        if (n <= 0) continue;
        const std::string target(link, static_cast<std::size_t>(n));
        if (target.rfind("socket:[", 0) == 0) out.push_back(target.substr(8, target.size() - 9));
    }
    return out;
}

// For each inode: "proto local remote" from /proc/self/net/{udp,udp6,tcp,tcp6} (hex addresses
// as the kernel writes them), or "other" for a socket of another family (netlink, unix).
std::string describe_socket(const std::string& inode) {
    for (const char* proto : {"udp", "udp6", "tcp", "tcp6"}) {
        std::ifstream in(std::string("/proc/self/net/") + proto);
        std::string line;
        std::getline(in, line);  // header
        while (std::getline(in, line)) {
            std::istringstream f(line);
            std::string sl, local, remote, st, queues, timer, retr, uid, timeout, ino;
            f >> sl >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> ino;
            if (ino == inode) return std::string(proto) + " " + local + " " + remote;
        }
    }
    return "other";
}

// The CDR codec's participant stays off the network whatever the environment says. In a fresh
// process (a death-test child): CYCLONEDDS_URI names an interface that does not exist, which
// makes an ordinary participant fail; an MCAP still writes and reads back through the codec;
// and the sockets the codec opened are UDP only, none connected to a remote address, each bound
// to 127.0.0.1 or, for Cyclone 0.10.2's unicast receive socket (it has no setting to bind that
// one to an interface), to the wildcard on an ephemeral port that nothing announces.
TEST(Rosbag2Codec, IgnoresCycloneddsUriAndOpensNoRemoteOrTcpSocket) {
    if (!rosbag2_cdr_available()) GTEST_SKIP() << "built without Cyclone DDS: no CDR codec";
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    char tmpl[] = "/tmp/plumb_rosbag2_codec_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string dir = tmpl;
    const auto child = [&dir] {
        ::setenv("CYCLONEDDS_URI",
                 "<CycloneDDS><Domain Id=\"any\"><General><Interfaces>"
                 "<NetworkInterface name=\"plumb_no_such_if0\"/></Interfaces></General>"
                 "</Domain></CycloneDDS>",
                 1);
        std::string problems;
        const auto before = own_socket_inodes();
        const std::string path = dir + "/codec.mcap";
        {
            auto w = Rosbag2Writer::open(path, BagStorage::kMcap);
            for (int i = 0; w.ok() && i < 20; ++i) {
                const Status st = w->write("/imu", imu_at(1'000'000'000LL + i * 10'000'000LL, i));
                if (!st) problems += "write: " + st.error() + "\n";
            }
            if (!w.ok()) problems += "open for writing: " + w.error() + "\n";
            if (w.ok() && !w->close().ok()) problems += "close failed\n";
        }
        auto r = BagReader::open(path);
        if (!r.ok()) {
            problems += "read: " + r.error() + "\n";
        } else {
            const PassResult pr = read_imu(*r);
            if (pr.decoded != 20U || pr.failed) {
                problems += "decoded " + std::to_string(pr.decoded) + " of 20: " + pr.error + "\n";
            }
        }
        std::string sockets;
        for (const auto& inode : own_socket_inodes()) {
            if (std::find(before.begin(), before.end(), inode) != before.end()) continue;
            const std::string d = describe_socket(inode);
            sockets += d + "; ";
            std::istringstream f(d);
            std::string proto, local, remote;
            f >> proto >> local >> remote;
            if (proto == "other") continue;  // Cyclone's netlink or wake-up sockets
            const std::string addr = local.substr(0, local.find(':'));
            const std::string rem = remote.substr(0, remote.find(':'));
            const bool loopback = addr == "0100007F" || addr == "00000000000000000000000001000000";
            const bool wildcard = addr.find_first_not_of('0') == std::string::npos;
            if (proto != "udp" && proto != "udp6") problems += "not UDP: " + d + "\n";
            if (rem.find_first_not_of('0') != std::string::npos)
                problems += "connected: " + d + "\n";
            if (!loopback && !wildcard) problems += "bound to another interface: " + d + "\n";
        }
        if (sockets.empty()) problems += "the codec opened no socket at all (is it the codec?)\n";
        // The same environment breaks an ordinary participant: it was read, and was hostile.
        if (DdsParticipant::create(DdsConfig{}).ok()) {
            problems += "CYCLONEDDS_URI with a missing interface did not stop a participant\n";
        }
        std::fprintf(stderr, "%ssockets: %s\n", problems.c_str(), sockets.c_str());
        std::fflush(stderr);
        std::_Exit(problems.empty() ? 0 : 1);
    };
    EXPECT_EXIT(child(), ::testing::ExitedWithCode(0), "sockets: ");
    std::system(("rm -rf '" + dir + "'").c_str());
}

// MCAP's CRC-32 (zlib's), whatever path computes it (tables, or PCLMULQDQ folding for 64 bytes
// and more), against a bit-at-a-time reference: every length to 300 at every alignment to 16,
// long buffers, and a CRC continued across calls.
TEST(McapCrc32, MatchesABitwiseReferenceAtEveryLengthAlignmentAndSplit) {
    const auto reference = [](std::uint32_t crc, const std::uint8_t* p, std::size_t n) {
        crc = ~crc;
        for (std::size_t i = 0; i < n; ++i) {
            crc ^= p[i];
            for (int k = 0; k < 8; ++k) crc = (crc & 1U) != 0 ? 0xEDB88320U ^ (crc >> 1) : crc >> 1;
        }
        return ~crc;
    };
    const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(bag_detail::crc32(check, sizeof(check)), 0xCBF43926U);  // the CRC's check value
    std::vector<std::uint8_t> data((1U << 20) + 77);
    std::uint32_t x = 12345U;
    for (auto& b : data) {
        x = x * 1664525U + 1013904223U;
        b = static_cast<std::uint8_t>(x >> 24);
    }
    for (std::size_t at = 0; at < 16; ++at) {
        for (std::size_t n = 0; n <= 300; ++n) {
            ASSERT_EQ(bag_detail::crc32(data.data() + at, n), reference(0, data.data() + at, n))
                << "length " << n << " at offset " << at;
        }
    }
    for (const std::size_t n : {std::size_t{4096}, std::size_t{65537}, data.size() - 3}) {
        EXPECT_EQ(bag_detail::crc32(data.data() + 3, n), reference(0, data.data() + 3, n)) << n;
    }
    const std::uint32_t whole = bag_detail::crc32(data.data(), data.size());
    EXPECT_EQ(whole, reference(0, data.data(), data.size()));
    for (const std::size_t split : {std::size_t{1}, std::size_t{63}, std::size_t{100000}}) {
        const std::uint32_t first = bag_detail::crc32(data.data(), split);
        EXPECT_EQ(bag_detail::crc32_update(first, data.data() + split, data.size() - split), whole)
            << "split at " << split;
    }
}

}  // namespace
}  // namespace plumb::io
