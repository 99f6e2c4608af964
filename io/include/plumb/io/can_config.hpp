// Configuration of the SocketCAN input and heartbeat (DESIGN.md §4): interface, IMU frame map,
// heartbeat frame. Loaded from the config's `can` section.
#pragma once

namespace plumb::io {

struct CanConfig {};

}  // namespace plumb::io
