// Writes one CSV line per published pose with the steady-clock time of every pipeline stage
// (service.timing_path), for the latency breakdown of bench/scripts/latency.sh. Added as the
// last sink, so its own time is when the other sinks (the DDS writers) are done with the pose.
#pragma once

#include <cstdio>
#include <string>

#include "plumb/io/expected.hpp"
#include "plumb/service/file_sink.hpp"

namespace plumb::service {

class TimingSink final : public FileSink {
  public:
    // Columns, all times steady-clock ns except stamp_ns (scan end, sensor clock):
    //   scan_index, stamp_ns, status, core_ms, pre_ms, points_raw,
    //   arrival_ns  reader thread received the raw cloud (its DDS callback ran)
    //   decoded_ns  the cloud was decoded into points (preprocessing starts)
    //   queued_ns   preprocessed scan entered the scan ring
    //   popped_ns   estimator thread took the scan
    //   trigger_arrival_ns  reader received the event that let the scan be processed (usually
    //               the IMU sample covering the scan end)
    //   trigger_ns  estimator thread took that event
    //   done_ns     estimator finished the scan
    //   publish_ns  publisher thread took the result
    //   sent_ns     the sinks before this one (DDS odometry, tf, health) returned
    static io::Expected<std::unique_ptr<TimingSink>> open(const std::string& path);
    void publish(const OutputRecord& record, const PublishInfo& info) override;

  private:
    explicit TimingSink(std::FILE* f) : FileSink(f) {}
};

}  // namespace plumb::service
