// The DDS edge: Odometry, Health, tf (and the registered cloud) out through DdsOutput; LiDAR
// and IMU in through DdsInput's readers; the demo publishes its simulated sensors on the same
// topics, so it exercises the field path end to end. Compiled when plumb_io_dds exists.
#include "plumb/io/dds.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>

#include "plumb/io/encode.hpp"
#include "plumb/service/dds_io.hpp"
#include "plumb/service/edge.hpp"

namespace plumb::service {

namespace {

// A dense sweep (3 MB for 64 beams) arrives as one burst. A receive socket smaller than that
// drops fragments whenever Cyclone's receive thread is late, and each repair waits for a
// heartbeat and a NACK. The kernel caps every socket at net.core.rmem_max.
void warn_small_receive_buffer(Logger& logger) {
    constexpr long kWantRmemB = 4L << 20;
    long rmem_max_b = 0;
    std::ifstream("/proc/sys/net/core/rmem_max") >> rmem_max_b;
    if (rmem_max_b > 0 && rmem_max_b < kWantRmemB) {
        logger.log(LogLevel::kWarn,
                   "net.core.rmem_max is " + std::to_string(rmem_max_b) +
                       " B: DDS receive sockets cannot reach the 4 MiB a dense cloud burst "
                       "needs, expect 100+ ms latency spikes on lost fragments (sysctl -w "
                       "net.core.rmem_max=4194304)");
    }
}

class DdsEdge final : public Edge {
  public:
    DdsEdge(const io::PlumbConfig& config, io::DdsParticipant participant)
        : config_(config), participant_(std::move(participant)) {}

    std::string name() const override { return "dds"; }

    io::Status attach_outputs(Pipeline& pipeline) override {
        auto out = DdsOutput::create(participant_, config_);
        if (!out) return io::Error{"DDS output: " + out.error()};
        output_ = std::move(*out);
        pipeline.add_sink(output_.get());
        return io::Ok{};
    }

    io::Status start_inputs(Pipeline& pipeline, Logger& logger) override {
        auto in = DdsInput::create(participant_, config_, &pipeline);
        if (!in) return io::Error{"DDS input: " + in.error()};
        input_ = std::move(*in);
        logger.log(LogLevel::kInfo, "input: " + input_->describe());
        warn_small_receive_buffer(logger);
        pipeline_ = &pipeline;
        if (!config_.dds.security_enclave.empty()) {
            auto watch = io::DdsSecurityWatch::create(participant_);
            if (!watch) return io::Error{"DDS Security: " + watch.error()};
            watch_.emplace(std::move(*watch));
            logger.log(LogLevel::kInfo, "DDS Security on: enclave " + config_.dds.security_enclave +
                                            " (refused peers are logged and counted in Health)");
        }
        return io::Ok{};
    }

    DemoWriter demo_writer(const std::string& lidar_frame, double timeout_s) override;
    void demo_done() override {
        if (imu_writer_) imu_writer_->wait_for_acks(1.0);
        if (cloud_writer_) cloud_writer_->wait_for_acks(1.0);
    }

    // Bad input is logged from here, once per reason per tick with the new count; the reader
    // callbacks only count it.
    void poll(Logger& logger) override {
        if (!input_) return;
        if (watch_) report_refusals(logger);
        // Once per layout: a change and its return between two polls is not a change.
        std::string layout = input_->point_time_note(&layout_seen_);
        if (!layout.empty() && layout != layout_logged_) {
            logger.log(LogLevel::kInfo, layout);
            layout_logged_ = std::move(layout);
        }
        const io::Diagnostics diag = input_->diagnostics();
        for (const auto& [reason, n] : diag.counts()) {
            std::uint64_t& seen = logged_[reason];
            if (n > seen) {
                logger.log(LogLevel::kWarn, "input: " + reason + " +" + std::to_string(n - seen) +
                                                " (total " + std::to_string(n) + ")");
                seen = n;
            }
        }
    }

    void stop_inputs() override {  // no more callbacks into the pipeline
        watch_.reset();
        input_.reset();
    }

  private:
    // DDS Security refusals: each remote and reason counted once into the pipeline (Health) and
    // logged at once, then at most every kRefusalLogPeriodS with how many more came meanwhile.
    static constexpr double kRefusalLogPeriodS = 10.0;
    struct RefusalLog {
        std::chrono::steady_clock::time_point last;
        std::uint64_t unlogged = 0;
        std::string detail;
    };
    void report_refusals(Logger& logger) {
        watch_->poll();
        events_.clear();
        io::take_dds_security_events(&events_);
        const auto now = std::chrono::steady_clock::now();
        for (const io::DdsSecurityEvent& e : events_) {
            const std::string who = e.remote.empty() ? std::string("(unnamed)") : e.remote;
            const std::string key = who + " " + io::to_string(e.reason);
            auto [it, first] = refusal_log_.try_emplace(key);
            it->second.detail = e.detail;
            if (first) {
                // Health counts each refused remote once per reason, however often Cyclone
                // retried its handshake.
                pipeline_->count_peers_refused(1);
                it->second.last = now;
                logger.log(LogLevel::kWarn, "DDS Security refused remote participant " + who +
                                                ": " + io::to_string(e.reason) + " (" + e.detail +
                                                ")");
            } else {
                ++it->second.unlogged;
            }
        }
        for (auto& [key, r] : refusal_log_) {
            if (r.unlogged == 0 ||
                std::chrono::duration<double>(now - r.last).count() < kRefusalLogPeriodS) {
                continue;
            }
            logger.log(LogLevel::kWarn, "DDS Security refused remote participant " + key + " " +
                                            std::to_string(r.unlogged) + " more times (" +
                                            r.detail + ")");
            r.unlogged = 0;
            r.last = now;
        }
    }

    io::PlumbConfig config_;
    io::DdsParticipant participant_;
    std::unique_ptr<DdsOutput> output_;
    std::unique_ptr<DdsInput> input_;
    std::optional<io::DdsWriter<io::ImuMsg>> imu_writer_;
    std::optional<io::DdsWriter<io::PointCloud2Msg>> cloud_writer_;
    std::map<std::string, std::uint64_t> logged_;
    std::uint64_t layout_seen_ = 0;  // version of the point-time layout already looked at
    std::string layout_logged_;      // the last point-time layout line logged
    Pipeline* pipeline_ = nullptr;
    std::optional<io::DdsSecurityWatch> watch_;  // with dds.security.enclave only
    std::vector<io::DdsSecurityEvent> events_;
    std::map<std::string, RefusalLog> refusal_log_;
};

DemoWriter DdsEdge::demo_writer(const std::string& lidar_frame, double timeout_s) {
    const io::DdsTopics topics = io::resolve_dds_topics(config_);
    auto cloud = io::DdsWriter<io::PointCloud2Msg>::create(participant_, topics.lidar,
                                                           io::dds_cloud_writer_qos(config_.dds));
    if (!cloud) return {};
    // No IMU topic (layout lidar_only): the demo rig's IMU is not published.
    if (!topics.imu.empty()) {
        auto imu = io::DdsWriter<io::ImuMsg>::create(participant_, topics.imu,
                                                     io::dds_imu_writer_qos(config_.dds));
        if (!imu) return {};
        imu_writer_.emplace(std::move(*imu));
    }
    cloud_writer_.emplace(std::move(*cloud));
    if (input_) input_->wait_for_writers(1, timeout_s);
    return [this, lidar_frame, seq_imu = std::uint32_t{0}, seq_scan = std::uint32_t{0}](
               const io::SourceEvent& ev, std::int64_t stamp_ns) mutable {
        if (ev.kind == io::EventKind::kImu) {
            if (!imu_writer_) return true;
            return static_cast<bool>(imu_writer_->write(
                io::encode_imu(ev.imu, io::Header{seq_imu++, stamp_ns, "imu_link"})));
        }
        // The header carries the scan start, as a bag does.
        const auto start_ns = static_cast<std::int64_t>(std::llround(ev.scan.start_stamp_s * 1e9));
        return static_cast<bool>(cloud_writer_->write(
            io::encode_velodyne(ev.scan, io::Header{seq_scan++, start_ns, lidar_frame})));
    };
}

}  // namespace

io::Expected<std::unique_ptr<Edge>> make_dds_edge(const io::PlumbConfig& config, bool demo) {
    static_cast<void>(demo);
    auto participant = io::DdsParticipant::create(config.dds);
    if (!participant) return io::Error{"DDS: " + participant.error()};
    return std::unique_ptr<Edge>(new DdsEdge(config, std::move(*participant)));
}

}  // namespace plumb::service
