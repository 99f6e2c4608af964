// `plumb play` and `plumb echo` as separate processes against readers and writers in this one,
// over loopback in a private network namespace: every cloud and IMU sample of a simulated bag
// arrives, in order, at the bag's pace; echo prints what a writer sends, and a late echo of
// health gets the last state (transient-local across processes).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/netns.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/decode.hpp"

namespace plumb::io {
namespace {

namespace fs = std::filesystem;

const std::string kPlumb = std::string(PLUMB_BINARY_DIR) + "/bench/plumb";

// Stamps in arrival order, and when each arrived on the steady clock (CLOCK_MONOTONIC, the
// same in every process); thread-safe.
class StampLog {
  public:
    void add(std::int64_t stamp_ns) {
        const auto now = std::chrono::steady_clock::now().time_since_epoch();
        const std::lock_guard<std::mutex> lock(mutex_);
        stamps_.push_back(stamp_ns);
        arrival_ns_.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count());
    }
    std::vector<std::int64_t> stamps() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return stamps_;
    }
    std::vector<std::int64_t> arrivals() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return arrival_ns_;
    }

  private:
    std::mutex mutex_;
    std::vector<std::int64_t> stamps_;
    std::vector<std::int64_t> arrival_ns_;
};

struct BagStamps {
    std::vector<std::int64_t> lidar;
    std::vector<std::int64_t> imu;
    double span_s = 0.0;  // first to last record time
};

BagStamps read_bag(const std::string& path, const std::string& lid, const std::string& imu) {
    BagStamps out;
    auto bag = BagReader::open(path);
    EXPECT_TRUE(bag.ok()) << bag.error();
    if (!bag) return out;
    std::int64_t first = -1;
    std::int64_t last = 0;
    const Status st = bag->visit({lid, imu}, [&](const BagMessage& m) {
        if (first < 0) first = m.time_ns();
        last = m.time_ns();
        if (m.topic() == imu) {
            out.imu.push_back(m.as_imu()->header.stamp_ns);
        } else if (m.datatype() == kPointCloud2Type) {
            out.lidar.push_back(m.as_pointcloud2()->header.stamp_ns);
        } else {
            out.lidar.push_back(m.as_livox()->header.stamp_ns);
        }
        return true;
    });
    EXPECT_TRUE(st.ok()) << st.error();
    out.span_s = static_cast<double>(last - first) * 1e-9;
    return out;
}

// A reader that logs the header stamp of each message it takes.
template <class Msg>
Expected<DdsReader<Msg>> stamp_reader(const DdsParticipant& participant, const std::string& topic,
                                      const DdsQos& qos, StampLog* log) {
    return DdsReader<Msg>::create(participant, topic, qos,
                                  [log](const Msg& m) { log->add(m.header.stamp_ns); });
}

// A directory of this process's own (ctest runs the cases in parallel processes).
class PlayTest : public ::testing::Test {
  protected:
    void SetUp() override {
        ASSERT_TRUE(fs::exists(kPlumb)) << kPlumb << " is not built (cmake --build ... --target "
                                        << "plumb) and these tests run it";
        dir_ = fs::temp_directory_path() / ("plumb_dds_play_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    // Runs a command through the shell; its exit status.
    static int run(const std::string& cmd) {
        const int st = std::system(cmd.c_str());
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    }

    std::string simulate(const std::string& lidar, double duration_s) {
        const std::string bag = (dir_ / (lidar + ".bag")).string();
        const std::string cmd = kPlumb + " sim --scene hall --motion handheld --lidar " + lidar +
                                " --duration-s " + std::to_string(duration_s) + " --seed 1 --out " +
                                bag + " > " + (dir_ / "sim.log").string();
        EXPECT_EQ(run(cmd), 0) << cmd;
        return bag;
    }

    // A config naming the bag's topics and the loopback XML, with reliable readers (the tests count
    // every sample).
    std::string write_config(const std::string& lid_topic, const std::string& imu_topic) {
        const std::string path = (dir_ / "play.yaml").string();
        std::ofstream(path) << "common:\n  lid_topic: " << lid_topic
                            << "\n  imu_topic: " << imu_topic
                            << "\ndds:\n  config_xml: " << test::loopback_dds_xml()
                            << "\n  input_best_effort: false\n";
        return path;
    }

    // A simulated bag, a config naming its topics, and the stamps the bag holds.
    struct Recording {
        std::string bag;
        std::string config_path;
        BagStamps expected;
    };
    Recording record(const std::string& lidar, double duration_s, const std::string& lid_topic,
                     const std::string& imu_topic) {
        Recording r;
        r.bag = simulate(lidar, duration_s);
        r.config_path = write_config(lid_topic, imu_topic);
        r.expected = read_bag(r.bag, lid_topic, imu_topic);
        return r;
    }

    fs::path dir_;
};

DdsConfig loopback_config() {
    DdsConfig cfg;
    cfg.config_xml = test::loopback_dds_xml();
    cfg.input_best_effort = false;  // reliable readers: every sample counted
    return cfg;
}

TEST_F(PlayTest, VelodyneBagArrivesCompleteInOrderAtTheBagsPace) {
    const auto [bag, config_path, expected] = record("vlp16", 5.0, "/velodyne_points", "/imu/data");
    ASSERT_EQ(expected.lidar.size(), 50U);  // 10 Hz for 5 s
    ASSERT_GT(expected.imu.size(), 900U);   // 200 Hz

    auto config = load_config(config_path);
    ASSERT_TRUE(config.ok()) << config.error();
    const DdsTopics topics = resolve_dds_topics(*config);
    ASSERT_EQ(topics.lidar, "rt/velodyne_points");
    auto participant = DdsParticipant::create(config->dds);
    ASSERT_TRUE(participant.ok()) << participant.error();

    StampLog clouds;
    StampLog imus;
    Diagnostics diag;
    std::mutex diag_mutex;
    std::size_t decoded_points = 0;
    auto cloud_reader = DdsReader<PointCloud2Msg>::create(
        *participant, topics.lidar, dds_cloud_qos(config->dds), [&](const PointCloud2Msg& m) {
            clouds.add(m.header.stamp_ns);
            core::Scan scan;
            const std::lock_guard<std::mutex> lock(diag_mutex);
            if (decode_pointcloud2(m, config->preprocess, topics.lidar, &scan, &diag)) {
                decoded_points += scan.points.size();
            }
        });
    ASSERT_TRUE(cloud_reader.ok()) << cloud_reader.error();
    auto imu_reader =
        stamp_reader<ImuMsg>(*participant, topics.imu, dds_imu_qos(config->dds), &imus);
    ASSERT_TRUE(imu_reader.ok()) << imu_reader.error();

    constexpr double kRate = 4.0;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string cmd = kPlumb + " play " + bag + " --config " + config_path +
                            " --rate 4 --wait-readers 1 --wait-s 20 > " +
                            (dir_ / "play.log").string() + " 2>&1";
    ASSERT_EQ(run(cmd), 0) << cmd << "\n" << std::ifstream(dir_ / "play.log").rdbuf();
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // play waits for acknowledgements before it exits, so everything is here.
    EXPECT_EQ(clouds.stamps(), expected.lidar);
    EXPECT_EQ(imus.stamps(), expected.imu);
    EXPECT_EQ(cloud_reader->stats().dropped, 0U);
    EXPECT_EQ(diag.total(), 0U) << "clouds the decoder refused";
    EXPECT_GT(decoded_points, 50U * 20000U);  // ~28,500 returns per simulated VLP-16 sweep
    // The bag's pace, scaled: not faster than its span / rate.
    EXPECT_GE(wall_s, expected.span_s / kRate * 0.95) << "span " << expected.span_s << " s";

    const std::string log = [&] {
        std::stringstream ss;
        ss << std::ifstream(dir_ / "play.log").rdbuf();
        return ss.str();
    }();
    EXPECT_NE(
        log.find("published 50 clouds and " + std::to_string(expected.imu.size()) + " IMU samples"),
        std::string::npos)
        << log;
}

TEST_F(PlayTest, LivoxBagArrivesAsCustomMsgAsFastAsPossible) {
    const auto [bag, config_path, expected] = record("avia", 1.5, "/livox/lidar", "/livox/imu");
    ASSERT_EQ(expected.lidar.size(), 15U);

    DdsConfig cfg = loopback_config();
    auto participant = DdsParticipant::create(cfg);
    ASSERT_TRUE(participant.ok()) << participant.error();
    StampLog clouds;
    StampLog imus;
    std::mutex points_mutex;
    std::size_t points = 0;
    auto livox_reader = DdsReader<LivoxCustomMsg>::create(
        *participant, "rt/livox/lidar", dds_cloud_qos(cfg), [&](const LivoxCustomMsg& m) {
            clouds.add(m.header.stamp_ns);
            const std::lock_guard<std::mutex> lock(points_mutex);
            points += m.points.size();
        });
    ASSERT_TRUE(livox_reader.ok()) << livox_reader.error();
    auto imu_reader = stamp_reader<ImuMsg>(*participant, "rt/livox/imu", dds_imu_qos(cfg), &imus);
    ASSERT_TRUE(imu_reader.ok()) << imu_reader.error();

    const std::string cmd = kPlumb + " play " + bag + " --config " + config_path +
                            " --rate 0 --wait-readers 1 --quiet > " + (dir_ / "play.log").string() +
                            " 2>&1";
    ASSERT_EQ(run(cmd), 0) << cmd << "\n" << std::ifstream(dir_ / "play.log").rdbuf();
    EXPECT_EQ(clouds.stamps(), expected.lidar);
    EXPECT_EQ(imus.stamps(), expected.imu);
    EXPECT_GT(points, 15U * 10000U);
}

TEST_F(PlayTest, CloudsAtEndLeaveNoSoonerThanTheirLastPoint) {
    const auto [bag, config_path, expected] = record("vlp16", 2.0, "/velodyne_points", "/imu/data");
    ASSERT_EQ(expected.lidar.size(), 20U);
    // Each sweep's last point, from the bag (the simulator records a cloud at its start).
    auto config = load_config(config_path);
    ASSERT_TRUE(config.ok()) << config.error();
    std::vector<double> end_s;
    {
        auto reader = BagReader::open(bag);
        ASSERT_TRUE(reader.ok()) << reader.error();
        Diagnostics d;
        const Status st = reader->visit({"/velodyne_points"}, [&](const BagMessage& m) {
            core::Scan scan;
            EXPECT_TRUE(
                decode_pointcloud2(*m.as_pointcloud2(), config->preprocess, "lidar", &scan, &d));
            end_s.push_back(scan.end_stamp_s());
            return true;
        });
        ASSERT_TRUE(st.ok()) << st.error();
    }
    ASSERT_EQ(end_s.size(), 20U);
    EXPECT_GT(end_s[0] - 1e-9 * static_cast<double>(expected.lidar[0]), 0.09);  // a 10 Hz sweep

    auto participant = DdsParticipant::create(config->dds);
    ASSERT_TRUE(participant.ok()) << participant.error();
    StampLog clouds;
    StampLog imus;
    auto cloud_reader = stamp_reader<PointCloud2Msg>(*participant, "rt/velodyne_points",
                                                     dds_cloud_qos(config->dds), &clouds);
    ASSERT_TRUE(cloud_reader.ok()) << cloud_reader.error();
    auto imu_reader =
        stamp_reader<ImuMsg>(*participant, "rt/imu/data", dds_imu_qos(config->dds), &imus);
    ASSERT_TRUE(imu_reader.ok()) << imu_reader.error();

    const std::string clock = (dir_ / "play.clock").string();
    const std::string cmd = kPlumb + " play " + bag + " --config " + config_path +
                            " --rate 1 --clouds-at-end --clock-out " + clock +
                            " --wait-readers 1 --wait-s 20 --quiet > " +
                            (dir_ / "play.log").string() + " 2>&1";
    ASSERT_EQ(run(cmd), 0) << cmd << "\n" << std::ifstream(dir_ / "play.log").rdbuf();
    EXPECT_EQ(clouds.stamps(), expected.lidar);
    EXPECT_EQ(imus.stamps(), expected.imu);

    // The clock file maps bag time to the steady clock: steady = t0 + (bag - b0) / rate.
    std::ifstream in(clock);
    std::string key;
    std::int64_t steady_t0_ns = 0;
    std::int64_t bag_t0_ns = 0;
    double rate = 0.0;
    in >> key >> steady_t0_ns;
    ASSERT_EQ(key, "steady_t0_ns");
    in >> key >> bag_t0_ns;
    ASSERT_EQ(key, "bag_t0_ns");
    in >> key >> rate;
    ASSERT_EQ(key, "rate");
    EXPECT_EQ(rate, 1.0);
    EXPECT_EQ(bag_t0_ns, std::min(expected.lidar[0], expected.imu[0]));
    const std::vector<std::int64_t> arrivals = clouds.arrivals();
    ASSERT_EQ(arrivals.size(), end_s.size());
    for (std::size_t k = 0; k < arrivals.size(); ++k) {
        const double due_ns = static_cast<double>(steady_t0_ns) +
                              (end_s[k] * 1e9 - static_cast<double>(bag_t0_ns)) / rate;
        // Never before the last point was measured; at record time it would be 100 ms early.
        // (How soon after is a latency, measured by bench/scripts/latency.sh, not here.)
        EXPECT_GE(static_cast<double>(arrivals[k]), due_ns) << "sweep " << k;
    }
}

TEST_F(PlayTest, LoopPlaysTheBagAgainUntilInterrupted) {
    const auto [bag, config_path, expected] = record("vlp16", 1.0, "/velodyne_points", "/imu/data");
    ASSERT_EQ(expected.lidar.size(), 10U);
    DdsConfig cfg = loopback_config();
    auto participant = DdsParticipant::create(cfg);
    ASSERT_TRUE(participant.ok()) << participant.error();
    StampLog clouds;
    auto cloud_reader = stamp_reader<PointCloud2Msg>(*participant, "rt/velodyne_points",
                                                     dds_cloud_qos(cfg), &clouds);
    ASSERT_TRUE(cloud_reader.ok()) << cloud_reader.error();
    StampLog imus;  // play waits for a reader on each topic
    auto imu_reader = stamp_reader<ImuMsg>(*participant, "rt/imu/data", dds_imu_qos(cfg), &imus);
    ASSERT_TRUE(imu_reader.ok()) << imu_reader.error();

    // At 4x a pass takes 0.25 s; stop it (SIGINT, like Ctrl-C) after three passes or more.
    const std::string pid_file = (dir_ / "play.pid").string();
    const std::string cmd = kPlumb + " play " + bag + " --config " + config_path +
                            " --rate 4 --loop --wait-readers 1 --wait-s 20 > " +
                            (dir_ / "play.log").string() + " 2>&1 & echo $! > " + pid_file;
    ASSERT_EQ(run(cmd), 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (clouds.stamps().size() < 3 * expected.lidar.size() &&
           std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::string pid;
    std::ifstream(pid_file) >> pid;
    ASSERT_FALSE(pid.empty());
    EXPECT_EQ(run("kill -INT " + pid), 0);
    // The player exits within its ack timeout; wait for it to be gone.
    for (int i = 0; i < 500 && run("kill -0 " + pid + " 2> /dev/null") == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_NE(run("kill -0 " + pid + " 2> /dev/null"), 0) << "play did not stop on SIGINT";

    const std::vector<std::int64_t> got = clouds.stamps();
    ASSERT_GE(got.size(), 3 * expected.lidar.size());
    // Pass after pass, the bag's clouds in order, the stamps repeating (as rosbag play --loop).
    for (std::size_t k = 0; k < got.size(); ++k) {
        EXPECT_EQ(got[k], expected.lidar[k % expected.lidar.size()]) << "cloud " << k;
    }
    std::stringstream log;
    log << std::ifstream(dir_ / "play.log").rdbuf();
    EXPECT_NE(log.str().find("(stopped)"), std::string::npos) << log.str();
}

TEST_F(PlayTest, PlayRefusesABagWithoutTheConfiguredTopics) {
    const std::string bag = simulate("vlp16", 1.0);
    const std::string config_path = write_config("/nope/points", "/nope/imu");
    const std::string log = (dir_ / "play.log").string();
    EXPECT_EQ(run(kPlumb + " play " + bag + " --config " + config_path + " > " + log + " 2>&1"), 1);
    std::stringstream ss;
    ss << std::ifstream(log).rdbuf();
    EXPECT_NE(ss.str().find("has neither /nope/points nor /nope/imu"), std::string::npos)
        << ss.str();
    EXPECT_NE(ss.str().find("/velodyne_points (sensor_msgs/PointCloud2)"), std::string::npos);
}

// Reads all of a popen'ed command's output and its exit status.
int drain(std::FILE* p, std::string* out) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out->append(buf, n);
    const int st = ::pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> lines;
    std::stringstream ss(text);
    for (std::string line; std::getline(ss, line);) lines.push_back(line);
    return lines;
}

TEST_F(PlayTest, EchoPrintsOdometryLines) {
    const std::string config_path = write_config("/velodyne_points", "/imu/data");
    std::FILE* echo = ::popen(
        (kPlumb + " echo odom --config " + config_path + " --count 3 --timeout-s 20 2>&1").c_str(),
        "r");
    ASSERT_NE(echo, nullptr);
    DdsConfig cfg = loopback_config();
    auto participant = DdsParticipant::create(cfg);
    ASSERT_TRUE(participant.ok()) << participant.error();
    auto writer =
        DdsWriter<OdometrySample>::create(*participant, cfg.odom_topic, dds_odom_qos(cfg));
    ASSERT_TRUE(writer.ok()) << writer.error();
    ASSERT_TRUE(writer->wait_for_readers(1, 20.0));
    for (int k = 0; k < 4; ++k) {  // one more than --count: echo stops at 3
        OdometrySample m;
        m.header.stamp_ns = 10000000000LL + k * 100000000LL;
        m.header.frame_id = "odom";
        m.child_frame_id = "imu_link";
        m.position_m = Eigen::Vector3d(1.0 + k, -2.0, 0.5);
        m.pose_covariance[0] = 0.04;  // sigma x 0.2 m
        ASSERT_TRUE(writer->write(m).ok());
    }
    std::string out;
    ASSERT_EQ(drain(echo, &out), 0) << out;
    const auto lines = lines_of(out);
    ASSERT_EQ(lines.size(), 3U) << out;
    EXPECT_EQ(lines[0].rfind("odom stamp=10.000000000 frame=odom child=imu_link "
                             "p=[1.0000 -2.0000 0.5000] q=[0.00000 0.00000 0.00000 1.00000]",
                             0),
              0U)
        << lines[0];
    EXPECT_NE(lines[0].find("sigma_pose=[0.2 0 0 0 0 0]"), std::string::npos) << lines[0];
    EXPECT_NE(lines[2].find("stamp=10.200000000"), std::string::npos) << lines[2];
    EXPECT_NE(lines[2].find("p=[3.0000 -2.0000"), std::string::npos) << lines[2];
}

TEST_F(PlayTest, LateEchoOfHealthGetsTheLastStateFromAnotherProcess) {
    const std::string config_path = write_config("/velodyne_points", "/imu/data");
    DdsConfig cfg = loopback_config();
    auto participant = DdsParticipant::create(cfg);
    ASSERT_TRUE(participant.ok()) << participant.error();
    auto writer =
        DdsWriter<HealthSample>::create(*participant, cfg.health_topic, dds_health_qos(cfg));
    ASSERT_TRUE(writer.ok()) << writer.error();
    for (std::uint32_t k = 1; k <= 2; ++k) {
        HealthSample h;
        h.stamp_ns = 5000000000LL * k;
        h.level = k == 2 ? HealthLevel::kError : HealthLevel::kOk;
        h.layout = "online";
        h.dim = 23;
        h.resets = k;
        h.last_reset_reason = "divergence";
        h.message = "state " + std::to_string(k);
        ASSERT_TRUE(writer->write(h).ok());
    }
    // echo starts after both were written and gets the second only.
    std::string out;
    const int rc = drain(
        ::popen((kPlumb + " echo health --config " + config_path + " --count 1 --timeout-s 20 2>&1")
                    .c_str(),
                "r"),
        &out);
    ASSERT_EQ(rc, 0) << out;
    const auto lines = lines_of(out);
    ASSERT_EQ(lines.size(), 1U) << out;
    EXPECT_EQ(lines[0].rfind("health stamp=10.000000000 level=ERROR status=0x0 layout=online "
                             "dim=23",
                             0),
              0U)
        << lines[0];
    EXPECT_NE(lines[0].find("resets=2 (divergence)"), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find("msg=\"state 2\""), std::string::npos) << lines[0];
}

}  // namespace
}  // namespace plumb::io
