// A simulated drive written into a ROS1 bag (or a rosbag2 sqlite3 folder or MCAP file), with its
// ground truth as TUM beside it: what `plumb sim` writes and what the test fixtures read. The
// simulator itself (plumb_io_sim) knows nothing of bags.
#pragma once

#include <string>

#include "plumb/io/bag.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/sim/simulator.hpp"

namespace plumb::bench {

const char* to_string(io::BagCompression c);
io::Expected<io::BagCompression> parse_compression(const std::string& name);
// `plumb sim --format`: "bag" (ROS1), "db3" (rosbag2 sqlite3 folder), "mcap".
const char* format_name(io::BagStorage s);
io::Expected<io::BagStorage> parse_format(const std::string& name);

// Drains a simulator into a bag (LiDAR, IMU and /ground_truth topics of the rig) and writes the
// ground truth of the IMU frame next to it as TUM (X.bag -> X.gt.tum). `storage` kRos1 writes
// today's ROS1 bag (compression applies to it only); kSqlite3 makes the folder bag_path,
// kMcap the file, both CDR, with /ground_truth as nav_msgs/Odometry (child frame imu_link)
// because ROS 2's PoseStamped has no CDR codec here; the pose is the same.
io::Expected<sim::SimSummary> simulate_to_bag(
    const sim::SimSpec& spec, const std::string& bag_path,
    io::BagCompression compression = io::BagCompression::kNone,
    io::BagStorage storage = io::BagStorage::kRos1);
std::string ground_truth_path(const std::string& bag_path);

}  // namespace plumb::bench
