// Decoders from wire messages to the core's plain structs. Pure functions without ROS or any
// transport: the bag reader and the DDS readers share them. A bad message returns false and is
// counted in `diag` under a stable reason key with a message naming the topic and stamp; it never
// throws. Point filtering (blind, range, every n-th point, voxel grid) is preprocessing, not
// decoding: every finite point is delivered.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/core/types.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/diagnostics.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io {

// Reason keys, shared with the tests and the manifest.
inline constexpr const char* kCloudMissingTimeField = "cloud_missing_time_field";
inline constexpr const char* kCloudNoPointTime = "cloud_no_point_time";  // allowed, counted
inline constexpr const char* kCloudMissingXyz = "cloud_missing_xyz_field";
inline constexpr const char* kCloudBadFieldType = "cloud_bad_field_type";
inline constexpr const char* kCloudBadPointStep = "cloud_bad_point_step";
inline constexpr const char* kCloudBadDataSize = "cloud_bad_data_size";
inline constexpr const char* kCloudBigEndian = "cloud_big_endian";
inline constexpr const char* kCloudTimeOutOfRange = "cloud_time_out_of_range";
inline constexpr const char* kCloudEmpty = "cloud_empty";
inline constexpr const char* kCloudNonfinitePoints = "cloud_nonfinite_points";     // counted
inline constexpr const char* kLivoxPointNumMismatch = "livox_point_num_mismatch";  // counted
inline constexpr const char* kImuNonfinite = "imu_nonfinite";
inline constexpr const char* kCloudTimeLayoutMismatch = "cloud_time_layout_mismatch";

// How a PointCloud2 carries per-point time.
enum class PointTimeEncoding : std::uint8_t {
    kNone = 0,  // no per-point time field
    kOffset,    // one field: an offset from the header stamp in `unit` (Velodyne time, Ouster t)
    kAbsolute,  // one field: an absolute time in `unit` (Hesai timestamp, float64 s)
    kSplit,     // two integer fields: absolute seconds and nanoseconds (Luminar time_sec/nsec)
};

// The per-point time layout chosen for one cloud: configured, or detected by field name when
// the configured (or the type's default) field is absent. The caller logs it once (when it
// changes), with describe_point_time.
struct PointTimeLayout {
    PointTimeEncoding encoding = PointTimeEncoding::kNone;
    std::string field;                  // the time field (the seconds field of a split pair)
    std::string nsec_field;             // kSplit only
    std::uint8_t datatype = 0;          // of `field` (PointFieldType)
    TimeUnit unit = TimeUnit::kSecond;  // of `field` (kOffset, kAbsolute)
    bool detected = false;              // found by name: the configured field was absent
    ScanStamp scan_stamp = ScanStamp::kAuto;

    bool operator==(const PointTimeLayout& o) const {
        return encoding == o.encoding && field == o.field && nsec_field == o.nsec_field &&
               datatype == o.datatype && unit == o.unit && detected == o.detected &&
               scan_stamp == o.scan_stamp;
    }
    bool operator!=(const PointTimeLayout& o) const { return !(*this == o); }
};

// The layout decode_pointcloud2 uses for `msg` under `cfg`:
// - preprocess.time_field (or the type's default) when the cloud has it: an offset in
//   cfg.timestamp_unit, absolute with cfg.time_absolute or the Hesai type, and a split pair when
//   cfg.time_field_nsec names the nanosecond field (or the field ends in `_sec` and the cloud
//   has the matching `_nsec` field);
// - otherwise, only when preprocess.time_field is empty, the first of `time`, `t`,
//   `offset_time`, `timestamp`, `time_sec`+`time_nsec` the cloud has, with the unit its type
//   implies: float fields are offsets in seconds, or absolute when the first point's value
//   exceeds 1e6 (no sweep lasts 11 days), then in epoch s, ms, us or ns by magnitude; 32-bit
//   integer fields are offsets in nanoseconds (Ouster t, Livox offset_time);
// - otherwise kNone.
PointTimeLayout detect_point_time(const PointCloud2Msg& msg, const PreprocessConfig& cfg);

// One line for the log, e.g. "per-point time: time_sec (uint32, s) + time_nsec (uint32, ns),
// absolute, detected (no field 'time'); scan stamp: auto".
std::string describe_point_time(const PointTimeLayout& layout, const PreprocessConfig& cfg);

// The per-point time field a LiDAR type carries by default (cfg.time_field overrides it):
// Velodyne "time", Ouster "t", Hesai "timestamp", generic and Livox "time".
std::string default_time_field(LidarType type);

// A scan is refused when its per-point offsets span more than this, since that means the
// configured timestamp_unit does not match the driver (e.g. Ouster ns read as seconds): the
// limit is three sweep periods, and never below 1 s.
double max_scan_duration_s(const PreprocessConfig& cfg);

// PointCloud2 in any driver's layout. Field names come from `cfg` (x, y, z, intensity, ring and
// the time field) and are looked up in the message, so any field order, offset and numeric type
// is accepted; x, y, z must be float32 or float64. Per-point time follows detect_point_time
// (the layout used is written to `layout` when it is not null). Each point's time relative to
// the header stamp (its offset, or its absolute time minus the stamp) then gives the scan by
// cfg.scan_stamp: auto, out->start_stamp_s is the header stamp, moved back to the earliest point
// when a relative time is negative (drivers that stamp the scan end); first_point, the header
// stamp is the earliest point's time; last_point, it is the latest point's time; absolute, the
// scan starts at the earliest absolute point time whatever the header says (an offset layout is
// then refused as kCloudTimeLayoutMismatch). Every point's time_s is >= 0 and duration_s is the
// largest.
// Without the time field the scan is refused (kCloudMissingTimeField) unless
// `allow_missing_time` (EstimatorConfig::deskew_yaw_fallback): then it is delivered with
// has_point_time = false and all times 0, and counted under kCloudNoPointTime.
// Points with a non-finite coordinate or time are dropped and counted (kCloudNonfinitePoints).
bool decode_pointcloud2(const PointCloud2Msg& msg, const PreprocessConfig& cfg,
                        const std::string& topic, core::Scan* out, Diagnostics* diag,
                        bool allow_missing_time = false, PointTimeLayout* layout = nullptr);

// Livox CustomMsg: start = header stamp and time_s = offset_time, as FAST-LIO2 reads it.
// timebase is not used: livox_ros_driver stamps the header from it, and drivers without time
// sync fill it in the device clock, which the IMU does not share. intensity = reflectivity,
// ring = line; tags are kept (filtering by tag is preprocessing). Offsets spanning more than
// 1 s are refused (kCloudTimeOutOfRange).
bool decode_livox(const LivoxCustomMsg& msg, const std::string& topic, core::Scan* out,
                  Diagnostics* diag);

// sensor_msgs/Imu: stamp, angular velocity and linear acceleration as sent (acc units are
// detected later by the initializer). Refused when a value is not finite.
bool decode_imu(const ImuMsg& msg, const std::string& topic, core::ImuSample* out,
                Diagnostics* diag);

}  // namespace plumb::io
