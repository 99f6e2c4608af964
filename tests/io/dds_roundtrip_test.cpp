// Every DDS input and output type through a real Cyclone writer/reader pair in this process, on
// loopback in a private network namespace: values equal, ROS 2 type names, QoS behaviour (a
// 1 kHz burst loses nothing, a late health reader gets the last state) and malformed samples
// counted and dropped.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "common/netns.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/decode.hpp"

namespace plumb::io {
namespace {

DdsConfig loopback_config() {
    DdsConfig cfg;
    cfg.config_xml = test::loopback_dds_xml();
    cfg.input_best_effort = false;  // the round trips count every sample: reliable
    return cfg;
}

// Collects what a reader's callback hands over, for the test thread to wait on.
template <class Msg>
class Collector {
  public:
    typename DdsReader<Msg>::Callback callback() {
        return [this](const Msg& m) {
            const std::lock_guard<std::mutex> lock(mutex_);
            got_.push_back(m);
            cv_.notify_all();
        };
    }
    // True once `n` samples arrived, false after `timeout_s`.
    bool wait_for(std::size_t n, double timeout_s = 10.0) {
        std::unique_lock<std::mutex> lock(mutex_);
        return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                            [&] { return got_.size() >= n; });
    }
    std::vector<Msg> samples() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return got_;
    }

  private:
    std::mutex mutex_;
    std::condition_variable cv_;
    std::vector<Msg> got_;
};

DdsParticipant must(Expected<DdsParticipant> p) {
    if (!p.ok()) {
        ADD_FAILURE() << p.error();
        std::abort();  // every test below needs the participant
    }
    return std::move(p).value();
}

// A reader and writer on one topic, matched, in two participants of this process.
template <class Msg, class WireMsg = Msg>
struct Pair {
    DdsParticipant pub;
    DdsParticipant sub;
    Collector<WireMsg> collector;
    std::unique_ptr<DdsReader<WireMsg>> reader;
    std::unique_ptr<DdsWriter<Msg>> writer;

    Pair(const std::string& topic, const DdsQos& qos, const DdsReaderLimits& limits = {})
        : pub(must(DdsParticipant::create(loopback_config()))),
          sub(must(DdsParticipant::create(loopback_config()))) {
        auto r = DdsReader<WireMsg>::create(sub, topic, qos, collector.callback(), limits);
        EXPECT_TRUE(r.ok()) << r.error();
        reader = std::make_unique<DdsReader<WireMsg>>(std::move(r).value());
        auto w = DdsWriter<Msg>::create(pub, topic, qos);
        EXPECT_TRUE(w.ok()) << w.error();
        writer = std::make_unique<DdsWriter<Msg>>(std::move(w).value());
        EXPECT_TRUE(writer->wait_for_readers(1, 10.0));
        EXPECT_TRUE(reader->wait_for_writers(1, 10.0));
    }
};

PointCloud2Msg sample_cloud() {
    PointCloud2Msg m;
    m.header.stamp_ns = 1700000000123456789;
    m.header.frame_id = "velodyne";
    m.height = 1;
    m.width = 3;
    m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"time", 12, 7, 1}};
    m.point_step = 16;
    m.row_step = 48;
    m.is_bigendian = false;
    m.is_dense = true;
    m.data.resize(48);
    for (std::size_t i = 0; i < m.data.size(); ++i) m.data[i] = static_cast<std::uint8_t>(i * 7);
    return m;
}

TEST(DdsRoundTrip, PointCloud2ValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<PointCloud2Msg> p("rt/test/points", dds_cloud_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "sensor_msgs::msg::dds_::PointCloud2_");
    EXPECT_EQ(p.reader->type_name(), "sensor_msgs::msg::dds_::PointCloud2_");
    const PointCloud2Msg m = sample_cloud();
    ASSERT_TRUE(p.writer->write(m).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const PointCloud2Msg got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.stamp_ns, m.header.stamp_ns);
    EXPECT_EQ(got.header.frame_id, "velodyne");
    EXPECT_EQ(got.height, 1U);
    EXPECT_EQ(got.width, 3U);
    ASSERT_EQ(got.fields.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(got.fields[i].name, m.fields[i].name);
        EXPECT_EQ(got.fields[i].offset, m.fields[i].offset);
        EXPECT_EQ(got.fields[i].datatype, m.fields[i].datatype);
        EXPECT_EQ(got.fields[i].count, m.fields[i].count);
    }
    EXPECT_EQ(got.point_step, 16U);
    EXPECT_EQ(got.row_step, 48U);
    EXPECT_FALSE(got.is_bigendian);
    EXPECT_TRUE(got.is_dense);
    EXPECT_EQ(got.data, m.data);
    const DdsReaderStats s = p.reader->stats();
    EXPECT_EQ(s.received, 1U);
    EXPECT_EQ(s.delivered, 1U);
    EXPECT_EQ(s.dropped, 0U);
}

TEST(DdsRoundTrip, LivoxCustomMsgValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<LivoxCustomMsg> p("rt/livox/lidar", dds_cloud_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "livox_ros_driver2::msg::dds_::CustomMsg_");
    LivoxCustomMsg m;
    m.header.stamp_ns = 1600000000000000001;
    m.header.frame_id = "livox_frame";
    m.timebase_ns = 1600000000000000001ULL;
    m.point_num = 2;
    m.lidar_id = 3;
    m.rsvd = {7, 8, 9};
    m.points = {{100, 1.5F, -2.25F, 3.0F, 200, 0x10, 4}, {99999, -0.5F, 0.125F, 8.0F, 1, 0, 5}};
    ASSERT_TRUE(p.writer->write(m).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const LivoxCustomMsg got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.stamp_ns, m.header.stamp_ns);
    EXPECT_EQ(got.header.frame_id, "livox_frame");
    EXPECT_EQ(got.timebase_ns, m.timebase_ns);
    EXPECT_EQ(got.point_num, 2U);
    EXPECT_EQ(got.lidar_id, 3);
    EXPECT_EQ(got.rsvd, m.rsvd);
    ASSERT_EQ(got.points.size(), 2U);
    for (std::size_t i = 0; i < 2; ++i) {
        EXPECT_EQ(got.points[i].offset_time_ns, m.points[i].offset_time_ns);
        EXPECT_EQ(got.points[i].x_m, m.points[i].x_m);
        EXPECT_EQ(got.points[i].y_m, m.points[i].y_m);
        EXPECT_EQ(got.points[i].z_m, m.points[i].z_m);
        EXPECT_EQ(got.points[i].reflectivity, m.points[i].reflectivity);
        EXPECT_EQ(got.points[i].tag, m.points[i].tag);
        EXPECT_EQ(got.points[i].line, m.points[i].line);
    }
}

ImuMsg sample_imu(std::int64_t stamp_ns, double k) {
    ImuMsg m;
    m.header.stamp_ns = stamp_ns;
    m.header.frame_id = "imu_link";
    m.orientation = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
    m.angular_velocity_radps = Eigen::Vector3d(0.1 * k, -0.2, 0.3);
    m.linear_acceleration_mps2 = Eigen::Vector3d(0.01, 9.81, -k);
    for (int i = 0; i < 9; ++i) {
        m.orientation_covariance[i] = -1.0 + i;
        m.angular_velocity_covariance[i] = 1e-6 * i;
        m.linear_acceleration_covariance[i] = 1e-3 * i;
    }
    return m;
}

// The default input QoS is best effort, so a driver publishing with ROS 2's sensor-data profile
// (best effort) feeds it, and so does a reliable writer (plumb play); a reliable reader, what
// dds.input_best_effort: false asks for, matches only the reliable one.
TEST(DdsRoundTrip, DefaultInputReaderMatchesBestEffortAndReliableWriters) {
    DdsConfig defaults;
    defaults.config_xml = test::loopback_dds_xml();
    ASSERT_TRUE(defaults.input_best_effort);
    ASSERT_FALSE(dds_imu_qos(defaults).reliable);
    ASSERT_TRUE(dds_imu_writer_qos(defaults).reliable);
    const DdsQos sensor_data{false, false, 5};  // rclcpp::SensorDataQoS
    DdsParticipant pub = must(DdsParticipant::create(defaults));
    DdsParticipant sub = must(DdsParticipant::create(defaults));
    Collector<ImuMsg> got;
    auto reader =
        DdsReader<ImuMsg>::create(sub, "rt/imu/qos", dds_imu_qos(defaults), got.callback());
    ASSERT_TRUE(reader.ok()) << reader.error();
    DdsConfig reliable_cfg = defaults;
    reliable_cfg.input_best_effort = false;
    Collector<ImuMsg> got_reliable;
    auto reliable_reader = DdsReader<ImuMsg>::create(sub, "rt/imu/qos", dds_imu_qos(reliable_cfg),
                                                     got_reliable.callback());
    ASSERT_TRUE(reliable_reader.ok()) << reliable_reader.error();
    auto best_effort_writer = DdsWriter<ImuMsg>::create(pub, "rt/imu/qos", sensor_data);
    ASSERT_TRUE(best_effort_writer.ok()) << best_effort_writer.error();
    auto reliable_writer =
        DdsWriter<ImuMsg>::create(pub, "rt/imu/qos", dds_imu_writer_qos(defaults));
    ASSERT_TRUE(reliable_writer.ok()) << reliable_writer.error();
    ASSERT_TRUE(reader->wait_for_writers(2, 10.0)) << reader->matched_writers();
    ASSERT_TRUE(reliable_writer->wait_for_readers(2, 10.0));
    // Matching is settled once both writers are matched by the default reader; give the
    // reliable reader the same time to (not) match the best-effort writer.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(reliable_reader->matched_writers(), 1U);
    EXPECT_EQ(best_effort_writer->matched_readers(), 1U);
    ASSERT_TRUE(best_effort_writer->write(sample_imu(1000, 1.0)).ok());
    ASSERT_TRUE(reliable_writer->write(sample_imu(2000, 2.0)).ok());
    ASSERT_TRUE(got.wait_for(2));
    ASSERT_TRUE(got_reliable.wait_for(1));
    std::vector<std::int64_t> stamps;
    for (const ImuMsg& m : got.samples()) stamps.push_back(m.header.stamp_ns);
    std::sort(stamps.begin(), stamps.end());
    EXPECT_EQ(stamps, (std::vector<std::int64_t>{1000, 2000}));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_EQ(got_reliable.samples().size(), 1U);
    EXPECT_EQ(got_reliable.samples()[0].header.stamp_ns, 2000);
}

TEST(DdsRoundTrip, ImuValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<ImuMsg> p("rt/imu/data", dds_imu_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "sensor_msgs::msg::dds_::Imu_");
    const ImuMsg m = sample_imu(1234567890987654321, 2.5);
    ASSERT_TRUE(p.writer->write(m).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const ImuMsg got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.stamp_ns, m.header.stamp_ns);
    EXPECT_EQ(got.header.frame_id, "imu_link");
    EXPECT_EQ(got.orientation.coeffs(), m.orientation.coeffs());
    EXPECT_EQ(got.angular_velocity_radps, m.angular_velocity_radps);
    EXPECT_EQ(got.linear_acceleration_mps2, m.linear_acceleration_mps2);
    EXPECT_EQ(got.orientation_covariance, m.orientation_covariance);
    EXPECT_EQ(got.angular_velocity_covariance, m.angular_velocity_covariance);
    EXPECT_EQ(got.linear_acceleration_covariance, m.linear_acceleration_covariance);
    // The decoder the daemon applies next accepts it as is.
    core::ImuSample s;
    Diagnostics diag;
    ASSERT_TRUE(decode_imu(got, "rt/imu/data", &s, &diag));
    EXPECT_DOUBLE_EQ(s.stamp_s, 1234567890.987654321);
}

TEST(DdsRoundTrip, OdometryValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<OdometrySample> p(cfg.odom_topic, dds_odom_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "nav_msgs::msg::dds_::Odometry_");
    OdometrySample m;
    m.header.stamp_ns = 42000000007;
    m.header.frame_id = "odom";
    m.child_frame_id = "imu_link";
    m.position_m = Eigen::Vector3d(1.25, -3.5, 0.75);
    m.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
    m.linear_velocity_mps = Eigen::Vector3d(2.0, 0.1, -0.05);
    m.angular_velocity_radps = Eigen::Vector3d(0.01, 0.02, 0.3);
    for (int i = 0; i < 36; ++i) {
        m.pose_covariance[i] = 1e-4 * (i + 1);
        m.twist_covariance[i] = -1e-5 * (i + 1);
    }
    ASSERT_TRUE(p.writer->write(m).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const OdometrySample got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.stamp_ns, m.header.stamp_ns);
    EXPECT_EQ(got.header.frame_id, "odom");
    EXPECT_EQ(got.child_frame_id, "imu_link");
    EXPECT_EQ(got.position_m, m.position_m);
    EXPECT_EQ(got.orientation.coeffs(), m.orientation.coeffs());
    EXPECT_EQ(got.linear_velocity_mps, m.linear_velocity_mps);
    EXPECT_EQ(got.angular_velocity_radps, m.angular_velocity_radps);
    EXPECT_EQ(got.pose_covariance, m.pose_covariance);
    EXPECT_EQ(got.twist_covariance, m.twist_covariance);
}

HealthSample sample_health(std::uint32_t k) {
    HealthSample h;
    h.stamp_ns = 1000000000LL * k + 5;
    h.frame_id = "imu_link";
    h.level = HealthLevel::kWarn;
    h.status_bits = 0x15U + k;
    h.message = "correction gap 0.40 s";
    h.layout = "online";
    h.dim = 23;
    h.gravity_mps2 = Eigen::Vector3d(0.01, -0.02, -9.80);
    h.gravity_norm_mps2 = 9.8001;
    h.bias_acc_mps2 = Eigen::Vector3d(0.03, 0.04, 0.05);
    h.bias_gyr_radps = Eigen::Vector3d(-1e-3, 2e-3, 3e-3);
    h.velocity_mps = Eigen::Vector3d(1.0, 2.0, 3.0);
    h.correction_gap_s = 0.4;
    h.correction_gap_longest_s = 1.2;
    h.effective_points = 1234;
    h.corrections = 500 + k;
    h.rejections = 3;
    h.resets = 1;
    h.last_reset_reason = "divergence";
    h.switches = 2;
    h.last_switch_stamp_ns = 17000000001;
    h.layout_before = "online";
    h.layout_after = "fix_g";
    h.imu_received = 100000;
    h.scans_received = 1000;
    h.imu_dropped = 4;
    h.scans_dropped = 5;
    h.imu_rejected = 6;
    h.scans_rejected = 7;
    h.points_nonfinite = 8;
    h.heartbeat = true;
    h.core_ms_last = 12.5;
    h.core_ms_p50 = 11.0;
    h.core_ms_p99 = 20.25;
    h.latency_ms_last = 14.0;
    h.latency_ms_p50 = 13.0;
    h.latency_ms_p99 = 22.0;
    h.scan_rate_hz = 9.99;
    return h;
}

void expect_health_eq(const HealthSample& got, const HealthSample& h) {
    EXPECT_EQ(got.stamp_ns, h.stamp_ns);
    EXPECT_EQ(got.frame_id, h.frame_id);
    EXPECT_EQ(got.level, h.level);
    EXPECT_EQ(got.status_bits, h.status_bits);
    EXPECT_EQ(got.message, h.message);
    EXPECT_EQ(got.layout, h.layout);
    EXPECT_EQ(got.dim, h.dim);
    EXPECT_EQ(got.gravity_mps2, h.gravity_mps2);
    EXPECT_EQ(got.gravity_norm_mps2, h.gravity_norm_mps2);
    EXPECT_EQ(got.bias_acc_mps2, h.bias_acc_mps2);
    EXPECT_EQ(got.bias_gyr_radps, h.bias_gyr_radps);
    EXPECT_EQ(got.velocity_mps, h.velocity_mps);
    EXPECT_EQ(got.correction_gap_s, h.correction_gap_s);
    EXPECT_EQ(got.correction_gap_longest_s, h.correction_gap_longest_s);
    EXPECT_EQ(got.effective_points, h.effective_points);
    EXPECT_EQ(got.corrections, h.corrections);
    EXPECT_EQ(got.rejections, h.rejections);
    EXPECT_EQ(got.resets, h.resets);
    EXPECT_EQ(got.last_reset_reason, h.last_reset_reason);
    EXPECT_EQ(got.switches, h.switches);
    EXPECT_EQ(got.last_switch_stamp_ns, h.last_switch_stamp_ns);
    EXPECT_EQ(got.layout_before, h.layout_before);
    EXPECT_EQ(got.layout_after, h.layout_after);
    EXPECT_EQ(got.imu_received, h.imu_received);
    EXPECT_EQ(got.scans_received, h.scans_received);
    EXPECT_EQ(got.imu_dropped, h.imu_dropped);
    EXPECT_EQ(got.scans_dropped, h.scans_dropped);
    EXPECT_EQ(got.imu_rejected, h.imu_rejected);
    EXPECT_EQ(got.scans_rejected, h.scans_rejected);
    EXPECT_EQ(got.points_nonfinite, h.points_nonfinite);
    EXPECT_EQ(got.heartbeat, h.heartbeat);
    EXPECT_EQ(got.core_ms_last, h.core_ms_last);
    EXPECT_EQ(got.core_ms_p50, h.core_ms_p50);
    EXPECT_EQ(got.core_ms_p99, h.core_ms_p99);
    EXPECT_EQ(got.latency_ms_last, h.latency_ms_last);
    EXPECT_EQ(got.latency_ms_p50, h.latency_ms_p50);
    EXPECT_EQ(got.latency_ms_p99, h.latency_ms_p99);
    EXPECT_EQ(got.scan_rate_hz, h.scan_rate_hz);
}

TEST(DdsRoundTrip, HealthValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<HealthSample> p(cfg.health_topic, dds_health_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "plumb_msgs::msg::dds_::Health_");
    const HealthSample h = sample_health(3);
    ASSERT_TRUE(p.writer->write(h).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    expect_health_eq(p.collector.samples().at(0), h);
}

TEST(DdsRoundTrip, TransformValuesAndTypeName) {
    const DdsConfig cfg = loopback_config();
    Pair<TransformSample> p(cfg.tf_topic, dds_tf_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "tf2_msgs::msg::dds_::TFMessage_");
    TransformSample t;
    t.stamp_ns = 99000000123;
    t.parent_frame_id = "odom";
    t.child_frame_id = "imu_link";
    t.translation_m = Eigen::Vector3d(10.0, -20.0, 0.5);
    t.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-1.2, Eigen::Vector3d(1, 2, 3).normalized()));
    ASSERT_TRUE(p.writer->write(t).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const TransformSample got = p.collector.samples().at(0);
    EXPECT_EQ(got.stamp_ns, t.stamp_ns);
    EXPECT_EQ(got.parent_frame_id, "odom");
    EXPECT_EQ(got.child_frame_id, "imu_link");
    EXPECT_EQ(got.translation_m, t.translation_m);
    EXPECT_EQ(got.rotation.coeffs(), t.rotation.coeffs());
}

TEST(DdsRoundTrip, RegisteredCloudArrivesAsPointCloud2WithXyzIntensity) {
    const DdsConfig cfg = loopback_config();
    Pair<RegisteredCloudSample, PointCloud2Msg> p(cfg.cloud_topic, dds_registered_cloud_qos(cfg));
    EXPECT_EQ(p.writer->type_name(), "sensor_msgs::msg::dds_::PointCloud2_");
    RegisteredCloudSample c;
    c.stamp_ns = 5500000000;
    c.frame_id = "odom";
    c.points_m = {{1.0F, 2.0F, 3.0F}, {-4.5F, 0.25F, 7.0F}, {0.0F, -1.0F, 2.5F}};
    c.intensity = {10.0F, 20.0F, 30.0F};
    ASSERT_TRUE(p.writer->write(c).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const PointCloud2Msg got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.stamp_ns, c.stamp_ns);
    EXPECT_EQ(got.header.frame_id, "odom");
    ASSERT_EQ(got.width, 3U);
    EXPECT_EQ(got.height, 1U);
    EXPECT_EQ(got.point_step, 16U);
    EXPECT_EQ(got.row_step, 48U);
    EXPECT_TRUE(got.is_dense);
    ASSERT_EQ(got.fields.size(), 4U);
    const char* names[] = {"x", "y", "z", "intensity"};
    for (std::uint32_t i = 0; i < 4; ++i) {
        EXPECT_EQ(got.fields[i].name, names[i]);
        EXPECT_EQ(got.fields[i].offset, 4 * i);
        EXPECT_EQ(got.fields[i].datatype, static_cast<std::uint8_t>(PointFieldType::kFloat32));
    }
    ASSERT_EQ(got.data.size(), 48U);
    for (std::size_t i = 0; i < 3; ++i) {
        float v[4];
        std::memcpy(v, got.data.data() + 16 * i, sizeof(v));
        EXPECT_EQ(v[0], c.points_m[i].x());
        EXPECT_EQ(v[1], c.points_m[i].y());
        EXPECT_EQ(v[2], c.points_m[i].z());
        EXPECT_EQ(v[3], c.intensity[i]);
    }
    // Mismatched intensity count is refused at the writer, with a message.
    c.intensity.pop_back();
    const Status bad = p.writer->write(c);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().find("3 points but 2 intensities"), std::string::npos) << bad.error();
}

TEST(DdsRoundTrip, RegisteredCloudWithoutIntensityIsXyzOnly) {
    const DdsConfig cfg = loopback_config();
    Pair<RegisteredCloudSample, PointCloud2Msg> p(cfg.cloud_topic, dds_registered_cloud_qos(cfg));
    RegisteredCloudSample c;
    c.stamp_ns = 6500000000;
    c.frame_id = "map";
    c.points_m = {{1.0F, 2.0F, 3.0F}, {-4.5F, 0.25F, std::nanf("")}};
    ASSERT_TRUE(p.writer->write(c).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    const PointCloud2Msg got = p.collector.samples().at(0);
    EXPECT_EQ(got.header.frame_id, "map");
    ASSERT_EQ(got.width, 2U);
    EXPECT_EQ(got.point_step, 12U);
    EXPECT_EQ(got.row_step, 24U);
    EXPECT_FALSE(got.is_dense);  // the NaN point
    ASSERT_EQ(got.fields.size(), 3U);
    EXPECT_EQ(got.fields[2].name, "z");
    EXPECT_EQ(got.fields[2].offset, 8U);
    ASSERT_EQ(got.data.size(), 24U);
    float v[3];
    std::memcpy(v, got.data.data() + 12, sizeof(v));
    EXPECT_EQ(v[0], -4.5F);
    EXPECT_EQ(v[1], 0.25F);
    EXPECT_TRUE(std::isnan(v[2]));
}

TEST(DdsQos, ImuBurstAtOneKilohertzLosesNothing) {
    const DdsConfig cfg = loopback_config();
    ASSERT_EQ(dds_imu_qos(cfg).depth, 1000U);
    Pair<ImuMsg> p("rt/imu/burst", dds_imu_qos(cfg));
    constexpr int kSamples = 2000;  // 2 s of 1 kHz IMU, written as fast as the writer goes
    const std::int64_t t0_ns = 1700000000000000000;
    for (int i = 0; i < kSamples; ++i) {
        ASSERT_TRUE(p.writer->write(sample_imu(t0_ns + i * 1000000LL, i)).ok()) << i;
    }
    ASSERT_TRUE(p.collector.wait_for(kSamples, 20.0)) << p.collector.samples().size();
    const auto got = p.collector.samples();
    ASSERT_EQ(got.size(), static_cast<std::size_t>(kSamples));
    for (int i = 0; i < kSamples; ++i) {
        ASSERT_EQ(got[i].header.stamp_ns, t0_ns + i * 1000000LL) << i;  // in order, none lost
        ASSERT_EQ(got[i].angular_velocity_radps.x(), 0.1 * i) << i;
    }
    EXPECT_EQ(p.reader->stats().delivered, static_cast<std::uint64_t>(kSamples));
}

TEST(DdsQos, LateHealthReaderGetsTheLastSample) {
    const DdsConfig cfg = loopback_config();
    ASSERT_TRUE(dds_health_qos(cfg).transient_local);
    auto pub = DdsParticipant::create(cfg);
    ASSERT_TRUE(pub.ok()) << pub.error();
    auto writer = DdsWriter<HealthSample>::create(*pub, cfg.health_topic, dds_health_qos(cfg));
    ASSERT_TRUE(writer.ok()) << writer.error();
    for (std::uint32_t k = 1; k <= 3; ++k) ASSERT_TRUE(writer->write(sample_health(k)).ok());

    // The subscriber joins after all three were written: it gets the last one, only.
    auto sub = DdsParticipant::create(cfg);
    ASSERT_TRUE(sub.ok()) << sub.error();
    Collector<HealthSample> collector;
    auto reader = DdsReader<HealthSample>::create(*sub, cfg.health_topic, dds_health_qos(cfg),
                                                  collector.callback());
    ASSERT_TRUE(reader.ok()) << reader.error();
    ASSERT_TRUE(collector.wait_for(1));
    // Give a wrongly kept older sample time to show up before counting.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto got = collector.samples();
    ASSERT_EQ(got.size(), 1U);
    expect_health_eq(got[0], sample_health(3));

    // A volatile late reader of the same topic gets nothing from the past.
    Collector<HealthSample> volatile_collector;
    auto volatile_reader = DdsReader<HealthSample>::create(
        *sub, cfg.health_topic, DdsQos{true, false, 1}, volatile_collector.callback());
    ASSERT_TRUE(volatile_reader.ok());
    EXPECT_FALSE(volatile_collector.wait_for(1, 0.5));
}

TEST(DdsMalformed, ShortCloudDataIsCountedAndDroppedThenGoodCloudsFlow) {
    const DdsConfig cfg = loopback_config();
    Pair<PointCloud2Msg> p("rt/test/bad_points", dds_cloud_qos(cfg));
    PointCloud2Msg bad = sample_cloud();
    bad.data.resize(47);  // one byte short of width * point_step
    ASSERT_TRUE(p.writer->write(bad).ok());
    PointCloud2Msg zero_step = sample_cloud();
    zero_step.point_step = 0;
    ASSERT_TRUE(p.writer->write(zero_step).ok());
    PointCloud2Msg huge = sample_cloud();
    huge.width = 0xFFFFFFFFU;  // width * height * point_step overflows 32 bits
    huge.height = 0xFFFFFFFFU;
    ASSERT_TRUE(p.writer->write(huge).ok());
    const PointCloud2Msg good = sample_cloud();
    ASSERT_TRUE(p.writer->write(good).ok());

    ASSERT_TRUE(p.collector.wait_for(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto got = p.collector.samples();
    ASSERT_EQ(got.size(), 1U);  // only the good one was delivered
    EXPECT_EQ(got[0].data, good.data);
    const DdsReaderStats s = p.reader->stats();
    EXPECT_EQ(s.received, 4U);
    EXPECT_EQ(s.delivered, 1U);
    EXPECT_EQ(s.dropped, 3U);
    EXPECT_EQ(s.rejected.at(kCloudBadDataSize), 2U);
    EXPECT_EQ(s.rejected.at(kCloudBadPointStep), 1U);
    EXPECT_NE(s.last_rejection.find("cloud_bad_data_size"), std::string::npos) << s.last_rejection;
}

TEST(DdsMalformed, CloudsBeyondCapacityAreDroppedWhole) {
    const DdsConfig cfg = loopback_config();
    DdsReaderLimits limits;
    limits.max_points = 2;
    Pair<PointCloud2Msg> p("rt/test/big_points", dds_cloud_qos(cfg), limits);
    ASSERT_TRUE(p.writer->write(sample_cloud()).ok());  // 3 points > 2
    PointCloud2Msg small = sample_cloud();
    small.width = 2;
    small.row_step = 32;
    small.data.resize(32);
    ASSERT_TRUE(p.writer->write(small).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_EQ(p.collector.samples().size(), 1U);
    EXPECT_EQ(p.collector.samples()[0].width, 2U);
    EXPECT_EQ(p.reader->stats().rejected.at("cloud_over_capacity"), 1U);
}

TEST(DdsWriterErrors, StampsOutsideInt32SecondsAreRefusedNegativeOnesRoundTrip) {
    const DdsConfig cfg = loopback_config();
    Pair<ImuMsg> p("rt/imu/stamps", dds_imu_qos(cfg));
    const Status far = p.writer->write(sample_imu(std::int64_t{1} << 62, 0));
    ASSERT_FALSE(far.ok());
    EXPECT_NE(far.error().find("int32 seconds"), std::string::npos) << far.error();
    // -1.5 s is sec -2, nanosec 500000000 on the wire, and comes back as -1.5 s.
    ASSERT_TRUE(p.writer->write(sample_imu(-1500000000, 0)).ok());
    ASSERT_TRUE(p.collector.wait_for(1));
    EXPECT_EQ(p.collector.samples().at(0).header.stamp_ns, -1500000000);
}

TEST(DdsParticipantTest, SecondParticipantWithAnotherXmlIsAnError) {
    const DdsConfig cfg = loopback_config();
    auto first = DdsParticipant::create(cfg);
    ASSERT_TRUE(first.ok()) << first.error();
    DdsConfig other = cfg;
    other.config_xml = "";
    auto second = DdsParticipant::create(other);
    ASSERT_FALSE(second.ok());
    EXPECT_NE(second.error().find("already runs in this process"), std::string::npos)
        << second.error();
    DdsConfig missing = cfg;
    missing.domain_id = 7;
    missing.config_xml = "/nonexistent/cyclone.xml";
    auto third = DdsParticipant::create(missing);
    ASSERT_FALSE(third.ok());
    EXPECT_NE(third.error().find("/nonexistent/cyclone.xml"), std::string::npos) << third.error();
}

TEST(DdsTopicsTest, InputTopicsFollowRos2NamingOfTheCommonTopics) {
    PlumbConfig c;
    c.common.lid_topic = "/velodyne_points";
    c.common.imu_topic = "imu/data";
    DdsTopics t = resolve_dds_topics(c);
    EXPECT_EQ(t.lidar, "rt/velodyne_points");
    EXPECT_EQ(t.imu, "rt/imu/data");
    EXPECT_EQ(t.odom, "rt/plumb/odom");
    EXPECT_EQ(t.health, "rt/plumb/health");
    EXPECT_EQ(t.tf, "rt/tf");
    c.dds.lidar_topic = "rt/points_raw";
    t = resolve_dds_topics(c);
    EXPECT_EQ(t.lidar, "rt/points_raw");
}

}  // namespace
}  // namespace plumb::io
