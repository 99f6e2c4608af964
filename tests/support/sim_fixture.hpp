// Short simulated drives for the tests of the simulator and of what reads its output.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "plumb/io/sim/simulator.hpp"

namespace plumb::sim::test {

// Half a second (by default) of a dynamic-start vehicle drive through the urban scene.
inline SimSpec short_spec(LidarKind lidar, double duration_s = 0.5) {
    SimSpec s;
    s.lidar = lidar;
    s.scene = SceneKind::kUrban;
    s.motion = MotionKind::kVehicle;
    s.start = StartKind::kDynamic;
    s.duration_s = duration_s;
    s.seed = 21;
    return s;
}

// A handheld walk through the indoor hall seen by a VLP-16: the replay tests' drive.
inline SimSpec hall_walk_spec(double duration_s, std::uint64_t seed) {
    SimSpec s;
    s.scene = SceneKind::kHall;
    s.motion = MotionKind::kHandheld;
    s.lidar = LidarKind::kVlp16;
    s.duration_s = duration_s;
    s.seed = seed;
    return s;
}

// Every event the simulator produces for `spec`, in order.
inline std::vector<io::SourceEvent> drain(const SimSpec& spec) {
    auto sim = Simulator::create(spec);
    EXPECT_TRUE(sim.ok()) << sim.error();
    std::vector<io::SourceEvent> out;
    if (!sim.ok()) return out;
    io::SourceEvent ev;
    while ((*sim)->next(&ev)) out.push_back(ev);
    return out;
}

}  // namespace plumb::sim::test
