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
    std::uint64_t rejected() const;  // imu_rejected() + scans_rejected()
    // Health's imu_rejected (reader side): non-finite values, stamps not increasing, malformed
    // wire samples. scans_rejected: clouds refused whole (layout, point_step, missing fields,
    // wrong field type, over capacity, time not increasing). points_nonfinite: NaN / inf points
    // removed from clouds that were delivered.
    std::uint64_t imu_rejected() const;
    std::uint64_t scans_rejected() const;
    std::uint64_t points_nonfinite() const {
        return points_nonfinite_.load(std::memory_order_relaxed);
    }
    std::size_t matched_writers() const;
    bool wait_for_writers(std::size_t n, double timeout_s) const;
    std::string describe() const;

  private:
    DdsInput(const io::PlumbConfig& config, Pipeline* pipeline);
    void on_imu(const io::ImuMsg& msg);
    void on_cloud(const io::PointCloud2Msg& msg);
    void on_livox(const io::LivoxCustomMsg& msg);
    void deliver_scan(const std::string& topic);

    io::PlumbConfig config_;
    Pipeline* pipeline_;
    io::DdsTopics topics_;
    mutable std::mutex diag_mutex_;
    io::Diagnostics diag_;
    std::atomic<std::uint64_t> imu_refused_{0};    // by the decoder or the order check
    std::atomic<std::uint64_t> cloud_refused_{0};  // by the decoder or the order check
    std::atomic<std::uint64_t> points_nonfinite_{0};
    double last_imu_stamp_s_ = -1.0;
    double last_scan_stamp_s_ = -1.0;
    core::Scan scan_;  // decode buffer, reserved once (cloud callback thread)
    std::optional<io::DdsReader<io::ImuMsg>> imu_reader_;
    std::optional<io::DdsReader<io::PointCloud2Msg>> cloud_reader_;
    std::optional<io::DdsReader<io::LivoxCustomMsg>> livox_reader_;
};

class DdsOutput final : public OutputSink {
  public:
    static io::Expected<std::unique_ptr<DdsOutput>> create(const io::DdsParticipant& participant,
                                                           const io::PlumbConfig& config);
    // Reader-side rejections to report in Health (may be null).
    void set_input(const DdsInput* input) {
        std::lock_guard<std::mutex> lock(input_mutex_);
        input_ = input;
    }
    // Before the input is destroyed (any thread): keeps its final counts for the final health.
    void detach_input();
    // Latency statistics for Health (may be null).
    void set_pipeline(const Pipeline* pipeline) { pipeline_ = pipeline; }
    // IMU samples rejected by another input (the CAN reader's bad frames), added to Health's
    // imu_rejected (may be null). Set before the pipeline starts; the owner updates the count.
    void set_extra_imu_rejections(const std::atomic<std::uint64_t>* n) { extra_imu_rejected_ = n; }

    void publish(const OutputRecord& record, const PublishInfo& info) override;
    void publish_cloud(const CloudRecord& cloud) override;
    std::uint64_t clouds_written() const { return clouds_written_; }
    void finish(const CountersSnapshot& counters) override;
    std::uint64_t write_errors() const { return write_errors_; }
    const std::string& last_error() const { return last_error_; }

  private:
    explicit DdsOutput(const io::PlumbConfig& config) : config_(config) {}
    io::HealthSample health(const OutputRecord& r, const CountersSnapshot& c, double latency_ms);
    void note(const io::Status& st);

    io::PlumbConfig config_;
    std::mutex input_mutex_;  // the publisher reads the input's counts, the owner detaches it
    const DdsInput* input_ = nullptr;
    std::uint64_t detached_imu_rejected_ = 0;
    std::uint64_t detached_scans_rejected_ = 0;
    std::uint64_t detached_points_nonfinite_ = 0;
    const Pipeline* pipeline_ = nullptr;
    const std::atomic<std::uint64_t>* extra_imu_rejected_ = nullptr;
    std::optional<io::DdsWriter<io::OdometrySample>> odom_;
    std::optional<io::DdsWriter<io::TransformSample>> tf_;
    std::optional<io::DdsWriter<io::HealthSample>> health_;
    std::optional<io::DdsWriter<io::RegisteredCloudSample>> cloud_;
    io::RegisteredCloudSample cloud_msg_;  // reused: its points keep their capacity
    std::uint64_t clouds_written_ = 0;
    bool have_last_ = false;
    OutputRecord last_;
    double longest_gap_s_ = 0.0;
    std::uint64_t write_errors_ = 0;
    std::string last_error_;
};

}  // namespace plumb::service
