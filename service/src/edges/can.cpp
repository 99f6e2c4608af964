// The SocketCAN edge: IMU in (can.enabled; the CAN reader is then the IMU ring's one producer
// and the DDS IMU reader is not created) and the health heartbeat out (can.heartbeat.enabled),
// each on its own thread. Bad frames are counted into the pipeline as the reader rejects them.
// Compiled when plumb_io_can exists.
#include <thread>

#include "plumb/io/can_socket.hpp"
#include "plumb/service/can_heartbeat_sink.hpp"
#include "plumb/service/edge.hpp"

namespace plumb::service {

namespace {

class CanEdge final : public Edge {
  public:
    explicit CanEdge(const io::PlumbConfig& config) : config_(config) {}
    ~CanEdge() override {
        stop_inputs();
        stop_outputs();
    }

    std::string name() const override { return "can"; }

    io::Status attach_outputs(Pipeline& pipeline) override {
        if (!config_.can.heartbeat.enabled) return io::Ok{};
        auto b = io::CanHeartbeatSender::open(config_.can);
        if (!b) return io::Error{"CAN heartbeat: " + b.error()};
        beat_ = std::move(*b);
        beat_sink_ = std::make_unique<CanHeartbeatSink>(beat_.get());
        pipeline.add_sink(beat_sink_.get());
        return io::Ok{};
    }

    io::Status start_inputs(Pipeline& pipeline, Logger& logger) override {
        if (config_.can.enabled) {
            auto r = io::CanImuReader::open(config_.can);
            if (!r) return io::Error{"CAN IMU input: " + r.error()};
            reader_ = std::move(*r);
            reader_thread_ = std::thread([this, &pipeline, &logger] {
                const io::Status st = reader_->run(
                    [&](const core::ImuSample& s) { pipeline.push_imu(s); },
                    [&](std::uint64_t frames) { pipeline.count_input_rejected(frames, 0); });
                if (!st) logger.log(LogLevel::kError, "CAN IMU input stopped: " + st.error());
            });
            logger.log(LogLevel::kInfo, "IMU input: SocketCAN " + config_.can.interface);
        }
        if (beat_) {
            beat_thread_ = std::thread([this, &logger] {
                const io::Status st = beat_->run();
                if (!st) logger.log(LogLevel::kError, "CAN heartbeat stopped: " + st.error());
            });
        }
        return io::Ok{};
    }

    void poll(Logger& logger) override {
        if (!reader_) return;
        const std::uint64_t bad = reader_->stats().rejects.total();
        if (bad > logged_bad_) {
            logger.log(LogLevel::kWarn, "CAN: " + std::to_string(bad) + " bad IMU frames rejected");
            logged_bad_ = bad;
        }
    }

    void stop_inputs() override {
        if (reader_) reader_->request_stop();
        if (reader_thread_.joinable()) reader_thread_.join();
    }

    void stop_outputs() override {
        if (beat_) beat_->request_stop();
        if (beat_thread_.joinable()) beat_thread_.join();
    }

  private:
    io::PlumbConfig config_;
    std::unique_ptr<io::CanImuReader> reader_;
    std::unique_ptr<io::CanHeartbeatSender> beat_;
    std::unique_ptr<CanHeartbeatSink> beat_sink_;
    std::thread reader_thread_;
    std::thread beat_thread_;
    std::uint64_t logged_bad_ = 0;
};

}  // namespace

io::Expected<std::unique_ptr<Edge>> make_can_edge(const io::PlumbConfig& config, bool demo) {
    if (!config.can.enabled && !config.can.heartbeat.enabled) return std::unique_ptr<Edge>();
    if (config.can.enabled && demo) {
        return io::Error{"can.enabled: the demo sends its IMU over DDS; disable can for --demo"};
    }
    return std::unique_ptr<Edge>(new CanEdge(config));
}

}  // namespace plumb::service
