// Configuration of the DDS adapters (DESIGN.md §4): domain, topic names, frames, QoS depths.
// Loaded from the config's `dds` section.
#pragma once

namespace plumb::io {

struct DdsConfig {};

}  // namespace plumb::io
