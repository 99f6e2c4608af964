#include "plumb/service/edge.hpp"

namespace plumb::service {

io::Expected<std::vector<std::unique_ptr<Edge>>> make_edges(const io::PlumbConfig& config,
                                                            bool demo) {
    std::vector<std::unique_ptr<Edge>> edges;
    // DDS first: its outputs are the pose's first consumers, and the CAN heartbeat follows.
    for (auto* make : {&make_dds_edge, &make_can_edge}) {
        auto e = make(config, demo);
        if (!e) return io::Error{e.error()};
        if (*e) edges.push_back(std::move(*e));
    }
    return edges;
}

}  // namespace plumb::service
