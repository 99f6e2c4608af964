// The daemon's field I/O around the pipeline, one Edge per transport (DDS, SocketCAN): each is
// built from the config, puts its sinks on the pipeline before it starts, starts its inputs
// after, is polled by plumbd's main loop for what to log, and stops in order at shutdown. The
// transports a build lacks are simply not in the list (make_edges), so plumbd's main knows
// none of them by name.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/source.hpp"
#include "plumb/service/log.hpp"
#include "plumb/service/pipeline.hpp"

namespace plumb::service {

// Writes one simulated event onto a transport (the demo publishes the way a sensor would).
// Returns false when the transport refused it.
using DemoWriter = std::function<bool(const io::SourceEvent& event, std::int64_t stamp_ns)>;

class Edge {
  public:
    virtual ~Edge() = default;
    virtual std::string name() const = 0;
    // Before Pipeline::start(): the edge's outputs become sinks of `pipeline`.
    virtual io::Status attach_outputs(Pipeline& pipeline) = 0;
    // After Pipeline::start(): readers that push into the pipeline's rings.
    virtual io::Status start_inputs(Pipeline& pipeline, Logger& logger) = 0;
    // The demo's way onto this transport (empty function: the edge carries no sensor input).
    // Clouds go out in `lidar_frame`. Blocks at most `timeout_s` for the edge's own readers to
    // match.
    virtual DemoWriter demo_writer(const std::string& lidar_frame, double timeout_s) {
        static_cast<void>(lidar_frame);
        static_cast<void>(timeout_s);
        return {};
    }
    // Called when the demo's writer is done (waits for its samples to be delivered).
    virtual void demo_done() {}
    // Main-loop tick (not real-time): log what the inputs counted since the last tick.
    virtual void poll(Logger& logger) { static_cast<void>(logger); }
    // Shutdown, in this order: inputs stop (no more pushes), the pipeline drains, outputs stop
    // (after the final health went out).
    virtual void stop_inputs() {}
    virtual void stop_outputs() {}
};

// Every transport this build has, configured for `config` (demo: the demo's own loop).
// An error names the transport and stops plumbd before READY.
io::Expected<std::vector<std::unique_ptr<Edge>>> make_edges(const io::PlumbConfig& config,
                                                            bool demo);

// Each transport's factory, defined by its own file when the build has it (edge_dds.cpp,
// edge_can.cpp); make_edges calls those that exist.
io::Expected<std::unique_ptr<Edge>> make_dds_edge(const io::PlumbConfig& config, bool demo);
io::Expected<std::unique_ptr<Edge>> make_can_edge(const io::PlumbConfig& config, bool demo);

}  // namespace plumb::service
