// The registered cloud (service.cloud_every_n) from a running plumbd --demo, read back over DDS
// in the test's private network namespace: one cloud every N corrected scans, float32 x y z in
// the world frame, stamped like the pose of its scan; the points lie where the pose says the
// scanner saw them (in range once moved back into the LiDAR frame), and two clouds taken metres
// apart describe the same static scene in the world frame, which they do not in the LiDAR frame.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <map>
#include <mutex>
#include <regex>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "service/plumbd_process.hpp"

namespace {

using plumb::test::PlumbdProcess;
using plumb::test::ScratchDir;

struct Cloud {
    std::int64_t stamp_ns = 0;
    std::vector<Eigen::Vector3f> points;
};

// Median of nearest-neighbour distances from each point of `a` to the points of `b` (brute
// force: the clouds are voxel-downsampled, a few thousand points).
double median_nn_m(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
    std::vector<double> d;
    d.reserve(a.size());
    for (const Eigen::Vector3f& p : a) {
        float best = 1e30F;
        for (const Eigen::Vector3f& q : b) best = std::min(best, (p - q).squaredNorm());
        d.push_back(std::sqrt(static_cast<double>(best)));
    }
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    return d[d.size() / 2];
}

TEST(PlumbdCloud, EveryNthCorrectedScanArrivesInTheWorldFrame) {
    if (access(plumb::test::plumbd_exe().c_str(), X_OK) != 0) GTEST_SKIP() << "plumbd not built";
    ScratchDir dir("plumbd_cloud");
    constexpr int kEveryN = 5;
    const std::string cfg_path = plumb::test::write_sim_config(
        dir / "plumbd.yaml", "", "    cloud_every_n: " + std::to_string(kEveryN) + "\n");
    auto config = plumb::io::load_config(cfg_path);
    ASSERT_TRUE(config.ok()) << config.error();
    const plumb::io::DdsTopics topics = plumb::io::resolve_dds_topics(*config);
    ASSERT_EQ(topics.cloud, "rt/plumb/cloud_registered");

    auto participant = plumb::io::DdsParticipant::create(config->dds);
    ASSERT_TRUE(participant.ok()) << participant.error();
    std::mutex m;
    std::vector<Cloud> clouds;
    std::vector<plumb::io::PointCloud2Msg> raw;
    std::map<std::int64_t, plumb::io::OdometryMsg> poses;
    auto cloud_reader = plumb::io::DdsReader<plumb::io::PointCloud2Msg>::create(
        *participant, topics.cloud, plumb::io::dds_registered_cloud_qos(config->dds),
        [&](const plumb::io::PointCloud2Msg& msg) {
            std::lock_guard<std::mutex> lock(m);
            raw.push_back(msg);
        });
    ASSERT_TRUE(cloud_reader.ok()) << cloud_reader.error();
    auto odom_reader = plumb::io::DdsReader<plumb::io::OdometryMsg>::create(
        *participant, topics.odom, plumb::io::dds_odom_qos(config->dds),
        [&](const plumb::io::OdometryMsg& msg) {
            std::lock_guard<std::mutex> lock(m);
            poses[msg.header.stamp_ns] = msg;
        });
    ASSERT_TRUE(odom_reader.ok()) << odom_reader.error();

    PlumbdProcess plumbd({"--demo", "--config", cfg_path, "--duration-s", "7"}, dir / "plumbd.log");
    ASSERT_TRUE(plumbd.started());
    ASSERT_EQ(plumbd.wait(60.0), 0) << plumbd.log();
    const std::string log = plumbd.log();
    std::smatch sm;
    ASSERT_TRUE(std::regex_search(log, sm, std::regex(R"(\((\d+) corrected\).*, (\d+) clouds)")))
        << log;
    const int corrected = std::stoi(sm[1]);
    const int published = std::stoi(sm[2]);
    ASSERT_GE(corrected, 40) << log;
    EXPECT_EQ(published, corrected / kEveryN) << log;

    std::lock_guard<std::mutex> lock(m);
    // Reliable, and the reader existed before plumbd: every cloud arrives.
    ASSERT_EQ(static_cast<int>(raw.size()), published);
    const auto& R_il = config->estimator.R_imu_lidar;
    const auto& t_il = config->estimator.t_imu_lidar_m;
    for (const plumb::io::PointCloud2Msg& msg : raw) {
        EXPECT_EQ(msg.header.frame_id, "odom");
        ASSERT_EQ(msg.point_step, 12U);
        ASSERT_EQ(msg.fields.size(), 3U);
        EXPECT_EQ(msg.fields[0].name, "x");
        EXPECT_EQ(msg.fields[2].name, "z");
        EXPECT_EQ(msg.fields[2].offset, 8U);
        EXPECT_TRUE(msg.is_dense);
        ASSERT_GE(msg.width, 500U);
        ASSERT_EQ(msg.data.size(), 12U * msg.width);
        Cloud c;
        c.stamp_ns = msg.header.stamp_ns;
        for (std::uint32_t i = 0; i < msg.width; ++i) {
            float v[3];
            std::memcpy(v, msg.data.data() + 12U * i, sizeof(v));
            c.points.emplace_back(v[0], v[1], v[2]);
            ASSERT_TRUE(c.points.back().allFinite());
        }
        // Stamped like the pose of its scan, and in range of the scanner at that pose.
        const auto pose = poses.find(c.stamp_ns);
        ASSERT_NE(pose, poses.end()) << "no pose at the cloud's stamp " << c.stamp_ns;
        const Eigen::Matrix3d R_wi = pose->second.orientation.toRotationMatrix();
        const Eigen::Vector3d p_wi = pose->second.position_m;
        std::vector<double> ranges;
        for (const Eigen::Vector3f& p : c.points) {
            const Eigen::Vector3d p_l =
                R_il.transpose() * (R_wi.transpose() * (p.cast<double>() - p_wi) - t_il);
            ranges.push_back(p_l.norm());
        }
        std::sort(ranges.begin(), ranges.end());
        // preprocess.det_range 100 m, plus the sweep's motion (deskewed to its end, up to 1.5 m
        // at 15 m/s) and a voxel centroid's shift (0.5 m leaf).
        EXPECT_LT(ranges.back(), 102.0);
        const double median_m = ranges[ranges.size() / 2];
        EXPECT_GT(median_m, 2.0);
        EXPECT_LT(median_m, 60.0);
        clouds.push_back(std::move(c));
    }

    // The static scene seen from many poses: the last cloud's points lie close to the union of
    // the earlier clouds in the world frame (each sweep is sparse, the union is not), and much
    // less so when every cloud is taken back into its own LiDAR frame, as a registration that
    // ignored the pose would leave them.
    ASSERT_GE(clouds.size(), 6U);
    auto to_lidar = [&](const Cloud& c) {
        const plumb::io::OdometryMsg& o = poses.at(c.stamp_ns);
        const Eigen::Matrix3d R = o.orientation.toRotationMatrix();
        std::vector<Eigen::Vector3f> out;
        for (const Eigen::Vector3f& p : c.points) {
            out.push_back(
                (R_il.transpose() * (R.transpose() * (p.cast<double>() - o.position_m) - t_il))
                    .cast<float>());
        }
        return out;
    };
    std::vector<Eigen::Vector3f> world_union;
    std::vector<Eigen::Vector3f> lidar_union;
    for (std::size_t k = 0; k + 1 < clouds.size(); ++k) {
        world_union.insert(world_union.end(), clouds[k].points.begin(), clouds[k].points.end());
        const auto l = to_lidar(clouds[k]);
        lidar_union.insert(lidar_union.end(), l.begin(), l.end());
    }
    const Cloud& last = clouds.back();
    const double travelled_m =
        (poses.at(last.stamp_ns).position_m - poses.at(clouds.front().stamp_ns).position_m).norm();
    const double world_m = median_nn_m(last.points, world_union);
    const double lidar_m = median_nn_m(to_lidar(last), lidar_union);
    std::printf(
        "last cloud vs %zu earlier ones over %.1f m: median NN %.3f m (world), %.3f m "
        "(LiDAR frames)\n",
        clouds.size() - 1, travelled_m, world_m, lidar_m);
    EXPECT_GT(travelled_m, 10.0);
    EXPECT_LT(world_m, 0.4);            // below the 0.5 m voxel leaf of the input downsampling
    EXPECT_LT(world_m, 0.8 * lidar_m);  // measured 0.31 m against 0.50 m
}

}  // namespace
