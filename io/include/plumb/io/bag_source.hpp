// The Source over a recorded ROS1 bag: LiDAR (PointCloud2 or Livox CustomMsg), IMU and optional
// ground truth, delivered in record-time order through the same interface as live input.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "plumb/io/bag.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/decode.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/source.hpp"

namespace plumb::io {

// Reason keys counted by BagSource in addition to the decoders' (decode.hpp).
inline constexpr const char* kImuTimeNotIncreasing = "imu_time_not_increasing";
inline constexpr const char* kLidarTimeNotIncreasing = "lidar_time_not_increasing";
inline constexpr const char* kBagTruncated = "bag_truncated";
inline constexpr const char* kMessageUndecodable = "message_undecodable";
inline constexpr const char* kGtTopicMissing = "gt_topic_missing";
inline constexpr const char* kGtNonfinite = "gt_nonfinite";
inline constexpr const char* kLidarImuClockOffset = "lidar_imu_clock_offset";
inline constexpr const char* kCloudTimeLayoutChanged = "cloud_time_layout_changed";  // counted

class BagSource : public Source {
  public:
    // Reads cfg.common.lid_topic (PointCloud2 or Livox CustomMsg, told apart by the bag's
    // datatype), cfg.common.imu_topic (sensor_msgs/Imu; none when "", layout lidar_only) and, when
    // set, cfg.common.gt_topic (PoseStamped or Odometry). A missing or mistyped LiDAR or IMU
    // topic is an error naming the topic and listing the bag's topics; a missing ground-truth
    // topic is counted (kGtTopicMissing) and replay goes on without it.
    static Expected<std::unique_ptr<BagSource>> open(const std::string& path,
                                                     const PlumbConfig& cfg);

    // Skips and counts, with topic and stamp: undecodable messages, IMU stamps that do not
    // increase (duplicates or going back), LiDAR scan starts that do not increase (the first
    // message says which option takes the bag's record time instead), scans more than one scan
    // period away from the newest IMU sample until one is not (kLidarImuClockOffset: the two
    // clocks disagree; the message names the offset seen and the option to set), and the decoders'
    // rejections. A read failure part-way through ends the stream with kBagTruncated. Stamps come
    // from the headers, or from the record time for a topic whose common.lid_stamp /
    // common.imu_stamp says so.
    bool next(SourceEvent* event) override;
    const Diagnostics& diagnostics() const override { return diag_; }
    std::string describe() const override;

    bool lidar_is_livox() const { return lidar_is_livox_; }
    // The per-point time layout of the last decoded PointCloud2 (the first cloud's right after
    // open, which describe() also names).
    const PointTimeLayout& point_time_layout() const { return layout_; }
    // Events delivered so far, per kind.
    std::uint64_t imu_count() const { return imu_count_; }
    std::uint64_t scan_count() const { return scan_count_; }
    std::uint64_t ground_truth_count() const { return gt_count_; }
    // Messages of the selected topics in the bag (for progress reporting).
    std::uint64_t total_messages() const { return cursor_.size(); }

  private:
    BagSource(BagReader reader, const PlumbConfig& cfg);
    bool handle_imu(const BagMessage& m, SourceEvent* event);
    bool handle_lidar(const BagMessage& m, SourceEvent* event);
    bool handle_ground_truth(const BagMessage& m, SourceEvent* event);
    bool clock_offset_ok(const core::Scan& scan, const std::string& topic,
                         const std::string& stamp_hint_text);
    void peek_point_time();

    BagReader reader_;
    PlumbConfig cfg_;
    BagCursor cursor_;
    BagMessage message_;    // reused: its raw buffer keeps its capacity
    PointCloud2Msg cloud_;  // reused decode buffers
    LivoxCustomMsg livox_;
    Diagnostics diag_;
    bool lidar_is_livox_ = false;
    bool has_gt_ = false;
    bool ended_ = false;
    double last_imu_stamp_s_ = -1.0;
    double last_scan_stamp_s_ = -1.0;
    PointTimeLayout layout_;
    bool have_layout_ = false;
    bool clocks_agree_ = false;  // a scan was within one scan period of the newest IMU sample
    std::uint64_t imu_count_ = 0;
    std::uint64_t scan_count_ = 0;
    std::uint64_t gt_count_ = 0;
    std::string describe_;
};

}  // namespace plumb::io
