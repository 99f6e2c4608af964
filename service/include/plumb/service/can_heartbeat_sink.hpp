// Hands each record's health to the CAN heartbeat sender (set_status is lock-free), on the
// publisher thread like every other output. Level from merge_health, as DDS Health's.
#pragma once

#include "plumb/io/can_socket.hpp"
#include "plumb/service/pipeline.hpp"

namespace plumb::service {

class CanHeartbeatSink final : public OutputSink {
  public:
    explicit CanHeartbeatSink(io::CanHeartbeatSender* sender) : sender_(sender) {}
    void publish(const OutputRecord& record, const PublishInfo& info) override;

  private:
    io::CanHeartbeatSender* sender_;
};

}  // namespace plumb::service
