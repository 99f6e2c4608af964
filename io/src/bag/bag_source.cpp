#include "plumb/io/bag_source.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "plumb/io/decode.hpp"

namespace plumb::io {
namespace {

std::string list_topics(const BagReader& reader) {
    std::string out;
    for (const auto& t : reader.topics()) {
        if (!out.empty()) out += ", ";
        out += t.topic + " (" + t.datatype + ", " + std::to_string(t.count) + ")";
    }
    return out.empty() ? std::string("none") : out;
}

// The bag's entry for a topic the config names (with `key`), or an error listing its topics.
Expected<BagTopicInfo> find_topic(const BagReader& reader, const std::string& path,
                                  const char* what, const std::string& topic, const char* key) {
    auto info = reader.topic(topic);
    if (!info) {
        return Error{"bag '" + path + "': " + what + " topic '" + topic + "' (" + key +
                     ") is not in the bag; its topics are: " + list_topics(reader)};
    }
    return std::move(*info);
}

bool is_livox_type(const std::string& datatype) {
    return datatype == kLivoxCustomType || datatype == kLivoxCustomType2;
}

std::string seconds(double s) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), "%.9f", s);
    return buf;
}

}  // namespace

Expected<std::unique_ptr<BagSource>> BagSource::open(const std::string& path,
                                                     const PlumbConfig& cfg) {
    auto reader = BagReader::open(path);
    if (!reader) return Error{reader.error()};

    const std::string& lid = cfg.common.lid_topic;
    const auto lid_info = find_topic(*reader, path, "LiDAR", lid, "common.lid_topic");
    if (!lid_info) return Error{lid_info.error()};
    if (lid_info->datatype != kPointCloud2Type && !is_livox_type(lid_info->datatype)) {
        return Error{"bag '" + path + "': LiDAR topic '" + lid + "' has type " +
                     lid_info->datatype + "; expected " + kPointCloud2Type + " or " +
                     kLivoxCustomType};
    }
    if (is_livox_type(lid_info->datatype) && lid_info->md5sum != kLivoxCustomMd5) {
        return Error{"bag '" + path + "': LiDAR topic '" + lid + "' is " + lid_info->datatype +
                     " with MD5 " + lid_info->md5sum + ", not the livox_ros_driver layout " +
                     kLivoxCustomMd5};
    }
    // An empty IMU topic (layout lidar_only) reads no IMU, whatever the bag holds.
    const std::string& imu = cfg.common.imu_topic;
    std::string imu_text = "none";
    if (!imu.empty()) {
        const auto imu_info = find_topic(*reader, path, "IMU", imu, "common.imu_topic");
        if (!imu_info) return Error{imu_info.error()};
        if (imu_info->datatype != kImuType) {
            return Error{"bag '" + path + "': IMU topic '" + imu + "' has type " +
                         imu_info->datatype + "; expected " + kImuType};
        }
        imu_text = imu + " (" + std::to_string(imu_info->count) + ")";
    }

    auto source = std::unique_ptr<BagSource>(new BagSource(std::move(*reader), cfg));
    source->lidar_is_livox_ = is_livox_type(lid_info->datatype);
    std::vector<std::string> topics = {lid};
    if (!imu.empty()) topics.push_back(imu);
    const std::string& gt = cfg.common.gt_topic;
    std::string gt_text = "none";
    if (!gt.empty()) {
        const auto gt_info = source->reader_.topic(gt);
        if (!gt_info ||
            (gt_info->datatype != kPoseStampedType && gt_info->datatype != kOdometryType)) {
            // Ground truth only serves evaluation: replay goes on without it.
            source->diag_.reject(kGtTopicMissing, gt, 0.0,
                                 gt_info ? "ground-truth topic has type " + gt_info->datatype +
                                               ", expected PoseStamped or Odometry"
                                         : "ground-truth topic (common.gt_topic) is not in "
                                           "the bag; its topics are: " +
                                               list_topics(source->reader_));
            gt_text = "missing";
        } else {
            source->has_gt_ = true;
            topics.push_back(gt);
            gt_text = gt + " (" + gt_info->datatype + ", " + std::to_string(gt_info->count) + ")";
        }
    }
    source->cursor_ = source->reader_.read(topics);
    source->describe_ = "bag " + path + ": lidar " + lid + " (" + lid_info->datatype + ", " +
                        std::to_string(lid_info->count) + "), imu " + imu_text + ", ground truth " +
                        gt_text;
    return source;
}

BagSource::BagSource(BagReader reader, const PlumbConfig& cfg)
    : reader_(std::move(reader)), cfg_(cfg) {}

std::string BagSource::describe() const { return describe_; }

bool BagSource::next(SourceEvent* event) {
    while (!ended_) {
        if (!cursor_.next(&message_)) {
            ended_ = true;
            if (cursor_.failed()) {
                const double last_s = std::max(last_imu_stamp_s_, last_scan_stamp_s_);
                diag_.reject(kBagTruncated, reader_.path(), last_s, cursor_.error());
            }
            return false;
        }
        const std::string& topic = message_.topic();
        bool delivered = false;
        if (!cfg_.common.imu_topic.empty() && topic == cfg_.common.imu_topic) {
            delivered = handle_imu(message_, event);
        } else if (topic == cfg_.common.lid_topic) {
            delivered = handle_lidar(message_, event);
        } else if (has_gt_ && topic == cfg_.common.gt_topic) {
            delivered = handle_ground_truth(message_, event);
        }
        if (delivered) return true;
    }
    return false;
}

bool BagSource::handle_imu(const BagMessage& m, SourceEvent* event) {
    const auto msg = m.as_imu();
    if (!msg) {
        diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                     "cannot deserialize " + m.datatype() + " (" + std::to_string(m.raw().size()) +
                         " bytes)");
        return false;
    }
    core::ImuSample sample;
    if (!decode_imu(*msg, m.topic(), &sample, &diag_)) return false;
    if (last_imu_stamp_s_ >= 0.0 && sample.stamp_s <= last_imu_stamp_s_) {
        diag_.reject(kImuTimeNotIncreasing, m.topic(), sample.stamp_s,
                     sample.stamp_s == last_imu_stamp_s_
                         ? std::string("duplicate stamp")
                         : "stamp goes back by " + seconds(last_imu_stamp_s_ - sample.stamp_s) +
                               " s (previous " + seconds(last_imu_stamp_s_) + " s)");
        return false;
    }
    last_imu_stamp_s_ = sample.stamp_s;
    event->kind = EventKind::kImu;
    event->imu = sample;
    // REP 145: orientation_covariance[0] == -1 means the sensor gives no orientation.
    const double q_norm = msg->orientation.norm();
    event->imu_orientation_valid = msg->orientation_covariance[0] != -1.0 &&
                                   std::isfinite(q_norm) && std::abs(q_norm - 1.0) < 1e-3;
    event->imu_orientation = event->imu_orientation_valid ? msg->orientation.normalized()
                                                          : Eigen::Quaterniond::Identity();
    ++imu_count_;
    return true;
}

bool BagSource::handle_lidar(const BagMessage& m, SourceEvent* event) {
    bool ok = false;
    if (lidar_is_livox_) {
        if (!m.to_livox(&livox_)) {
            diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                         "cannot deserialize " + m.datatype() + " (" +
                             std::to_string(m.raw().size()) + " bytes)");
            return false;
        }
        ok = decode_livox(livox_, m.topic(), &event->scan, &diag_);
    } else {
        if (!m.to_pointcloud2(&cloud_)) {
            diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                         "cannot deserialize " + m.datatype() + " (" +
                             std::to_string(m.raw().size()) + " bytes)");
            return false;
        }
        ok = decode_pointcloud2(cloud_, cfg_.preprocess, m.topic(), &event->scan, &diag_,
                                cfg_.estimator.deskew_yaw_fallback);
    }
    if (!ok) return false;
    event->scan.start_stamp_s += cfg_.common.time_offset_lidar_to_imu_s;
    const double stamp_s = event->scan.start_stamp_s;
    if (last_scan_stamp_s_ >= 0.0 && stamp_s <= last_scan_stamp_s_) {
        diag_.reject(kLidarTimeNotIncreasing, m.topic(), stamp_s,
                     stamp_s == last_scan_stamp_s_
                         ? std::string("duplicate scan start stamp")
                         : "scan start goes back by " + seconds(last_scan_stamp_s_ - stamp_s) +
                               " s (previous " + seconds(last_scan_stamp_s_) + " s)");
        return false;
    }
    last_scan_stamp_s_ = stamp_s;
    event->kind = EventKind::kScan;
    ++scan_count_;
    return true;
}

bool BagSource::handle_ground_truth(const BagMessage& m, SourceEvent* event) {
    GroundTruthPose pose;
    if (const auto ps = m.as_pose_stamped()) {
        pose.stamp_s = ps->header.stamp_s();
        pose.pos_world_m = ps->position_m;
        pose.q_world_body = ps->orientation;
    } else if (const auto odom = m.as_odometry()) {
        pose.stamp_s = odom->header.stamp_s();
        pose.pos_world_m = odom->position_m;
        pose.q_world_body = odom->orientation;
    } else {
        diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                     "cannot deserialize " + m.datatype() + " (" + std::to_string(m.raw().size()) +
                         " bytes)");
        return false;
    }
    const double q_norm = pose.q_world_body.norm();
    if (!pose.pos_world_m.allFinite() || !std::isfinite(q_norm) || q_norm < 1e-6) {
        diag_.reject(kGtNonfinite, m.topic(), pose.stamp_s,
                     "position is not finite or the quaternion is not a rotation");
        return false;
    }
    pose.q_world_body.normalize();
    event->kind = EventKind::kGroundTruth;
    event->ground_truth = pose;
    ++gt_count_;
    return true;
}

}  // namespace plumb::io
