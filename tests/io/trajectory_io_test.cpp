#include "plumb/io/trajectory_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace plumb::io {
namespace {

const std::string kTestdata = PLUMB_SHARED_TESTDATA;

bool testdata_present() { return std::filesystem::is_directory(kTestdata + "/trajectories"); }

// A file name in the temp directory unique to this test, removed afterwards.
class TempFile {
  public:
    explicit TempFile(const std::string& stem)
        : path_((std::filesystem::temp_directory_path() /
                 ("plumb_trajectory_io_" + stem + "_" + std::to_string(::getpid())))
                    .string()) {}
    ~TempFile() { std::remove(path_.c_str()); }
    const std::string& path() const { return path_; }

  private:
    std::string path_;
};

Expected<Trajectory> read_text(const std::string& text, TrajectoryFormat format) {
    std::istringstream in(text);
    return read_trajectory(in, "mem.txt", format);
}

TEST(TrajectoryIo, ReadsTumTestdata) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    const auto gt = read_trajectory(kTestdata + "/trajectories/freiburg1_xyz-groundtruth.txt",
                                    TrajectoryFormat::kTum);
    ASSERT_TRUE(gt.ok()) << gt.error();
    EXPECT_EQ(gt->size(), 3000U);
    // First pose line: 1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986
    const StampedPose& p = gt->front();
    EXPECT_DOUBLE_EQ(p.stamp_s, 1305031098.6659);
    EXPECT_DOUBLE_EQ(p.pos_m.x(), 1.3563);
    EXPECT_DOUBLE_EQ(p.pos_m.y(), 0.6305);
    EXPECT_DOUBLE_EQ(p.pos_m.z(), 1.6380);
    const double n =
        std::sqrt(0.6132 * 0.6132 + 0.5962 * 0.5962 + 0.3311 * 0.3311 + 0.3986 * 0.3986);
    EXPECT_NEAR(p.q.x(), 0.6132 / n, 1e-15);
    EXPECT_NEAR(p.q.w(), -0.3986 / n, 1e-15);
    EXPECT_NEAR(p.q.norm(), 1.0, 1e-15);

    const auto est = read_trajectory(kTestdata + "/trajectories/freiburg1_xyz-rgbdslam.txt",
                                     TrajectoryFormat::kTum);
    ASSERT_TRUE(est.ok()) << est.error();
    EXPECT_EQ(est->size(), 788U);

    // fr2_desk ground truth has one repeated stamp (1311868229.5760): kept, not an error.
    const auto desk = read_trajectory(kTestdata + "/trajectories/fr2_desk_groundtruth.txt",
                                      TrajectoryFormat::kTum);
    ASSERT_TRUE(desk.ok()) << desk.error();
    EXPECT_EQ(desk->size(), 20957U);
    const auto orb =
        read_trajectory(kTestdata + "/trajectories/fr2_desk_ORB.txt", TrajectoryFormat::kTum);
    ASSERT_TRUE(orb.ok()) << orb.error();
    EXPECT_EQ(orb->size(), 2893U);
}

TEST(TrajectoryIo, ReadsEurocGroundTruthWithScalarFirst) {
    if (!testdata_present()) GTEST_SKIP() << "no shared testdata at " << kTestdata;
    const auto gt =
        read_trajectory(kTestdata + "/euroc_v1_02/groundtruth.csv", TrajectoryFormat::kEuroc);
    ASSERT_TRUE(gt.ok()) << gt.error();
    EXPECT_EQ(gt->size(), 16702U);
    // 1403715524907143168,0.515356,1.996773,0.971104,0.161996,0.789985,-0.205376,0.554528,...
    const StampedPose& p = gt->front();
    EXPECT_NEAR(p.stamp_s, 1403715524.907143168, 1e-6);
    EXPECT_DOUBLE_EQ(p.pos_m.y(), 1.996773);
    const double n = std::sqrt(0.161996 * 0.161996 + 0.789985 * 0.789985 + 0.205376 * 0.205376 +
                               0.554528 * 0.554528);
    EXPECT_NEAR(p.q.w(), 0.161996 / n, 1e-15);
    EXPECT_NEAR(p.q.x(), 0.789985 / n, 1e-15);
    EXPECT_NEAR(p.q.y(), -0.205376 / n, 1e-15);
    EXPECT_NEAR(p.q.z(), 0.554528 / n, 1e-15);
    // 200 Hz: the second stamp is 5 ms later, to the precision of a double near 1.4e9 s.
    EXPECT_NEAR((*gt)[1].stamp_s - p.stamp_s, 0.005, 1e-6);
}

TEST(TrajectoryIo, CommentsBlankLinesCrlfAndCommas) {
    const auto t =
        read_text("# header\n\n   \n1.0 1 2 3 0 0 0 1\r\n  # indented comment\n2.0,4,5,6,0,0,0,2\n",
                  TrajectoryFormat::kTum);
    ASSERT_TRUE(t.ok()) << t.error();
    ASSERT_EQ(t->size(), 2U);
    EXPECT_DOUBLE_EQ((*t)[1].stamp_s, 2.0);
    EXPECT_DOUBLE_EQ((*t)[1].pos_m.z(), 6.0);
    EXPECT_DOUBLE_EQ((*t)[1].q.w(), 1.0);  // normalised from 2
}

TEST(TrajectoryIo, MalformedTumLinesNameFileAndLine) {
    struct Case {
        const char* text;
        const char* expected;
    };
    const Case cases[] = {
        {"# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", "mem.txt:3: expected 8 values"},
        {"1 0 0 0 0 0 0 1\n2 0 nan 0 0 0 0 1\n", "mem.txt:2: column 3: non-finite value 'nan'"},
        {"1 0 0 0 0 0 0 1\n2 0 inf 0 0 0 0 1\n", "mem.txt:2: column 3: non-finite value 'inf'"},
        {"1 0 0 0 0 0 0 1e999\n", "mem.txt:1: column 8: non-finite value"},
        {"1 0 0 0 0 0 0 1\n2 0 0 0x 0 0 0 1\n", "mem.txt:2: column 4: '0x' is not a number"},
        {"1 0 0 0 0 0 0 0\n", "mem.txt:1: quaternion (qx qy qz qw) has zero norm"},
        {"\n\n2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "mem.txt:4: stamp 1.000000000 s is before"},
    };
    for (const Case& c : cases) {
        const auto t = read_text(c.text, TrajectoryFormat::kTum);
        ASSERT_FALSE(t.ok()) << c.text;
        EXPECT_NE(t.error().find(c.expected), std::string::npos)
            << "got '" << t.error() << "', expected '" << c.expected << "'";
    }
}

TEST(TrajectoryIo, MalformedKittiAndEurocLines) {
    auto kitti =
        read_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n", TrajectoryFormat::kKitti);
    ASSERT_FALSE(kitti.ok());
    EXPECT_NE(kitti.error().find("mem.txt:2: expected 12 values"), std::string::npos)
        << kitti.error();
    kitti =
        read_text("1 0 0 0 0 1 0 0 0 0 1 0\n2 0 0 0 0 1 0 0 0 0 1 0\n", TrajectoryFormat::kKitti);
    ASSERT_FALSE(kitti.ok());
    EXPECT_NE(kitti.error().find("mem.txt:2: matrix is not a rotation"), std::string::npos)
        << kitti.error();
    // A reflection is orthonormal but not a rotation.
    kitti = read_text("-1 0 0 0 0 1 0 0 0 0 1 0\n", TrajectoryFormat::kKitti);
    ASSERT_FALSE(kitti.ok());
    EXPECT_NE(kitti.error().find("mem.txt:1: matrix is not a rotation"), std::string::npos);

    auto euroc =
        read_text("#timestamp,...\n1000000000.5,0,0,0,1,0,0,0\n", TrajectoryFormat::kEuroc);
    ASSERT_FALSE(euroc.ok());
    EXPECT_NE(euroc.error().find("mem.txt:2: column 1: '1000000000.5' is not a timestamp"),
              std::string::npos)
        << euroc.error();
    euroc = read_text("1000,0,0,0,0,0,0,0\n", TrajectoryFormat::kEuroc);
    ASSERT_FALSE(euroc.ok());
    EXPECT_NE(euroc.error().find("mem.txt:1: quaternion (q_w q_x q_y q_z) has zero norm"),
              std::string::npos);
    euroc = read_text("2000,0,0,0,1,0,0,0\n1000,0,0,0,1,0,0,0\n", TrajectoryFormat::kEuroc);
    ASSERT_FALSE(euroc.ok());
    EXPECT_NE(euroc.error().find("mem.txt:2: stamp"), std::string::npos);
}

// Found by fuzz_trajectory: a quaternion whose squared norm overflows (a coefficient of 6e264)
// was divided by an infinite norm into (0, 0, 0, 0); a NUL byte ended a field early, so
// "06451115e258\0" read as a number. Huge but finite coefficients keep their direction; a
// field with a NUL in it is not a number, and the message shows the byte.
TEST(TrajectoryIo, OverflowingQuaternionKeepsItsDirectionAndNulIsNotANumber) {
    auto t = read_text("3040,0,0.97,0.16,5222,6e264,0,1e264\n", TrajectoryFormat::kEuroc);
    ASSERT_TRUE(t.ok()) << t.error();
    ASSERT_EQ(t->size(), 1U);
    const Eigen::Quaterniond& q = (*t)[0].q;
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_NEAR(q.x(), 6.0 / std::sqrt(37.0), 1e-15);
    EXPECT_NEAR(q.z(), 1.0 / std::sqrt(37.0), 1e-15);
    EXPECT_NEAR(q.w() * 1e264, 5222.0 / std::sqrt(37.0), 1e-9);
    t = read_text("1 0 0 0 1e300 1e300 1e300 1e300\n", TrajectoryFormat::kTum);
    ASSERT_TRUE(t.ok()) << t.error();
    EXPECT_NEAR((*t)[0].q.w(), 0.5, 1e-15);

    const std::string nul_field("3040,0,0.97,0.16,5222,6e258\0,0,1,0\n", 35);
    t = read_text(nul_field, TrajectoryFormat::kEuroc);
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.error(), "mem.txt:1: column 6: '6e258\\x00' is not a number");
    const std::string nul_stamp("30\0 40,0,0,0,1,0,0,0\n", 21);
    t = read_text(nul_stamp, TrajectoryFormat::kEuroc);
    ASSERT_FALSE(t.ok());
    EXPECT_NE(t.error().find("column 1: '30\\x00' is not a timestamp"), std::string::npos)
        << t.error();
}

TEST(TrajectoryIo, GarbageGivesErrorsNotCrashes) {
    // Random printable noise with separators: every reader either parses it or says where not.
    std::mt19937 rng(5);
    const std::string alphabet = "0123456789.,-+eE #\tnaif\n";
    int rejected = 0;
    for (int trial = 0; trial < 300; ++trial) {
        std::string text;
        for (int i = 0; i < 400; ++i) text.push_back(alphabet[rng() % alphabet.size()]);
        for (const TrajectoryFormat format :
             {TrajectoryFormat::kTum, TrajectoryFormat::kKitti, TrajectoryFormat::kEuroc}) {
            const auto t = read_text(text, format);
            if (!t.ok()) {
                ++rejected;
                EXPECT_EQ(t.error().rfind("mem.txt:", 0), 0U) << t.error();
            }
        }
    }
    EXPECT_GT(rejected, 800);  // noise is almost never a valid trajectory
}

TEST(TrajectoryIo, MissingFileIsAnError) {
    const auto t = read_trajectory("/nonexistent/plumb/traj.txt", TrajectoryFormat::kTum);
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.error(), "/nonexistent/plumb/traj.txt: cannot open for reading");
    const Status s = write_tum("/nonexistent/plumb/out.txt", Trajectory{});
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error(), "/nonexistent/plumb/out.txt: cannot open for writing");
}

TEST(TrajectoryIo, FormatNames) {
    EXPECT_EQ(*parse_trajectory_format("kitti"), TrajectoryFormat::kKitti);
    EXPECT_STREQ(to_string(*parse_trajectory_format("euroc")), "euroc");
    const auto bad = parse_trajectory_format("csv");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().find("'csv'"), std::string::npos);
}

Trajectory crafted_trajectory() {
    Trajectory t;
    for (int i = 0; i < 20; ++i) {
        StampedPose p;
        p.stamp_s = 1700000000.0 + 0.05 * i + 1.25e-7;
        p.pos_m = Eigen::Vector3d(0.3 * i, -12.5 + std::sin(i), 1e-4 * i * i);
        p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * i, Eigen::Vector3d(1, 2, 3).normalized()));
        t.push_back(p);
    }
    return t;
}

void expect_close(const Trajectory& a, const Trajectory& b, double stamp_tol, double tol) {
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_NEAR(a[i].stamp_s, b[i].stamp_s, stamp_tol) << i;
        EXPECT_NEAR((a[i].pos_m - b[i].pos_m).norm(), 0.0, tol * (1.0 + a[i].pos_m.norm())) << i;
        EXPECT_NEAR(a[i].q.angularDistance(b[i].q), 0.0, 2e-8) << i;
    }
}

// Writes t to a temporary file in the format and reads it back; a failed write is the error.
Expected<Trajectory> write_then_read(const Trajectory& t, TrajectoryFormat format,
                                     const char* name) {
    TempFile file(name);
    const Status written = write_trajectory(file.path(), t, format);
    if (!written.ok()) return Error{written.error()};
    return read_trajectory(file.path(), format);
}

TEST(TrajectoryIo, TumWriteReadRoundTrip) {
    const Trajectory t = crafted_trajectory();
    TempFile file("tum");
    ASSERT_TRUE(write_tum(file.path(), t).ok());
    const auto back = read_trajectory(file.path(), TrajectoryFormat::kTum);
    ASSERT_TRUE(back.ok()) << back.error();
    // %.9f stamps keep nanoseconds; %.9g values keep 9 significant digits.
    expect_close(t, *back, 1e-9, 1e-8);
}

TEST(TrajectoryIo, TumLineFormat) {
    StampedPose p;
    p.stamp_s = 12.5;
    p.pos_m = Eigen::Vector3d(1.0, -0.123456789012, 3e-12);
    p.q = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
    EXPECT_EQ(tum_line(p), "12.500000000 1 -0.123456789 3e-12 0.5 -0.5 0.5 0.5\n");
}

TEST(TrajectoryIo, KittiWriteReadRoundTripUsesIndexStamps) {
    const Trajectory t = crafted_trajectory();
    const auto back = write_then_read(t, TrajectoryFormat::kKitti, "kitti");
    ASSERT_TRUE(back.ok()) << back.error();
    Trajectory indexed = t;
    for (std::size_t i = 0; i < indexed.size(); ++i) indexed[i].stamp_s = static_cast<double>(i);
    expect_close(indexed, *back, 0.0, 1e-8);
}

TEST(TrajectoryIo, EurocWriteReadRoundTrip) {
    const Trajectory t = crafted_trajectory();
    const auto back = write_then_read(t, TrajectoryFormat::kEuroc, "euroc");
    ASSERT_TRUE(back.ok()) << back.error();
    // Integer nanoseconds, then one double rounding near 1.7e9 s (about 2.4e-7 s).
    expect_close(t, *back, 5e-7, 1e-8);
}

TEST(TrajectoryIo, StreamedLinesMatchTheFileWriter) {
    const Trajectory t = crafted_trajectory();
    TempFile file("stream");
    std::FILE* out = std::fopen(file.path().c_str(), "w");
    ASSERT_NE(out, nullptr);
    for (const StampedPose& p : t) ASSERT_TRUE(write_tum_line(out, p));
    std::fclose(out);
    TempFile whole("whole");
    ASSERT_TRUE(write_tum(whole.path(), t).ok());
    std::ifstream a(file.path());
    std::ifstream b(whole.path());
    std::stringstream sa;
    std::stringstream sb;
    sa << a.rdbuf();
    sb << b.rdbuf();
    EXPECT_EQ("# t x y z qx qy qz qw\n" + sa.str(), sb.str());
}

}  // namespace
}  // namespace plumb::io
