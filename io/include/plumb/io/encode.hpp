// Encoders from core scans and IMU samples to the exact wire layouts of the common drivers, for
// the simulator and `plumb play`. The header stamp is the scan start (what the Velodyne and
// Ouster ROS1 drivers stamp); callers pass header.stamp_ns = scan.start_stamp_s in ns.
//
// Layouts (offsets in bytes, little endian, height 1, row_step = width * point_step):
// - Velodyne (velodyne_pointcloud PointcloudXYZIRT, fields appended without padding by
//   PointCloud2Modifier): x 0, y 4, z 8, intensity 12 float32; ring 16 uint16; time 18 float32
//   (s from scan start); point_step 22.
// - Ouster (ouster_ros ROS1 Point, a 16-byte aligned PCL struct): x 0, y 4, z 8 float32 (+4
//   pad), intensity 16 float32, t 20 uint32 (ns from scan start), reflectivity 24 uint16,
//   ring 26 uint16, ambient 28 uint16 (+2 pad), range 32 uint32 (mm); point_step 48.
// - Hesai (HesaiLidar ROS1 PPoint, 16-byte aligned PCL struct): x 0, y 4, z 8 float32 (+4 pad),
//   intensity 16 float32 (+4 pad), timestamp 24 float64 (absolute s), ring 32 uint16;
//   point_step 48.
// - Luminar (as its ROS1 driver writes it): x 0, y 4, z 8 float32 (+4 pad), intensity 16
//   float32, time_sec 20 uint32, time_nsec 24 uint32 (absolute time of the point, split),
//   laser_id 28 uint16 (= ring) (+2 pad); point_step 32. The point times are the given header
//   stamp plus time_s; the header is then stamped at the LATEST point, as the driver does.
// - Livox CustomMsg: timebase = header stamp, offset_time ns from it, x y z, reflectivity =
//   intensity clamped to [0, 255], tag 0x10 (normal return, as FAST-LIO2 accepts), line = ring.
#pragma once

#include "plumb/core/types.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io {

PointCloud2Msg encode_velodyne(const core::Scan& scan, const Header& header);
PointCloud2Msg encode_ouster(const core::Scan& scan, const Header& header);
PointCloud2Msg encode_hesai(const core::Scan& scan, const Header& header);
PointCloud2Msg encode_luminar(const core::Scan& scan, const Header& header);
LivoxCustomMsg encode_livox(const core::Scan& scan, const Header& header);
// Orientation is marked as not provided (orientation_covariance[0] = -1, REP 145); covariances
// otherwise zero ("unknown").
ImuMsg encode_imu(const core::ImuSample& s, const Header& header);

}  // namespace plumb::io
