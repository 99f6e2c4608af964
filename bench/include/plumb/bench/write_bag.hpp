// A simulated drive written into a ROS1 bag, with its ground truth as TUM beside it: what
// `plumb sim` writes and what the test fixtures read. The simulator itself (plumb_io_sim) knows
// nothing of bags.
#pragma once

#include <string>

#include "plumb/io/bag.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/sim/simulator.hpp"

namespace plumb::bench {

const char* to_string(io::BagCompression c);
io::Expected<io::BagCompression> parse_compression(const std::string& name);

// Drains a simulator into a ROS1 bag (LiDAR, IMU and /ground_truth topics of the rig) and writes
// the ground truth of the IMU frame next to it as TUM (X.bag -> X.gt.tum).
io::Expected<sim::SimSummary> simulate_to_bag(
    const sim::SimSpec& spec, const std::string& bag_path,
    io::BagCompression compression = io::BagCompression::kNone);
std::string ground_truth_path(const std::string& bag_path);

}  // namespace plumb::bench
