#include "plumb/io/config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "common/config_expect.hpp"
#include "support/io_config_errors.hpp"

namespace plumb::io {
namespace {

using test::contains;

const test::ConfigErrorCheck expect_error("test.yaml");

// FAST-LIO2's own config files (its config/ folder), as its users would bring them.
const std::string kFastLioDir = std::string(PLUMB_SOURCE_DIR) + "/tests/io/data/fastlio/";

PlumbConfig load_ok(const std::string& path) {
    auto result = load_config(path);
    EXPECT_TRUE(result.ok()) << result.error();
    return result.ok() ? result.value() : PlumbConfig{};
}

PlumbConfig parse_ok(const std::string& yaml) {
    auto result = parse_config(yaml, "test.yaml");
    EXPECT_TRUE(result.ok()) << result.error();
    return result.ok() ? result.value() : PlumbConfig{};
}

TEST(Config, EmptyAndCommentOnlyTextIsTheDefaultConfig) {
    for (const char* text : {"", "# nothing here\n\n", "common:\npublish:\n"}) {
        const PlumbConfig c = parse_ok(text);
        const PlumbConfig d;
        EXPECT_EQ(c.source_file, "test.yaml");
        EXPECT_EQ(c.common.lid_topic, d.common.lid_topic);
        EXPECT_EQ(c.preprocess.scan_line, d.preprocess.scan_line);
        EXPECT_EQ(c.estimator.noise.acc_cov, d.estimator.noise.acc_cov);
        EXPECT_EQ(c.estimator.layout, core::LayoutId::kOnline);
        EXPECT_EQ(dump_config(c), dump_config(d));
    }
}

TEST(Config, UnknownKeyNamesPathLineAndKnownKeys) {
    expect_error("mapping:\n    acc_cov: 0.1\n    acc_covv: 1\n", "mapping.acc_covv", 3,
                 "known keys in 'mapping': ");
    expect_error("mapping:\n    acc_covv: 1\n", "mapping.acc_covv", 2, "gyr_cov");
    expect_error("estimator:\n  init:\n    windw_s: 1\n", "estimator.init.windw_s", 3, "window_s");
    expect_error("estimator:\n  lay_out: online\n", "estimator.lay_out", 2,
                 "subsections: init, map, update, proxy, initial_cov");
}

TEST(Config, UnknownSectionListsTheKnownOnes) {
    expect_error("common:\n  lid_topic: /a\nhelth:\n  enabled: true\n", "", 3,
                 "unknown section 'helth'; known sections: common, mapping, preprocess, "
                 "publish, pcd_save, estimator, smoother, health, dds, service, can");
    expect_error("ros:\n  domain: 0\n", "", 1, "point_filter_num");
}

TEST(Config, IntegersMayBeHexadecimal) {
    auto c = parse_config("preprocess:\n  scan_line: 0x20\n", "test");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->preprocess.scan_line, 32);
    expect_error("preprocess:\n  scan_line: 0x\n", "preprocess.scan_line", 2,
                 "expected an integer");
    expect_error("preprocess:\n  scan_line: 0x1G\n", "preprocess.scan_line", 2,
                 "expected an integer");
    expect_error("preprocess:\n  scan_line: 0x101\n", "preprocess.scan_line", 2,
                 "expected an integer in [1, 256]");
}

TEST(Config, WrongTypeNamesKeyLineAndExpectation) {
    expect_error("mapping:\n  acc_cov: abc\n", "mapping.acc_cov", 2,
                 "expected a number >= 0, got 'abc'");
    // Quoted numbers are strings, as they are to ROS parameters.
    expect_error("mapping:\n  acc_cov: \"0.1\"\n", "mapping.acc_cov", 2, "got string \"0.1\"");
    expect_error("mapping:\n  extrinsic_T: [0.1, 0.2]\n", "mapping.extrinsic_T", 2,
                 "expected a sequence of 3 numbers, got a sequence of 2");
    expect_error("mapping:\n  extrinsic_T: 0.1\n", "mapping.extrinsic_T", 2,
                 "expected a sequence of 3 numbers, got '0.1'");
    expect_error("preprocess:\n  scan_line: 16.5\n", "preprocess.scan_line", 2,
                 "expected an integer in [1, 256]");
    expect_error("estimator:\n  deskew_yaw_fallback: maybe\n", "estimator.deskew_yaw_fallback", 2,
                 "expected true or false");
    expect_error("estimator:\n  init: 3\n", "estimator.init", 2, "expected a section");
    expect_error("mapping:\n  acc_cov:\n", "mapping.acc_cov", 2, "got nothing");
    expect_error("- a\n- b\n", "", 1, "expected a mapping of sections");
    // FAST-LIO2's publish / pcd_save keys are unused but still type-checked.
    expect_error("publish:\n  scan_publish_en: 2\n", "publish.scan_publish_en", 2,
                 "expected true or false, got '2'");
    expect_error("pcd_save:\n  interval: -2\n", "pcd_save.interval", 2, "[-1, 1e+09]");
    expect_error("mapping:\n  cube_side_length: -5\n", "mapping.cube_side_length", 2, "> 0");
}

TEST(Config, BadElementOfAMultiLineSequenceReportsItsOwnLine) {
    expect_error(
        "mapping:\n  extrinsic_R: [1, 0, 0,\n                0, 1, 0,\n                0, x, 1]\n",
        "mapping.extrinsic_R", 4, "got 'x'");
}

TEST(Config, ExtrinsicRotationMustBeOrthonormalWithPositiveDeterminant) {
    expect_error("mapping:\n  extrinsic_R: [1.01, 0, 0, 0, 1, 0, 0, 0, 1]\n", "mapping.extrinsic_R",
                 2, "orthonormal within 1e-6");
    // A reflection is orthonormal but not a rotation.
    expect_error("mapping:\n  extrinsic_R: [1, 0, 0, 0, 1, 0, 0, 0, -1]\n", "mapping.extrinsic_R",
                 2, "det = -1");
    // Within tolerance passes and is kept as given.
    const PlumbConfig c = parse_ok("mapping:\n  extrinsic_R: [0, -1, 0, 1, 0, 0, 0, 0, 1]\n");
    EXPECT_EQ(c.estimator.R_imu_lidar(0, 1), -1.0);
    EXPECT_EQ(c.estimator.R_imu_lidar(1, 0), 1.0);
}

TEST(Config, OutOfRangeValuesAreRejected) {
    expect_error("mapping:\n  b_gyr_cov: -1e-4\n", "mapping.b_gyr_cov", 2,
                 "expected a number >= 0");
    expect_error("estimator:\n  layout: fix_gg\n", "estimator.layout", 2,
                 "expected one of online, fix_g, fix_ba, fix_g_ba, online_noext, fix_g_noext, "
                 "fix_ba_noext, fix_g_ba_noext, lidar_only, got 'fix_gg'");
    expect_error("preprocess:\n  scan_line: 0\n", "preprocess.scan_line", 2, "[1, 256]");
    expect_error("estimator:\n  map:\n    nearby: 5\n", "estimator.map.nearby", 3,
                 "expected 1, 7, 19 or 27, got '5'");
    expect_error("preprocess:\n  lidar_type: 6\n", "preprocess.lidar_type", 2, "5 (generic)");
    expect_error("preprocess:\n  timestamp_unit: 4\n", "preprocess.timestamp_unit", 2, "3 (ns)");
    expect_error("estimator:\n  initial_cov:\n    vel: 0\n", "estimator.initial_cov.vel", 3,
                 "expected a number > 0");
    expect_error("mapping:\n  fov_degree: 400\n", "mapping.fov_degree", 2, "(0, 360]");
    expect_error("mapping:\n  acc_cov: .nan\n", "mapping.acc_cov", 2, "expected a number");
    expect_error("common:\n  time_sync_en: true\n", "common.time_sync_en", 2,
                 "does not support FAST-LIO2's software time sync");
    expect_error("mapping:\n  acc_cov: 1\n  acc_cov: 2\n", "mapping.acc_cov", 3, "duplicate key");
}

TEST(Config, CrossFieldRulesBlameTheKeyWrittenLast) {
    expect_error("preprocess:\n  blind: 5\n  det_range: 4\n", "preprocess.det_range", 3,
                 "must exceed blind");
    expect_error("preprocess:\n  filter_size_surf: 0.0001\n", "preprocess.filter_size_surf", 2,
                 "expected 0 (no downsampling) or a leaf >= 0.001 m");
    expect_error("estimator:\n  proxy:\n    null_gravity: true\n", "estimator.proxy.null_gravity",
                 3, "needs estimator.proxy.enabled: true");
    expect_error("estimator:\n  layout: fix_g\n  proxy:\n    enabled: true\n",
                 "estimator.proxy.enabled", 4, "keeps the 23D online layout");
    expect_error("mapping:\n  extrinsic_est_en: true\nestimator:\n  layout: online_noext\n",
                 "estimator.layout", 4, "online_noext does not");
}

TEST(Config, SyntaxErrorGivesTheLine) {
    expect_error("mapping:\n    acc_cov: 0.1\n   gyr_cov: 0.1\n", "", 3, "YAML syntax error");
    expect_error("mapping: {acc_cov: 0.1\n", "", 2, "YAML syntax error");
}

TEST(Config, MissingFileNamesThePath) {
    const auto result = load_config("/nonexistent/dir/rig.yaml");
    ASSERT_FALSE(result.ok());
    EXPECT_TRUE(contains(result.error(), "'/nonexistent/dir/rig.yaml'"));
    EXPECT_TRUE(contains(result.error(), "No such file or directory"));
}

TEST(Config, FastLioAliasesAndPlumbKeysShareFieldsPlumbWins) {
    PlumbConfig c = parse_ok(
        "filter_size_surf: 0.3\npoint_filter_num: 3\nmax_iteration: 4\n"
        "filter_size_map: 0.4\ncube_side_length: 1000\n");
    EXPECT_DOUBLE_EQ(c.preprocess.filter_size_surf_m, 0.3);
    EXPECT_EQ(c.preprocess.point_filter_num, 3);
    EXPECT_EQ(c.estimator.update.max_iteration, 4);
    EXPECT_DOUBLE_EQ(c.estimator.map.filter_size_map_m, 0.4);
    // The same keys under mapping, and plumb's own spelling overriding both, wherever written.
    c = parse_ok(
        "preprocess:\n  filter_size_surf: 0.25\n  det_range: 80\nmapping:\n"
        "  filter_size_surf: 0.35\n  det_range: 450\nfilter_size_surf: 0.3\n");
    EXPECT_DOUBLE_EQ(c.preprocess.filter_size_surf_m, 0.25);
    EXPECT_DOUBLE_EQ(c.preprocess.det_range_m, 80.0);
    c = parse_ok("mapping:\n  filter_size_surf: 0.35\n  det_range: 450\nfilter_size_surf: 0.3\n");
    EXPECT_DOUBLE_EQ(c.preprocess.filter_size_surf_m, 0.35);
    EXPECT_DOUBLE_EQ(c.preprocess.det_range_m, 450.0);
    // Derived: the yaw fallback's sweep length.
    c = parse_ok("preprocess:\n  scan_rate: 20\n");
    EXPECT_DOUBLE_EQ(c.estimator.scan_period_s, 0.05);
}

struct Rig {
    const char* file;
    const char* lid_topic;
    const char* imu_topic;
    LidarType type;
    int rings;
    TimeUnit unit;
    double blind_m;
    double det_range_m;
    Eigen::Vector3d t_imu_lidar;
    double R_imu_lidar[9];
};

// The simulated rigs' table (task brief; the simulator uses the same numbers).
const Rig kRigs[] = {
    {"vlp16.yaml",
     "/velodyne_points",
     "/imu/data",
     LidarType::kVelodyne,
     16,
     TimeUnit::kSecond,
     0.5,
     100.0,
     Eigen::Vector3d(0.25, -0.05, 0.18),
     {0.999048360743, -0.035350753780, -0.025547937370, 0.034887537517, 0.999222671095,
      -0.018355198084, 0.026176948308, 0.017446425933, 0.999505072323}},
    {"os1-64.yaml",
     "/os_cloud_node/points",
     "/imu/data",
     LidarType::kOuster,
     64,
     TimeUnit::kNanosecond,
     0.8,
     120.0,
     Eigen::Vector3d(0.02, 0.01, 0.25),
     {-1, 0, 0, 0, -1, 0, 0, 0, 1}},
    {"avia.yaml",
     "/livox/lidar",
     "/livox/imu",
     LidarType::kLivox,
     6,
     TimeUnit::kNanosecond,
     1.0,
     190.0,
     Eigen::Vector3d(0.04165, 0.02326, -0.0284),
     {0.998477438639, -0.017452406437, -0.052327985223, 0.017428488521, 0.999847695156,
      -0.000913388380, 0.052335956243, 0.0, 0.998629534755}},
};

// The fields a rig table row fixes, checked on a loaded config.
void expect_rig(const PlumbConfig& c, const Rig& rig) {
    EXPECT_EQ(c.common.lid_topic, rig.lid_topic);
    EXPECT_EQ(c.common.imu_topic, rig.imu_topic);
    EXPECT_EQ(c.preprocess.lidar_type, rig.type);
    EXPECT_EQ(c.preprocess.scan_line, rig.rings);
    EXPECT_EQ(c.preprocess.timestamp_unit, rig.unit);
    EXPECT_DOUBLE_EQ(c.preprocess.scan_rate_hz, 10.0);
    EXPECT_DOUBLE_EQ(c.preprocess.blind_m, rig.blind_m);
    EXPECT_DOUBLE_EQ(c.preprocess.det_range_m, rig.det_range_m);
    EXPECT_LE((c.estimator.t_imu_lidar_m - rig.t_imu_lidar).cwiseAbs().maxCoeff(), 1e-9);
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(c.estimator.R_imu_lidar(r, k), rig.R_imu_lidar[3 * r + k], 1e-9)
                << "R(" << r << "," << k << ")";
        }
    }
}

TEST(Config, ShippedRigFilesLoadAndMatchTheRigTable) {
    for (const Rig& rig : kRigs) {
        SCOPED_TRACE(rig.file);
        const std::string path = std::string(PLUMB_SOURCE_DIR) + "/config/" + rig.file;
        const PlumbConfig c = load_ok(path);
        EXPECT_EQ(c.source_file, path);
        EXPECT_EQ(c.common.gt_topic, "/ground_truth");
        EXPECT_EQ(c.estimator.layout, core::LayoutId::kOnline);
        expect_rig(c, rig);
    }
}

// FAST-LIO2's own files (config/velodyne.yaml, ouster64.yaml, avia.yaml), as its users bring
// them. ouster64.yaml writes its publish switches as 0/1; avia.yaml sets no timestamp_unit.
const Rig kFastLioFiles[] = {
    {"velodyne.yaml",
     "/velodyne_points",
     "/imu/data",
     LidarType::kVelodyne,
     32,
     TimeUnit::kMicrosecond,
     2.0,
     100.0,
     Eigen::Vector3d(0, 0, 0.28),
     {1, 0, 0, 0, 1, 0, 0, 0, 1}},
    {"ouster64.yaml",
     "/os_cloud_node/points",
     "/os_cloud_node/imu",
     LidarType::kOuster,
     64,
     TimeUnit::kNanosecond,
     4.0,
     150.0,
     Eigen::Vector3d::Zero(),
     {1, 0, 0, 0, 1, 0, 0, 0, 1}},
    {"avia.yaml",
     "/livox/lidar",
     "/livox/imu",
     LidarType::kLivox,
     6,
     TimeUnit::kSecond,
     4.0,
     450.0,
     Eigen::Vector3d(0.04165, 0.02326, -0.0284),
     {1, 0, 0, 0, 1, 0, 0, 0, 1}},
};

TEST(Config, FastLioFilesMapToFields) {
    for (const Rig& rig : kFastLioFiles) {
        SCOPED_TRACE(rig.file);
        const PlumbConfig c = load_ok(kFastLioDir + rig.file);
        expect_rig(c, rig);
        EXPECT_EQ(c.common.time_offset_lidar_to_imu_s, 0.0);
        EXPECT_DOUBLE_EQ(c.estimator.noise.acc_cov, 0.1);
        EXPECT_DOUBLE_EQ(c.estimator.noise.gyr_cov, 0.1);
        EXPECT_DOUBLE_EQ(c.estimator.noise.b_acc_cov, 1e-4);
        EXPECT_DOUBLE_EQ(c.estimator.noise.b_gyr_cov, 1e-4);
        EXPECT_FALSE(c.estimator.update.estimate_extrinsic);
    }
}

// The demo's config is the VLP-16 rig's: sim.yaml includes vlp16.yaml and changes nothing.
TEST(Config, ShippedSimConfigIsTheVlp16Rig) {
    const std::string dir = std::string(PLUMB_SOURCE_DIR) + "/config/";
    EXPECT_EQ(dump_config(load_ok(dir + "sim.yaml")), dump_config(load_ok(dir + "vlp16.yaml")));
}

// Every value line of the replay configs and of the files they include carries a comment.
TEST(Config, ShippedRigFilesCommentEveryValueLine) {
    const std::string dir = std::string(PLUMB_SOURCE_DIR) + "/config/";
    int value_lines = 0;
    for (const char* file :
         {"vlp16.yaml", "sim.yaml", "os1-64.yaml", "avia.yaml", "base/estimator.yaml",
          "rigs/vlp16.yaml", "rigs/os1-64.yaml", "rigs/avia.yaml"}) {
        SCOPED_TRACE(file);
        std::ifstream in(dir + file);
        ASSERT_TRUE(in.good());
        std::string line;
        int number = 0;
        while (std::getline(in, line)) {
            ++number;
            const auto first = line.find_first_not_of(' ');
            if (first == std::string::npos || line[first] == '#') continue;
            const std::string body = line.substr(0, line.find('#'));
            const auto last = body.find_last_not_of(' ');
            // A section header ("mapping:") carries no value; every other line does.
            if (body[last] == ':' && body.find(':') == last) continue;
            ++value_lines;
            EXPECT_NE(line.find('#'), std::string::npos) << "line " << number << ": " << line;
        }
    }
    EXPECT_GT(value_lines, 80);
}

TEST(Config, DumpRoundTripsEveryCanonicalKey) {
    const PlumbConfig d;
    const std::string text = dump_config(d);
    PlumbConfig back = parse_ok(text);
    EXPECT_EQ(dump_config(back), text);

    // Non-default values in every kind of field survive the round trip bit-exactly.
    PlumbConfig c = parse_ok(
        "common:\n  lid_topic: /points\n  time_offset_lidar_to_imu: -0.0123456789\n"
        "preprocess:\n  lidar_type: 4\n  timestamp_unit: 1\n  time_field: timestamp\n"
        "  time_absolute: true\n"
        "mapping:\n  acc_cov: 0.123456789012345\n  extrinsic_est_en: true\n"
        "  extrinsic_T: [0.1, -0.2, 0.3]\n  extrinsic_R: [-1, 0, 0, 0, -1, 0, 0, 0, 1]\n"
        "estimator:\n  layout: fix_g\n  bias_acc0: [0.04, -0.06, 0.05]\n"
        "  max_scan_points: 12345\n  map:\n    nearby: 19\n    capacity_voxels: 777\n"
        "  initial_cov:\n    gravity: 3.3e-7\n");
    back = parse_ok(dump_config(c));
    EXPECT_EQ(dump_config(back), dump_config(c));
    EXPECT_EQ(back.common.lid_topic, "/points");
    EXPECT_EQ(back.common.time_offset_lidar_to_imu_s, -0.0123456789);
    EXPECT_EQ(back.preprocess.lidar_type, LidarType::kHesai);
    EXPECT_EQ(back.preprocess.timestamp_unit, TimeUnit::kMillisecond);
    EXPECT_EQ(back.preprocess.time_field, "timestamp");
    EXPECT_TRUE(back.preprocess.time_absolute);
    EXPECT_EQ(back.estimator.noise.acc_cov, 0.123456789012345);
    EXPECT_TRUE(back.estimator.update.estimate_extrinsic);
    EXPECT_EQ(back.estimator.t_imu_lidar_m, Eigen::Vector3d(0.1, -0.2, 0.3));
    EXPECT_EQ(back.estimator.R_imu_lidar(0, 0), -1.0);
    EXPECT_EQ(back.estimator.layout, core::LayoutId::kFixG);
    EXPECT_EQ(back.estimator.bias_acc0_mps2, Eigen::Vector3d(0.04, -0.06, 0.05));
    EXPECT_EQ(back.estimator.max_scan_points, 12345U);
    EXPECT_EQ(back.estimator.map.nearby, 19);
    EXPECT_EQ(back.estimator.map.capacity_voxels, 777U);
    EXPECT_EQ(back.estimator.init_gravity_cov, 3.3e-7);
}

// Issue 6: the direction factor, its AHRS, the initial-state perturbations and the IMU
// weighting, under the key names the study's campaign files use.
TEST(Config, StudyEstimatorKeysDefaultsValuesAndErrors) {
    const PlumbConfig d = parse_ok("");
    const core::EstimatorConfig& e = d.estimator;
    EXPECT_FALSE(e.direction_factor.enabled);
    EXPECT_EQ(e.direction_factor.sigma_deg, 2.0);
    EXPECT_EQ(e.ahrs.source, "auto");
    EXPECT_EQ(e.ahrs.gain_per_s, 0.1);
    EXPECT_EQ(e.ahrs.acc_gate_mps2, 0.3);
    EXPECT_EQ(e.init.gravity_error_deg, 0.0);
    EXPECT_EQ(e.init.gravity_error_axis, Eigen::Vector3d::UnitX());
    EXPECT_FALSE(e.init.coupled_bias_acc);
    EXPECT_EQ(e.imu_noise_scale, 1.0);
    EXPECT_EQ(e.bias_walk_scale, 1.0);

    const PlumbConfig c = parse_ok(
        "estimator:\n"
        "  direction_factor:\n    enabled: true\n    sigma_deg: 0.5\n"
        "  ahrs:\n    source: complementary\n    gain: 0.25\n    acc_gate_mps2: 0.5\n"
        "  init:\n    gravity_error_deg: -2\n    gravity_error_axis: [0, 3, 0]\n"
        "    coupled_bias_acc: true\n"
        "  noise:\n    imu_scale: 0.01\n    bias_walk_scale: 10\n");
    const core::EstimatorConfig& v = c.estimator;
    EXPECT_TRUE(v.direction_factor.enabled);
    EXPECT_EQ(v.direction_factor.sigma_deg, 0.5);
    EXPECT_EQ(v.ahrs.source, "complementary");
    EXPECT_EQ(v.ahrs.gain_per_s, 0.25);
    EXPECT_EQ(v.ahrs.acc_gate_mps2, 0.5);
    EXPECT_EQ(v.init.gravity_error_deg, -2.0);
    EXPECT_EQ(v.init.gravity_error_axis, Eigen::Vector3d(0.0, 3.0, 0.0));  // the core normalises
    EXPECT_TRUE(v.init.coupled_bias_acc);
    EXPECT_EQ(v.imu_noise_scale, 0.01);
    EXPECT_EQ(v.bias_walk_scale, 10.0);
    // Every one of them survives dump_config bit-exactly.
    const PlumbConfig back = parse_ok(dump_config(c));
    EXPECT_EQ(dump_config(back), dump_config(c));
    EXPECT_EQ(back.estimator.ahrs.source, "complementary");
    EXPECT_EQ(back.estimator.init.gravity_error_axis, Eigen::Vector3d(0.0, 3.0, 0.0));
    EXPECT_EQ(back.estimator.imu_noise_scale, 0.01);
    EXPECT_TRUE(contains(dump_config(c), "direction_factor:"));
    // --set, as campaign files drive it.
    const auto set =
        parse_config("", "test.yaml",
                     {"estimator.direction_factor.enabled=true",
                      "estimator.direction_factor.sigma_deg=5", "estimator.ahrs.source=message"});
    ASSERT_TRUE(set.ok()) << set.error();
    EXPECT_TRUE(set->estimator.direction_factor.enabled);
    EXPECT_EQ(set->estimator.direction_factor.sigma_deg, 5.0);
    EXPECT_EQ(set->estimator.ahrs.source, "message");

    expect_error("estimator:\n  ahrs:\n    source: madgwick\n", "estimator.ahrs.source", 3,
                 "expected one of auto,message,complementary, got 'madgwick'");
    expect_error("estimator:\n  direction_factor:\n    sigma_deg: 0\n",
                 "estimator.direction_factor.sigma_deg", 3, "expected a number in (0, 90]");
    expect_error("estimator:\n  direction_factor:\n    enabled: maybe\n",
                 "estimator.direction_factor.enabled", 3, "true or false");
    expect_error("estimator:\n  ahrs:\n    gain: -1\n", "estimator.ahrs.gain", 3, "[0, 1000]");
    expect_error("estimator:\n  ahrs:\n    acc_gate_mps2: -0.1\n", "estimator.ahrs.acc_gate_mps2",
                 3, "expected a number >= 0");
    expect_error("estimator:\n  init:\n    gravity_error_deg: 120\n",
                 "estimator.init.gravity_error_deg", 3, "[-90, 90]");
    expect_error("estimator:\n  init:\n    gravity_error_axis: [1, 0]\n",
                 "estimator.init.gravity_error_axis", 3, "a sequence of 3 numbers");
    expect_error("estimator:\n  noise:\n    imu_scale: 0\n", "estimator.noise.imu_scale", 3,
                 "(0, 1e+06]");
    expect_error("estimator:\n  noise:\n    bias_walk_scale: -2\n",
                 "estimator.noise.bias_walk_scale", 3, "(0, 1e+06]");
    // Cross checks: a zero axis, and a vertical one while the world is gravity-aligned.
    expect_error("estimator:\n  init:\n    gravity_error_axis: [0, 0, 0]\n",
                 "estimator.init.gravity_error_axis", 3, "must not be zero");
    expect_error(
        "estimator:\n  init:\n    gravity_error_axis: [0, 0, 1]\n    gravity_error_deg: 1\n",
        "estimator.init.gravity_error_deg", 4, "the tilt axis is vertical");
    parse_ok("estimator:\n  init:\n    gravity_error_axis: [0, 0, 1]\n");  // no tilt: harmless
    parse_ok(
        "estimator:\n  init:\n    gravity_aligned_world: false\n"
        "    gravity_error_axis: [0, 0, 1]\n    gravity_error_deg: 1\n");  // axis picked at run
                                                                           // time
}

// The IMU-free layout and an empty IMU topic go together; either alone is refused, saying which
// key to set.
TEST(Config, LidarOnlyAndTheImuTopicGoTogether) {
    const PlumbConfig c = parse_ok(
        "common:\n  imu_topic: \"\"\nestimator:\n  layout: lidar_only\n"
        "  motion_prior:\n    acc_psd: 2.5\n  yaw_fallback:\n    fixed_start: true\n"
        "    start_deg: 90\n    deskew: false\n");
    EXPECT_EQ(c.estimator.layout, core::LayoutId::kLidarOnly);
    EXPECT_EQ(c.common.imu_topic, "");
    EXPECT_EQ(c.estimator.motion_prior.acc_psd, 2.5);
    EXPECT_TRUE(c.estimator.yaw_fallback.fixed_start);
    EXPECT_EQ(c.estimator.yaw_fallback.start_deg, 90.0);
    EXPECT_FALSE(c.estimator.yaw_fallback.deskew);
    EXPECT_TRUE(c.estimator.yaw_fallback.clockwise);

    auto with_imu = parse_config("estimator:\n  layout: lidar_only\n", "test.yaml");
    ASSERT_FALSE(with_imu.ok());
    EXPECT_TRUE(contains(with_imu.error(), "lidar_only reads no IMU; set common.imu_topic"))
        << with_imu.error();
    auto no_imu = parse_config("common:\n  imu_topic: \"\"\n", "test.yaml");
    ASSERT_FALSE(no_imu.ok());
    EXPECT_TRUE(contains(no_imu.error(), "layout online needs an IMU topic")) << no_imu.error();
    auto factor = parse_config(
        "common:\n  imu_topic: \"\"\nestimator:\n  layout: lidar_only\n"
        "  direction_factor:\n    enabled: true\n",
        "test.yaml");
    ASSERT_FALSE(factor.ok());
    EXPECT_TRUE(contains(factor.error(), "uses no IMU")) << factor.error();
}

TEST(Config, KeyListingCoversTheSchema) {
    const auto keys = config_keys();
    bool found_acc = false;
    bool found_cube = false;
    for (const auto& k : keys) {
        if (k.path == "mapping.acc_cov") {
            found_acc = true;
            EXPECT_EQ(k.expected, "a number >= 0");
        }
        if (k.path == "cube_side_length") {
            found_cube = true;
            EXPECT_TRUE(contains(k.note, "unused"));
        }
    }
    EXPECT_TRUE(found_acc);
    EXPECT_TRUE(found_cube);
}

}  // namespace
}  // namespace plumb::io

namespace plumb::io {
namespace {

// The keys that read real recordings: per-point time layout, scan stamp and stamp sources.
TEST(Config, RealRecordingKeysAreValidated) {
    const PlumbConfig c = parse_ok(
        "common:\n  lid_stamp: record_time\n  imu_stamp: header\n"
        "  time_offset_lidar_to_imu: -338524.908\n"
        "preprocess:\n  time_field: time_sec\n  time_field_nsec: time_nsec\n"
        "  scan_stamp: last_point\n");
    EXPECT_EQ(c.common.lid_stamp_source(), StampSource::kRecordTime);
    EXPECT_EQ(c.common.imu_stamp_source(), StampSource::kHeader);
    EXPECT_EQ(c.common.time_offset_lidar_to_imu_s, -338524.908);
    EXPECT_EQ(c.preprocess.time_field_nsec, "time_nsec");
    EXPECT_EQ(c.preprocess.scan_stamp_convention(), ScanStamp::kLastPoint);
    // Defaults: header stamps, auto.
    const PlumbConfig d = parse_ok("");
    EXPECT_EQ(d.common.lid_stamp_source(), StampSource::kHeader);
    EXPECT_EQ(d.common.imu_stamp_source(), StampSource::kHeader);
    EXPECT_EQ(d.preprocess.scan_stamp_convention(), ScanStamp::kAuto);

    expect_error("common:\n  lid_stamp: bag\n", "common.lid_stamp", 2,
                 "expected one of header,record_time, got 'bag'");
    expect_error("preprocess:\n  scan_stamp: end\n", "preprocess.scan_stamp", 2,
                 "expected one of auto,first_point,last_point,absolute");
    expect_error("preprocess:\n  time_field_nsec: time_nsec\n", "preprocess.time_field_nsec", 2,
                 "needs preprocess.time_field too");
    expect_error("common:\n  time_offset_lidar_to_imu: 2e7\n", "common.time_offset_lidar_to_imu", 2,
                 "[-1e+07, 1e+07]");
    // They round-trip through dump_config.
    const auto back = parse_config(dump_config(c), "dump");
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(back->common.lid_stamp, "record_time");
    EXPECT_EQ(back->preprocess.scan_stamp, "last_point");
    EXPECT_EQ(back->preprocess.time_field_nsec, "time_nsec");
}

}  // namespace
}  // namespace plumb::io
