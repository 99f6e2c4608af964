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

// What to do about header stamps that do not increase, for the rejection message.
std::string stamp_hint(std::int64_t header_stamp_ns, const char* key) {
    return std::string(header_stamp_ns == 0 ? "; the header stamps are zero" : "") +
           "; if this driver's header stamps are not usable, set " + key +
           ": record_time to use the bag's record time instead";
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
    if (cfg.common.lid_stamp_source() == StampSource::kRecordTime) {
        source->describe_ += "; lidar stamps: bag record time";
    }
    if (cfg.common.imu_stamp_source() == StampSource::kRecordTime) {
        source->describe_ += "; imu stamps: bag record time";
    }
    if (!source->lidar_is_livox_) source->peek_point_time();
    return source;
}

BagSource::BagSource(BagReader reader, const PlumbConfig& cfg)
    : reader_(std::move(reader)), cfg_(cfg) {}

// The first cloud's per-point time layout, said once in describe() (which plumb replay
// prints before the run) so that a user sees what was chosen without reading every scan.
void BagSource::peek_point_time() {
    // A reader of its own: the stream's reader must not have read (and cached) any chunk yet.
    auto reader = BagReader::open(reader_.path());
    if (!reader) return;
    PointCloud2Msg first;
    bool found = false;
    const Status st = reader->visit({cfg_.common.lid_topic}, [&](const BagMessage& m) {
        found = m.to_pointcloud2(&first);
        return false;  // the first message only
    });
    if (!st || !found) return;
    layout_ = detect_point_time(first, cfg_.preprocess);
    have_layout_ = true;
    describe_ += "; " + describe_point_time(layout_, cfg_.preprocess);
}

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
    const bool record_time = cfg_.common.imu_stamp_source() == StampSource::kRecordTime;
    if (record_time) sample.stamp_s = m.time_s();
    if (last_imu_stamp_s_ >= 0.0 && sample.stamp_s <= last_imu_stamp_s_) {
        diag_.reject(kImuTimeNotIncreasing, m.topic(), sample.stamp_s,
                     (sample.stamp_s == last_imu_stamp_s_
                          ? std::string("duplicate stamp")
                          : "stamp goes back by " + seconds(last_imu_stamp_s_ - sample.stamp_s) +
                                " s (previous " + seconds(last_imu_stamp_s_) + " s)") +
                         (record_time ? std::string()
                                      : stamp_hint(msg->header.stamp_ns, "common.imu_stamp")));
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
    const bool record_time = cfg_.common.lid_stamp_source() == StampSource::kRecordTime;
    std::int64_t header_stamp_ns = 0;
    if (lidar_is_livox_) {
        if (!m.to_livox(&livox_)) {
            diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                         "cannot deserialize " + m.datatype() + " (" +
                             std::to_string(m.raw().size()) + " bytes)");
            return false;
        }
        header_stamp_ns = livox_.header.stamp_ns;
        if (record_time) livox_.header.stamp_ns = m.time_ns();
        ok = decode_livox(livox_, m.topic(), &event->scan, &diag_);
    } else {
        if (!m.to_pointcloud2(&cloud_)) {
            diag_.reject(kMessageUndecodable, m.topic(), m.time_s(),
                         "cannot deserialize " + m.datatype() + " (" +
                             std::to_string(m.raw().size()) + " bytes)");
            return false;
        }
        header_stamp_ns = cloud_.header.stamp_ns;
        if (record_time) cloud_.header.stamp_ns = m.time_ns();
        PointTimeLayout layout;
        ok = decode_pointcloud2(cloud_, cfg_.preprocess, m.topic(), &event->scan, &diag_,
                                cfg_.estimator.deskew_yaw_fallback, &layout);
        if (have_layout_ && layout != layout_) diag_.count(kCloudTimeLayoutChanged);
        if (layout != layout_) layout_ = std::move(layout);
        have_layout_ = true;
    }
    if (!ok) return false;
    event->scan.start_stamp_s += cfg_.common.time_offset_lidar_to_imu_s;
    const double stamp_s = event->scan.start_stamp_s;
    if (last_scan_stamp_s_ >= 0.0 && stamp_s <= last_scan_stamp_s_) {
        diag_.reject(
            kLidarTimeNotIncreasing, m.topic(), stamp_s,
            (stamp_s == last_scan_stamp_s_
                 ? std::string("duplicate scan start stamp")
                 : "scan start goes back by " + seconds(last_scan_stamp_s_ - stamp_s) +
                       " s (previous " + seconds(last_scan_stamp_s_) + " s)") +
                (record_time ? std::string() : stamp_hint(header_stamp_ns, "common.lid_stamp")));
        return false;
    }
    last_scan_stamp_s_ = stamp_s;
    if (imu_count_ > 0 && !clocks_agree_ &&
        !clock_offset_ok(event->scan, m.topic(),
                         record_time || header_stamp_ns != 0
                             ? std::string()
                             : stamp_hint(header_stamp_ns, "common.lid_stamp"))) {
        return false;
    }
    event->kind = EventKind::kScan;
    ++scan_count_;
    return true;
}

// A scan whose time span lies more than one scan period before or after the newest IMU sample
// cannot be on the IMU's clock: in record order the two streams arrive together, so the
// estimator would wait for IMU that never comes, or find the scan older than its whole buffer,
// and never initialise. Refused, with the offset seen and what to set. A clock offset is there
// from the start, so the check runs until the first scan that agrees with the IMU: a later IMU
// outage is the estimator's to handle (extrapolation, correction gap), not a clock problem.
bool BagSource::clock_offset_ok(const core::Scan& scan, const std::string& topic,
                                const std::string& stamp_hint_text) {
    const double period_s = 1.0 / cfg_.preprocess.scan_rate_hz;
    const double start_s = scan.start_stamp_s;
    const double end_s = start_s + scan.duration_s;
    double offset_s = 0.0;  // LiDAR minus IMU
    // A scan arrives after its end, with the IMU samples up to about then: the end against the
    // newest IMU stamp estimates the offset.
    if (start_s - last_imu_stamp_s_ > period_s || last_imu_stamp_s_ - end_s > period_s) {
        offset_s = end_s - last_imu_stamp_s_;
    } else {
        clocks_agree_ = true;
        return true;
    }
    const double suggested_s = cfg_.common.time_offset_lidar_to_imu_s - offset_s;
    diag_.reject(kLidarImuClockOffset, topic, start_s,
                 "the LiDAR clock is " + seconds(std::abs(offset_s)) + " s " +
                     (offset_s > 0.0 ? "ahead of" : "behind") + " the IMU clock (scan " +
                     seconds(start_s) + ".." + seconds(end_s) + " s, newest IMU sample " +
                     seconds(last_imu_stamp_s_) + " s), more than one scan period (" +
                     seconds(period_s) +
                     " s); set common.time_offset_lidar_to_imu: " + seconds(suggested_s) +
                     " (now " + seconds(cfg_.common.time_offset_lidar_to_imu_s) +
                     "), or common.lid_stamp / common.imu_stamp: record_time where a sensor's "
                     "header stamps are on its own clock" +
                     stamp_hint_text);
    return false;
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
