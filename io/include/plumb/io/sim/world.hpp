// The four simulated scenes with their routes. Objects are placed at random (by seed) but
// never within a clearance of the route the motion will ride, so a vehicle, walker or robot
// never drives through a wall.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/io/expected.hpp"
#include "plumb/io/sim/scene.hpp"
#include "plumb/io/sim/trajectory.hpp"

namespace plumb::sim {

enum class SceneKind { kUrban, kHall, kCampus, kCorridor, kTunnel };

const char* to_string(SceneKind s);
io::Expected<SceneKind> parse_scene(const std::string& name);

struct World {
    Scene scene;
    PlanarPath path;
};

// urban: a street grid (120 m pitch) with facades, poles, trees and parked cars on ground whose
// height varies by tens of metres; the vehicle loops the streets, walkers the sidewalks.
// hall: an indoor box with a pillar grid, roof beams and machines (a car park for the vehicle).
// campus: buildings, trees, lamp posts and low walls on gently rolling ground, along a
// polygonal loop with turns of 48-70 deg. corridor: a long narrow corridor whose ends stay out of
// range, with sparse wall and ceiling fittings: its axis is weakly constrained. tunnel: the same
// shell with nothing on it, uniform along x: exactly degenerate along its axis (LiDAR
// corrections cannot fix the position along it; a divergence test scene).
// path_length_m: how far the motion will travel (the path and the scene cover it).
io::Expected<World> build_world(SceneKind scene, MotionKind motion, std::uint64_t seed,
                                double path_length_m);

}  // namespace plumb::sim
