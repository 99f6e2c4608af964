// A build without SocketCAN (no plumb_io_can): a config that asks for CAN is refused.
#include "plumb/service/edge.hpp"

namespace plumb::service {

io::Expected<std::unique_ptr<Edge>> make_can_edge(const io::PlumbConfig& config, bool demo) {
    static_cast<void>(demo);
    if (config.can.enabled || config.can.heartbeat.enabled) {
        return io::Error{"built without SocketCAN: can.enabled and can.heartbeat.enabled need it"};
    }
    return std::unique_ptr<Edge>();
}

}  // namespace plumb::service
