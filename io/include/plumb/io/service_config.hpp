// Configuration of the daemon's pipeline (DESIGN.md §5): ring capacities, logging, scheduling,
// watchdog. Loaded from the config's `service` section.
#pragma once

namespace plumb::io {

struct ServiceConfig {};

}  // namespace plumb::io
