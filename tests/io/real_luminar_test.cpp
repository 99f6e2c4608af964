// Five real Luminar scans (../shared/testdata/real/luminar, embarktrucks/embag test data): per-
// point time as two integer fields time_sec/time_nsec and the header stamped at the LAST point.
// The bag has no IMU, so BagSource (which needs one) refuses it, and replay cannot run it in an
// IMU layout; the scans are read with BagReader, decoded through the detected layout,
// preprocessed, deskewed with a constant-velocity motion and registered scan to scan with
// core's point-to-plane normal equations. The bag's pose topic is a simulator's, not ground
// truth: the test asks for finite, smooth motion and well-fitting registrations.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "plumb/core/point_to_plane.hpp"
#include "plumb/core/so3.hpp"
#include "plumb/core/voxel_map.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/decode.hpp"
#include "plumb/io/preprocess.hpp"

namespace plumb::io {
namespace {

const std::string kBag = std::string(PLUMB_SHARED_TESTDATA) + "/real/luminar/luminar_5scans.bag";
constexpr const char* kTopic = "/luminar_pointcloud";

// A rigid motion: p_a = R p_b + t.
struct Motion {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

class RealLuminar : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!std::ifstream(kBag).good()) {
            GTEST_SKIP() << "Luminar bag not found at " << kBag
                         << " (../shared/testdata is absent)";
        }
        auto reader = BagReader::open(kBag);
        ASSERT_TRUE(reader.ok()) << reader.error();
        cfg_.common.lid_topic = kTopic;
        cfg_.preprocess.lidar_type = LidarType::kGeneric;  // nothing configured for time
        cfg_.preprocess.blind_m = 2.0;
        cfg_.preprocess.point_filter_num = 1;
        cfg_.preprocess.filter_size_surf_m = 0.5;
        cfg_.preprocess.det_range_m = 150.0;
        Preprocessor pre(cfg_.preprocess, 100000);
        PointCloud2Msg cloud;
        const Status st = reader->visit({kTopic}, [&](const BagMessage& m) {
            EXPECT_TRUE(m.to_pointcloud2(&cloud));
            header_stamps_s_.push_back(cloud.header.stamp_s());
            core::Scan raw;
            PointTimeLayout layout;
            EXPECT_TRUE(
                decode_pointcloud2(cloud, cfg_.preprocess, kTopic, &raw, &diag_, false, &layout));
            layouts_.push_back(layout);
            raw_.push_back(raw);
            core::Scan down;
            pre.run(raw, &down);
            scans_.push_back(down);
            return true;
        });
        ASSERT_TRUE(st.ok()) << st.error();
        ASSERT_EQ(scans_.size(), 5U);
    }

    PlumbConfig cfg_;
    Diagnostics diag_;
    std::vector<double> header_stamps_s_;
    std::vector<PointTimeLayout> layouts_;
    std::vector<core::Scan> raw_;
    std::vector<core::Scan> scans_;
};

TEST_F(RealLuminar, TheBagHasNoImuSoBagSourceSaysSo) {
    PlumbConfig cfg;
    cfg.common.lid_topic = kTopic;
    auto source = BagSource::open(kBag, cfg);
    ASSERT_FALSE(source.ok());
    EXPECT_NE(source.error().find("IMU topic '/imu/data' (common.imu_topic) is not in the bag"),
              std::string::npos)
        << source.error();
    EXPECT_EQ(source.error().find("sensor_msgs/Imu"), std::string::npos);  // none of its topics
}

TEST_F(RealLuminar, SplitTimeFieldsAreDetectedAndTheScanStartsAtItsFirstPoint) {
    EXPECT_EQ(diag_.total(), 0U);
    const std::string line = describe_point_time(layouts_[0], cfg_.preprocess);
    std::printf("Luminar: %s\n", line.c_str());
    for (std::size_t k = 0; k < raw_.size(); ++k) {
        const PointTimeLayout& l = layouts_[k];
        EXPECT_EQ(l.encoding, PointTimeEncoding::kSplit);
        EXPECT_EQ(l.field, "time_sec");
        EXPECT_EQ(l.nsec_field, "time_nsec");
        EXPECT_TRUE(l.detected);
        const core::Scan& s = raw_[k];
        EXPECT_GT(s.points.size(), 35000U);
        EXPECT_TRUE(s.has_point_time);
        // Each sweep spans about 88 ms and its header is stamped at its last point.
        EXPECT_NEAR(s.duration_s, 0.0877, 0.0005) << "scan " << k;
        EXPECT_NEAR(s.start_stamp_s + s.duration_s, header_stamps_s_[k], 1e-6) << "scan " << k;
        if (k > 0) EXPECT_NEAR(s.start_stamp_s - raw_[k - 1].start_stamp_s, 0.1, 0.002);
        std::printf(
            "Luminar scan %zu: %zu points, start %.6f s, %.2f ms, %zu after preprocessing\n", k,
            s.points.size(), s.start_stamp_s, s.duration_s * 1e3, scans_[k].points.size());
    }
}

// Points of `scan` moved to its end time under constant velocity: `step` is the motion over
// `period_s` (end of the previous scan to the end of this one, in this scan's end frame).
std::vector<Eigen::Vector3f> deskew_to_end(const core::Scan& scan, const Motion& step,
                                           double period_s) {
    const Eigen::Vector3d w = core::so3_log(step.R);
    std::vector<Eigen::Vector3f> out;
    out.reserve(scan.points.size());
    for (const auto& p : scan.points) {
        // The pose at the point's time relative to the end: back by a fraction of the step.
        const double f = (scan.duration_s - static_cast<double>(p.time_s)) / period_s;
        const Eigen::Matrix3d R = core::so3_exp(-f * w);
        const Eigen::Vector3d t = -f * step.t;
        const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
        out.push_back((R * q + t).cast<float>());
    }
    return out;
}

struct Registration {
    Motion motion;  // target end frame <- source end frame
    int effective = 0;
    double rms_m = 0.0;
};

// Point-to-plane Gauss-Newton of `source` onto the map of `target`, from `guess`, with core's
// PointToPlane (k-NN plane fit, FAST-LIO2's score) and a re-search at every iterate.
Registration register_scan(const std::vector<Eigen::Vector3f>& target,
                           const std::vector<Eigen::Vector3f>& source, const Motion& guess) {
    core::MapConfig map_cfg;
    map_cfg.voxel_size_m = 1.0;
    map_cfg.filter_size_map_m = 0.25;
    core::VoxelMap map(map_cfg);
    map.insert(target.data(), target.size());
    core::UpdateConfig up;
    core::PointToPlane matcher(up, source.size());
    core::NavState x;
    x.R_world_imu = guess.R;
    x.pos_world_m = guess.t;
    core::NormalEquations ne;
    for (int it = 0; it < 30; ++it) {
        matcher.search(x, source.data(), source.size(), map);
        matcher.accumulate(x, false, &ne);
        if (ne.effective < 100) break;
        const Eigen::Matrix<double, 6, 6> H = ne.hth.topLeftCorner<6, 6>();
        const Eigen::Matrix<double, 6, 1> dx = H.ldlt().solve(ne.htz.head<6>());
        x.pos_world_m += dx.head<3>();
        x.R_world_imu = x.R_world_imu * core::so3_exp(dx.tail<3>());
        if (dx.norm() < 1e-5) break;
    }
    matcher.search(x, source.data(), source.size(), map);
    matcher.accumulate(x, false, &ne);
    Registration r;
    r.motion.R = x.R_world_imu;
    r.motion.t = x.pos_world_m;
    r.effective = ne.effective;
    r.rms_m = ne.effective > 0 ? std::sqrt(ne.sum_sq_residual_m2 / ne.effective) : 0.0;
    return r;
}

TEST_F(RealLuminar, DeskewedScansRegisterWithFiniteSmoothMotion) {
    // Two passes: register without deskew to learn the motion, then deskew each scan with the
    // motion of its own step (the first scan with the second's) and register again.
    std::vector<Registration> steps(scans_.size());
    std::vector<double> periods_s(scans_.size(), 0.1);
    for (std::size_t k = 1; k < scans_.size(); ++k) {
        periods_s[k] = (scans_[k].start_stamp_s + scans_[k].duration_s) -
                       (scans_[k - 1].start_stamp_s + scans_[k - 1].duration_s);
    }
    std::vector<double> rms_without_deskew_m(scans_.size(), 0.0);
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<std::vector<Eigen::Vector3f>> points(scans_.size());
        for (std::size_t k = 0; k < scans_.size(); ++k) {
            const Motion step = pass == 0 ? Motion{} : steps[k == 0 ? 1 : k].motion;
            points[k] = deskew_to_end(scans_[k], step, periods_s[k == 0 ? 1 : k]);
        }
        for (std::size_t k = 1; k < scans_.size(); ++k) {
            // Constant velocity: the previous step (this step's own from the first pass).
            const Motion guess = k > 1 ? steps[k - 1].motion : steps[k].motion;
            steps[k] = register_scan(points[k - 1], points[k], guess);
            if (pass == 0) rms_without_deskew_m[k] = steps[k].rms_m;
        }
    }
    std::vector<Eigen::Vector3d> velocity_mps;
    for (std::size_t k = 1; k < scans_.size(); ++k) {
        const Registration& r = steps[k];
        const double angle_deg = core::so3_log(r.motion.R).norm() * 180.0 / M_PI;
        std::printf(
            "Luminar step %zu->%zu: translation (%.3f, %.3f, %.3f) m = %.3f m over %.4f s "
            "(%.2f m/s), rotation %.3f deg, %d effective points, residual rms %.3f m (%.3f m "
            "without deskew)\n",
            k - 1, k, r.motion.t.x(), r.motion.t.y(), r.motion.t.z(), r.motion.t.norm(),
            periods_s[k], r.motion.t.norm() / periods_s[k], angle_deg, r.effective, r.rms_m,
            rms_without_deskew_m[k]);
        EXPECT_TRUE(r.motion.t.allFinite() && r.motion.R.allFinite()) << "step " << k;
        EXPECT_GT(r.effective, 1000) << "step " << k;
        // Residuals of every point FAST-LIO2's score keeps (far points may sit up to ~1 m off a
        // plane fitted to 0.5 m voxels). Deskew barely changes them scan to scan: under constant
        // velocity both scans carry the same distortion.
        EXPECT_LT(r.rms_m, 0.2) << "step " << k;
        EXPECT_LT(std::abs(r.rms_m - rms_without_deskew_m[k]), 0.02) << "step " << k;
        EXPECT_LT(angle_deg, 5.0) << "step " << k;
        velocity_mps.push_back(r.motion.t / periods_s[k]);
    }
    // The deskew used the decoded per-point times: the earliest point of a sweep moves by the
    // share of the step that its 88 ms cover, the latest not at all.
    {
        const core::Scan& s3 = scans_[3];
        const std::vector<Eigen::Vector3f> d = deskew_to_end(s3, steps[3].motion, periods_s[3]);
        const Eigen::Vector3f first(s3.points.front().x_m, s3.points.front().y_m,
                                    s3.points.front().z_m);
        const Eigen::Vector3f last(s3.points.back().x_m, s3.points.back().y_m,
                                   s3.points.back().z_m);
        const double expected_m =
            steps[3].motion.t.norm() * (s3.duration_s - s3.points.front().time_s) / periods_s[3];
        std::printf(
            "Luminar deskew of scan 3: earliest point moved %.3f m (expected %.3f m), "
            "latest %.4f m\n",
            (d.front() - first).norm(), expected_m, (d.back() - last).norm());
        EXPECT_GT(expected_m, 1.5);
        EXPECT_NEAR((d.front() - first).norm(), expected_m, 0.05);
        EXPECT_LT((d.back() - last).norm(), 0.01);
    }
    // Smooth: the velocity changes by less than 1 m/s from one 0.1 s step to the next (10 m/s^2,
    // beyond any truck), and the motion is not zero.
    for (std::size_t k = 1; k < velocity_mps.size(); ++k) {
        EXPECT_LT((velocity_mps[k] - velocity_mps[k - 1]).norm(), 1.0) << "step " << k + 1;
    }
    EXPECT_GT(velocity_mps.front().norm(), 1.0);
}

}  // namespace
}  // namespace plumb::io
