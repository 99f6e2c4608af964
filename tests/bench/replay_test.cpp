// Replay on a short simulated bag: the first vertical slice (simulated bag in, scored
// trajectory out), its determinism, its outputs, and bad input.
#include "plumb/bench/replay.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "plumb/bench/eval.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/trajectory_io.hpp"
#include "support/bench_files.hpp"
#include "support/bench_sim_bag.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using test::slurp;

class ReplayTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        // One directory per process: ctest runs the tests of this suite in parallel processes.
        const test::SimulatedBag s = test::simulated_bag("plumb_replay_test", "hall.bag",
                                                         sim::test::hall_walk_spec(15.0, 3));
        dir_ = s.dir;
        bag_ = s.bag;
        gt_ = s.gt;
        path_length_m_ = s.summary.path_length_m;
    }

    static void TearDownTestSuite() { test::remove_dir(dir_); }

    static ReplaySummary replay(const std::string& out, bool timing) {
        auto config = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
        EXPECT_TRUE(config.ok()) << config.error();
        auto source = io::BagSource::open(bag_, *config);
        EXPECT_TRUE(source.ok()) << source.error();
        ReplayOptions opt;
        opt.input_path = bag_;
        opt.config_path = std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml";
        opt.out_dir = out;
        opt.gt_path = gt_;
        opt.progress = false;
        opt.timing = timing;
        auto result = run_replay(**source, *config, opt);
        EXPECT_TRUE(result.ok()) << result.error();
        return *result;
    }

    static std::string dir_, bag_, gt_;
    static double path_length_m_;
};
std::string ReplayTest::dir_, ReplayTest::bag_, ReplayTest::gt_;
double ReplayTest::path_length_m_ = 0.0;

// Without a TUM file, the ground-truth topic recorded in the bag scores the run: the same
// numbers as the TUM file of the same poses (written with 9 decimals, hence the tolerance).
TEST_F(ReplayTest, ScoresAgainstTheBagsGroundTruthTopicWithoutATumFile) {
    auto config = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
    ASSERT_TRUE(config.ok()) << config.error();
    config->common.gt_topic = sim::kGroundTruthTopic;
    auto source = io::BagSource::open(bag_, *config);
    ASSERT_TRUE(source.ok()) << source.error();
    ReplayOptions opt;
    opt.input_path = bag_;
    opt.out_dir = dir_ + "/gt_topic";
    opt.progress = false;
    opt.timing = false;
    auto from_topic = run_replay(**source, *config, opt);
    ASSERT_TRUE(from_topic.ok()) << from_topic.error();
    ASSERT_TRUE(from_topic->has_eval);
    EXPECT_TRUE(fs::exists(opt.out_dir + "/gt_from_source.tum"));
    const ReplaySummary from_file = replay(dir_ + "/gt_file", false);
    ASSERT_TRUE(from_file.has_eval);
    EXPECT_NEAR(from_topic->ate_rmse_m, from_file.ate_rmse_m, 1e-6 + 1e-6 * from_file.ate_rmse_m);
    EXPECT_NEAR(from_topic->rmse_z_m, from_file.rmse_z_m, 1e-6 + 1e-6 * from_file.rmse_z_m);
    EXPECT_NEAR(from_topic->gt_path_length_m, path_length_m_, 0.01 * path_length_m_);
    const std::string manifest = slurp(opt.out_dir + "/manifest.json");
    EXPECT_NE(manifest.find("gt_from_source.tum"), std::string::npos);
}

TEST_F(ReplayTest, SimulatedBagInScoredTrajectoryOut) {
    const ReplaySummary s = replay(dir_ + "/run_a", true);
    EXPECT_EQ(s.outcome, "ok");
    EXPECT_EQ(s.scan_events, 150U);
    // Scans before the 1 s initialisation window are refused, all later ones corrected.
    EXPECT_GE(s.corrected, 135U);
    EXPECT_GT(s.imu_events, 2900U);
    ASSERT_TRUE(s.has_eval);
    std::printf("hall/handheld 15 s: path %.1f m, ATE %.4f m, RMSE_z %.4f m, x%.1f real time\n",
                s.gt_path_length_m, s.ate_rmse_m, s.rmse_z_m, s.realtime_factor);
    EXPECT_LT(s.ate_rmse_m, 0.005 * path_length_m_ + 0.02);
    EXPECT_NEAR(s.est_path_length_m / s.gt_path_length_m, 1.0, 0.05);
    // The run directory holds the three outputs with their contracts.
    const std::string csv = slurp(dir_ + "/run_a/scans.csv");
    EXPECT_EQ(csv.rfind("stamp_s,status,points_in,points_down,effective,iterations,converged,dim,"
                        "gap_s,pre_ms,core_ms,match_ms,jacobian_ms,algebra_ms,map_points,",
                        0),
              0U);
    const std::string manifest = slurp(dir_ + "/run_a/manifest.json");
    for (const char* key : {"\"binary_hash\"", "\"config_hash\"", "\"input_hash\"", "\"layout\"",
                            "\"outcome\": \"ok\"", "\"ate_rmse_m\"", "\"scan_before_init\""}) {
        EXPECT_NE(manifest.find(key), std::string::npos) << key;
    }
    auto est = io::read_trajectory(dir_ + "/run_a/trajectory.tum", io::TrajectoryFormat::kTum);
    ASSERT_TRUE(est.ok()) << est.error();
    EXPECT_EQ(est->size(), s.scans_processed);
}

TEST_F(ReplayTest, SameInputSameBytes) {
    replay(dir_ + "/run_b", false);
    replay(dir_ + "/run_c", false);
    EXPECT_EQ(slurp(dir_ + "/run_b/trajectory.tum"), slurp(dir_ + "/run_c/trajectory.tum"));
    EXPECT_EQ(slurp(dir_ + "/run_b/scans.csv"), slurp(dir_ + "/run_c/scans.csv"));
    EXPECT_FALSE(slurp(dir_ + "/run_b/trajectory.tum").empty());
}

TEST_F(ReplayTest, EveryLayoutRunsTheSameBag) {
    auto config = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
    ASSERT_TRUE(config.ok());
    for (core::LayoutId id :
         {core::LayoutId::kFixG, core::LayoutId::kFixBa, core::LayoutId::kFixGBa}) {
        io::PlumbConfig c = *config;
        c.estimator.layout = id;
        auto source = io::BagSource::open(bag_, c);
        ASSERT_TRUE(source.ok());
        ReplayOptions opt;
        opt.out_dir = dir_ + "/layout_" + std::string(core::layout_name(id));
        opt.gt_path = gt_;
        opt.progress = false;
        auto r = run_replay(**source, c, opt);
        ASSERT_TRUE(r.ok()) << r.error();
        EXPECT_EQ(r->outcome, "ok");
        EXPECT_TRUE(r->has_eval);
        EXPECT_LT(r->ate_rmse_m, 0.005 * path_length_m_ + 0.02) << core::layout_name(id);
        EXPECT_NE(slurp(opt.out_dir + "/manifest.json")
                      .find("\"dim\": " + std::to_string(core::layout_dim(id))),
                  std::string::npos);
    }
}

// An independent reader (Debian's python3-rosbag, not librosbag-storage) sees in a bag that
// `plumb sim` wrote the same topics, counts and first/last values.
TEST_F(ReplayTest, PythonRosbagReadsWhatTheSimulatorWrote) {
    const std::string out = dir_ + "/crosscheck.json";
    const std::string cmd = std::string(PLUMB_PYTHON) + " " + PLUMB_SOURCE_DIR +
                            "/tests/io/rosbag_crosscheck.py " + bag_ + " > " + out;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    auto json = parse_json(slurp(out));
    ASSERT_TRUE(json.ok()) << json.error();
    const JsonValue* topics = json->find("topics");
    ASSERT_NE(topics, nullptr);
    const JsonValue* cloud = topics->find("/velodyne_points");
    const JsonValue* imu = topics->find("/imu/data");
    const JsonValue* gt = topics->find("/ground_truth");
    ASSERT_TRUE(cloud != nullptr && imu != nullptr && gt != nullptr);
    EXPECT_EQ(cloud->find("type")->string, "sensor_msgs/PointCloud2");
    EXPECT_EQ(cloud->find("count")->number, 150.0);
    EXPECT_EQ(cloud->find("md5sum")->string, cloud->find("md5sum_from_definition")->string);
    // The simulator's IMU and ground truth: one sample every 5 ms over 15 s, both ends included.
    EXPECT_EQ(imu->find("count")->number, 3001.0);
    EXPECT_EQ(gt->find("count")->number, 3001.0);
    // First and last stamps agree with the TUM ground truth written next to the bag.
    auto tum = io::read_trajectory(gt_, io::TrajectoryFormat::kTum);
    ASSERT_TRUE(tum.ok());
    const double first_ns = gt->find("first")->find("time_ns")->number;
    const double last_ns = gt->find("last")->find("time_ns")->number;
    EXPECT_NEAR(first_ns * 1e-9, tum->front().stamp_s, 1e-6);
    EXPECT_NEAR(last_ns * 1e-9, tum->back().stamp_s, 1e-6);
    const JsonValue* pos = gt->find("last")->find("msg")->find("pose")->find("position");
    EXPECT_NEAR(pos->find("x")->number, tum->back().pos_m.x(), 1e-6);
    EXPECT_NEAR(pos->find("z")->number, tum->back().pos_m.z(), 1e-6);
}

// An IMU in g units is detected at initialisation, scaled, reported, and tracks as well.
TEST_F(ReplayTest, ImuInGUnitsIsDetectedAndScaled) {
    sim::SimSpec spec;
    spec.scene = sim::SceneKind::kHall;
    spec.motion = sim::MotionKind::kHandheld;
    spec.duration_s = 8.0;
    spec.seed = 4;
    spec.imu_g_units = true;
    const std::string bag = dir_ + "/g_units.bag";
    ASSERT_TRUE(simulate_to_bag(spec, bag).ok());
    auto config = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
    ASSERT_TRUE(config.ok());
    auto source = io::BagSource::open(bag, *config);
    ASSERT_TRUE(source.ok()) << source.error();
    ReplayOptions opt;
    opt.out_dir = dir_ + "/g_units";
    opt.gt_path = ground_truth_path(bag);
    opt.progress = false;
    auto r = run_replay(**source, *config, opt);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_TRUE(r->imu_g_units);
    EXPECT_DOUBLE_EQ(r->acc_scale, config->estimator.init.gravity_magnitude_mps2);
    ASSERT_TRUE(r->has_eval);
    EXPECT_LT(r->ate_rmse_m, 0.05);
    EXPECT_NE(slurp(opt.out_dir + "/manifest.json").find("\"g_units\": true"), std::string::npos);
}

TEST_F(ReplayTest, TruncatedBagIsAClearErrorNotACrash) {
    const std::string cut = dir_ + "/cut.bag";
    const std::string bytes = slurp(bag_);
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    auto config = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
    ASSERT_TRUE(config.ok());
    auto source = io::BagSource::open(cut, *config);
    ASSERT_FALSE(source.ok());
    EXPECT_NE(source.error().find("cut.bag"), std::string::npos) << source.error();
}

// The manifest's file hash: the same bytes give the same digits, and one changed, added or
// removed byte anywhere (word lanes, the byte tail, the length) gives other digits.
TEST(FileHash, SameBytesSameDigitsAnyChangeOtherDigits) {
    const fs::path dir =
        fs::temp_directory_path() / ("plumb_file_hash_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    auto write = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir / name, std::ios::binary) << bytes;
        return (dir / name).string();
    };
    std::string big((1 << 20) + 37, '\0');
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>((i * 131U) >> 3);
    const std::string h = file_hash(write("a", big));
    ASSERT_EQ(h.size(), 16U);
    EXPECT_EQ(file_hash(write("copy", big)), h);
    std::set<std::string> seen{h};
    for (const std::size_t at :
         {std::size_t{0}, std::size_t{9}, std::size_t{31}, std::size_t{1} << 20, big.size() - 1}) {
        std::string changed = big;
        changed[at] = static_cast<char>(changed[at] ^ 0x10);
        EXPECT_TRUE(seen.insert(file_hash(write("c" + std::to_string(at), changed))).second) << at;
    }
    EXPECT_TRUE(seen.insert(file_hash(write("longer", big + '\0'))).second);
    EXPECT_TRUE(seen.insert(file_hash(write("shorter", big.substr(0, big.size() - 1)))).second);
    // Zero bytes of two lengths differ only through the length.
    EXPECT_NE(file_hash(write("z32", std::string(32, '\0'))),
              file_hash(write("z64", std::string(64, '\0'))));
    EXPECT_EQ(file_hash(write("empty", "")).size(), 16U);
    EXPECT_EQ(file_hash((dir / "missing").string()), "");
    fs::remove_all(dir);
}

}  // namespace
}  // namespace plumb::bench
