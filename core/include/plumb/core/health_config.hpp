// Configuration of the health monitor (DESIGN.md §3): the matched switch trigger, divergence
// limits and the reset policy. Loaded from the config's `health` section.
#pragma once

namespace plumb::core {

struct HealthConfig {};

}  // namespace plumb::core
