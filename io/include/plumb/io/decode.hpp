// Decoders from wire messages to the core's plain structs. Pure functions without ROS or any
// transport: the bag reader and the DDS readers share them. A bad message returns false and is
// counted in `diag` under a stable reason key with a message naming the topic and stamp; it never
// throws. Point filtering (blind, range, every n-th point, voxel grid) is preprocessing, not
// decoding: every finite point is delivered.
#pragma once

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

// The per-point time field a LiDAR type carries by default (cfg.time_field overrides it):
// Velodyne "time", Ouster "t", Hesai "timestamp", generic and Livox "time".
std::string default_time_field(LidarType type);

// A scan is refused when its per-point offsets span more than this, since that means the
// configured timestamp_unit does not match the driver (e.g. Ouster ns read as seconds): the
// limit is three sweep periods, and never below 1 s.
double max_scan_duration_s(const PreprocessConfig& cfg);

// PointCloud2 in the Velodyne, Ouster, Hesai or generic layout. Field names come from `cfg`
// (x, y, z, intensity, ring and the time field) and are looked up in the message, so any field
// order, offset and numeric type is accepted; x, y, z must be float32 or float64. The time field
// is converted with cfg.timestamp_unit; it is an offset from the header stamp, or an absolute
// time when cfg.time_absolute is set or the type is Hesai. out->start_stamp_s is the header
// stamp, moved back to the earliest point when offsets are negative (drivers that stamp the scan
// end), so every point's time_s is >= 0; duration_s is the largest offset.
// Without the time field the scan is refused (kCloudMissingTimeField) unless
// `allow_missing_time` (EstimatorConfig::deskew_yaw_fallback): then it is delivered with
// has_point_time = false and all times 0, and counted under kCloudNoPointTime.
// Points with a non-finite coordinate or time are dropped and counted (kCloudNonfinitePoints).
bool decode_pointcloud2(const PointCloud2Msg& msg, const PreprocessConfig& cfg,
                        const std::string& topic, core::Scan* out, Diagnostics* diag,
                        bool allow_missing_time = false);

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
