// The daemon's DDS edges (built with plumb_io_dds): DdsInput's reader callbacks decode IMU and
// cloud samples with the same decoders and ordering checks as the bag source and push them into
// the pipeline; DdsOutput is the publisher-side sink that writes Odometry, tf and Health.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/decode.hpp"
#include "plumb/io/diagnostics.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/service/pipeline.hpp"

namespace plumb::service {

class DdsInput {
  public:
    // Readers on the configured LiDAR and IMU topics, feeding `pipeline` (which must outlive
    // this object). Nothing is received before create() returns.
    static io::Expected<std::unique_ptr<DdsInput>> create(const io::DdsParticipant& participant,
                                                          const io::PlumbConfig& config,
                                                          Pipeline* pipeline);
    ~DdsInput();
    // Bad samples counted by the decoders, the ordering checks and the readers (malformed wire
    // samples), by reason key (a copy, thread-safe).
    io::Diagnostics diagnostics() const;
    // The per-point time layout of the clouds (decode.hpp), as one log line, when it was found
    // or changed since the version `*seen` names (which is then updated); empty otherwise. The
    // edge polls it and logs the line once.
    std::string point_time_note(std::uint64_t* seen) const;
    std::size_t matched_writers() const;
    bool wait_for_writers(std::size_t n, double timeout_s) const;
    std::string describe() const;

  private:
    DdsInput(const io::PlumbConfig& config, Pipeline* pipeline);
    void on_imu(const io::ImuMsg& msg);
    void on_cloud(const io::PointCloud2Msg& msg);
    void on_livox(const io::LivoxCustomMsg& msg);
    // Decodes under the diagnostics lock and delivers or refuses the scan (both cloud types);
    // `received_ns`: when the reader's callback got the message (the latency breakdown).
    template <class Decode>
    void take_scan(std::int64_t received_ns, Decode&& decode);
    void deliver_scan(const std::string& topic, std::int64_t received_ns);
    // Counts a refusal forward into the pipeline (Health's imu_rejected / scans_rejected): an
    // IMU sample with non-finite values or a stamp not increasing; a cloud refused whole
    // (layout, point_step, missing fields, wrong field type, over capacity, time not
    // increasing). Malformed wire samples are counted by the readers (dropped_counter).
    void refuse_imu();
    void refuse_scan();

    io::PlumbConfig config_;
    Pipeline* pipeline_;
    io::DdsTopics topics_;
    mutable std::mutex diag_mutex_;
    io::Diagnostics diag_;
    std::uint64_t nonfinite_counted_ = 0;  // of the decoders' count, already handed on
    double last_imu_stamp_s_ = -1.0;
    double last_scan_stamp_s_ = -1.0;
    io::PointTimeLayout layout_;        // of the last decoded cloud (under diag_mutex_)
    std::uint64_t layout_version_ = 0;  // bumped when layout_ changes
    core::Scan scan_;                   // decode buffer, reserved once (cloud callback thread)
    std::optional<io::DdsReader<io::ImuMsg>> imu_reader_;
    std::optional<io::DdsReader<io::PointCloud2Msg>> cloud_reader_;
    std::optional<io::DdsReader<io::LivoxCustomMsg>> livox_reader_;
};

// The Health message of one record and what travelled with it: level and bits from
// merge_health (the CAN heartbeat's too), counts, latency. `longest_gap_s`: the run's so far.
io::HealthSample make_health_sample(const OutputRecord& record, const PublishInfo& info,
                                    const std::string& frame_id, double longest_gap_s);

class DdsOutput final : public OutputSink {
  public:
    static io::Expected<std::unique_ptr<DdsOutput>> create(const io::DdsParticipant& participant,
                                                           const io::PlumbConfig& config);
    void publish(const OutputRecord& record, const PublishInfo& info) override;
    void publish_cloud(const CloudRecord& cloud) override;
    std::uint64_t clouds_written() const { return clouds_written_; }
    void finish(const CountersSnapshot& counters) override;
    std::uint64_t write_errors() const { return write_errors_; }
    const std::string& last_error() const { return last_error_; }

  private:
    explicit DdsOutput(const io::PlumbConfig& config) : config_(config) {}
    // Health from the record and what travelled with it (merge_health: the same level and bits
    // as the CAN heartbeat).
    io::HealthSample health(const OutputRecord& r, const PublishInfo& info);
    void note(const io::Status& st);

    io::PlumbConfig config_;
    std::optional<io::DdsWriter<io::OdometrySample>> odom_;
    std::optional<io::DdsWriter<io::TransformSample>> tf_;
    std::optional<io::DdsWriter<io::HealthSample>> health_;
    std::optional<io::DdsWriter<io::RegisteredCloudSample>> cloud_;
    io::RegisteredCloudSample cloud_msg_;  // reused: its points keep their capacity
    std::uint64_t clouds_written_ = 0;
    bool have_last_ = false;
    OutputRecord last_;
    PublishInfo last_info_;
    double longest_gap_s_ = 0.0;
    std::uint64_t write_errors_ = 0;
    std::string last_error_;
};

}  // namespace plumb::service
