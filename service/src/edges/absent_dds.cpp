// A build without Cyclone DDS (no plumb_io_dds): no DDS edge; only --demo can run, its
// simulator pushing straight into the rings.
#include "plumb/service/edge.hpp"

namespace plumb::service {

io::Expected<std::unique_ptr<Edge>> make_dds_edge(const io::PlumbConfig& config, bool demo) {
    static_cast<void>(config);
    if (!demo) return io::Error{"built without Cyclone DDS: only --demo is available"};
    return std::unique_ptr<Edge>();
}

}  // namespace plumb::service
