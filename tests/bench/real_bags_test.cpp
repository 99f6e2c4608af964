// Replay on the real radar + ADIS16448 IMU bag (../shared/testdata/real/imu_static,
// christopherdoer/rio demo data): static initialisation from the IMU alone while the cloud topic
// is unusable (no per-point time, zero header stamps), and `plumb replay` as a new user runs it,
// one option at a time, each refusal naming the option that gets past it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "plumb/bench/replay.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/decode.hpp"
#include "support/bench_cli.hpp"
#include "support/temp_dir.hpp"

namespace plumb::bench {
namespace {

const std::string kBag =
    std::string(PLUMB_SHARED_TESTDATA) + "/real/imu_static/adis16448_radar.bag";
const std::string kConfig = std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml";

// The bag's topics in place of the VLP-16 rig's, as a user would first try it.
std::vector<std::string> bag_topics() {
    return {"common.lid_topic=/ti_mmwave/radar_scan_pcl", "common.imu_topic=/sensor_platform/imu",
            "common.gt_topic=\"\""};
}

class RealRadarBag : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!std::ifstream(kBag).good()) {
            GTEST_SKIP() << "real radar+IMU bag not found at " << kBag
                         << " (../shared/testdata is absent)";
        }
    }
};

// Expected over the first 10.0 s of IMU header time (the testdata README): mean acc
// (0.38994, -0.03760, 9.89047) m/s^2, |a| 9.8982, tilt 2.268 deg, mean gyro (-0.0011795,
// -0.0008079, -0.0076222) rad/s. The platform is static for 11.65 s.
TEST_F(RealRadarBag, StaticInitialisationFromTheImuAlone) {
    std::vector<std::string> overrides = bag_topics();
    overrides.push_back("estimator.init.window_s=10.0");
    auto config = io::load_config(kConfig, overrides);
    ASSERT_TRUE(config.ok()) << config.error();
    auto source = io::BagSource::open(kBag, *config);
    ASSERT_TRUE(source.ok()) << source.error();
    plumb::test::TempDir dir("real_radar_init");
    ReplayOptions opt;
    opt.input_path = kBag;
    opt.out_dir = dir / "run";
    opt.progress = false;
    opt.timing = false;
    auto result = run_replay(**source, *config, opt);
    ASSERT_TRUE(result.ok()) << result.error();
    const ReplaySummary& s = *result;
    // The clouds are unusable: none has a per-point time field (nor a usable stamp).
    EXPECT_EQ(s.rejections.at(io::kCloudMissingTimeField), 412U);
    EXPECT_EQ(s.scans_processed, 0U);
    EXPECT_EQ(s.imu_events, 8270U);
    // The initialiser still reports, from the IMU alone.
    ASSERT_TRUE(s.init_ready);
    EXPECT_FALSE(s.init_gave_up);
    EXPECT_EQ(s.init_moving_windows, 0);
    EXPECT_FALSE(s.imu_g_units);  // |a| 9.898 is m/s^2, not g
    EXPECT_EQ(s.acc_scale, 1.0);
    EXPECT_NEAR(s.init_samples, 2048, 2);
    EXPECT_NEAR(s.init_tilt_deg, 2.268, 0.05);
    EXPECT_NEAR(s.init_acc_norm_mps2, 9.8982, 2e-3);
    EXPECT_NEAR(s.init_mean_gyr_radps[0], -0.0011795, 1e-4);
    EXPECT_NEAR(s.init_mean_gyr_radps[1], -0.0008079, 1e-4);
    EXPECT_NEAR(s.init_mean_gyr_radps[2], -0.0076222, 1e-4);
    std::printf(
        "ADIS16448 static init: %d samples, |a| %.4f m/s^2, tilt %.3f deg, gyro bias "
        "(%.7f, %.7f, %.7f) rad/s, g units %d\n",
        s.init_samples, s.init_acc_norm_mps2, s.init_tilt_deg, s.init_mean_gyr_radps[0],
        s.init_mean_gyr_radps[1], s.init_mean_gyr_radps[2], s.imu_g_units ? 1 : 0);
    // The manifest carries the same numbers.
    std::ifstream manifest(dir / "run/manifest.json");
    const std::string text((std::istreambuf_iterator<char>(manifest)),
                           std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("\"tilt_deg\""), std::string::npos);
    EXPECT_NE(text.find("\"mean_gyr_radps\""), std::string::npos);
}

// `plumb replay` with --set options added one at a time, as the previous refusal says.
TEST_F(RealRadarBag, ReplayAsANewUserGetsPastTheStampProblems) {
    plumb::test::TempDir dir("real_radar_cli");
    auto replay = [&](const std::string& run, const std::vector<std::string>& extra) {
        std::vector<std::string> args = {"replay", kBag,      "--config",      kConfig,
                                         "--out",  dir / run, "--no-progress", "--no-timing"};
        std::vector<std::string> sets = bag_topics();
        sets.insert(sets.end(), extra.begin(), extra.end());
        for (const auto& s : sets) {
            args.push_back("--set");
            args.push_back(s);
        }
        return test::run_plumb(args);
    };
    auto line_with = [](const std::string& out, const std::string& needle) {
        const std::size_t at = out.find(needle);
        if (at == std::string::npos) return std::string();
        const std::size_t begin = out.rfind('\n', at) + 1;
        return out.substr(begin, out.find('\n', at) - begin);
    };

    // 1. No per-point time field: the message says how to accept scans without deskew.
    const test::CliRun r1 = replay("r1", {});
    EXPECT_EQ(r1.rc, 1) << r1.err;
    EXPECT_NE(r1.out.find("rejected               cloud_missing_time_field: 412"),
              std::string::npos)
        << r1.out;
    EXPECT_NE(r1.out.find("set preprocess.time_field, or estimator.deskew_yaw_fallback"),
              std::string::npos);

    // 2. Zero header stamps: the first error names common.lid_stamp: record_time.
    const test::CliRun r2 = replay("r2", {"estimator.deskew_yaw_fallback=true"});
    EXPECT_NE(r2.out.find("lidar_time_not_increasing: 411"), std::string::npos) << r2.out;
    const std::string zero = line_with(r2.out, "first: lidar_time_not_increasing");
    EXPECT_NE(zero.find("the header stamps are zero"), std::string::npos) << zero;
    EXPECT_NE(zero.find("set common.lid_stamp: record_time"), std::string::npos) << zero;

    // 3. Record-time scan stamps against the IMU's own clock: the gross offset is named.
    const test::CliRun r3 =
        replay("r3", {"estimator.deskew_yaw_fallback=true", "common.lid_stamp=record_time"});
    EXPECT_NE(r3.out.find("lidar_imu_clock_offset: 412"), std::string::npos) << r3.out;
    const std::string offset = line_with(r3.out, "first: lidar_imu_clock_offset");
    EXPECT_NE(offset.find("the LiDAR clock is 338524.9"), std::string::npos) << offset;
    EXPECT_NE(offset.find("ahead of the IMU clock"), std::string::npos) << offset;
    EXPECT_NE(offset.find("set common.time_offset_lidar_to_imu: -338524.9"), std::string::npos)
        << offset;
    EXPECT_NE(r3.out.find("outcome                no_scans"), std::string::npos);

    // 4. Either fix gets the scans to the estimator; a 43-point radar scan is then too sparse
    // for point-to-plane matching (11 points after preprocessing), so nothing is corrected and
    // the correction-gap check resets the filter: outcome R.
    for (const std::vector<std::string>& fix :
         {std::vector<std::string>{"common.time_offset_lidar_to_imu=-338524.908"},
          std::vector<std::string>{"common.imu_stamp=record_time"}}) {
        std::vector<std::string> opts = {"estimator.deskew_yaw_fallback=true",
                                         "common.lid_stamp=record_time"};
        opts.insert(opts.end(), fix.begin(), fix.end());
        const test::CliRun r4 = replay("r4", opts);
        EXPECT_EQ(r4.rc, 0) << r4.out << r4.err;
        EXPECT_EQ(r4.out.find("lidar_imu_clock_offset"), std::string::npos) << r4.out;
        EXPECT_EQ(r4.out.find("lidar_time_not_increasing"), std::string::npos) << r4.out;
        EXPECT_NE(r4.out.find("events                 8270 imu, 412 scans"), std::string::npos)
            << r4.out;
        EXPECT_NE(r4.out.find("0 corrected"), std::string::npos) << r4.out;
        EXPECT_NE(r4.out.find("outcome                R"), std::string::npos) << r4.out;
        std::printf("radar bag with %s: %s\n", fix[0].c_str(),
                    line_with(r4.out, "processed").c_str());
    }
}

}  // namespace
}  // namespace plumb::bench
