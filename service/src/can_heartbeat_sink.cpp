#include "plumb/service/can_heartbeat_sink.hpp"

#include "plumb/service/health_merge.hpp"

namespace plumb::service {

void CanHeartbeatSink::publish(const OutputRecord& record, const PublishInfo& info) {
    const HeartbeatStatus s = heartbeat_status(record, info.counters);
    sender_->set_status(static_cast<io::HeartbeatLevel>(s.level), s.layout, s.correction_gap_s,
                        s.resets);
}

}  // namespace plumb::service
