// Compiled only when plumb_io_dds exists (service/CMakeLists.txt).
#include "plumb/service/dds_io.hpp"

#include <cmath>

#include "plumb/io/decode.hpp"
#include "plumb/io/steady_clock.hpp"
#include "plumb/service/health_merge.hpp"

namespace plumb::service {

namespace {

std::int64_t to_ns(double stamp_s) { return std::llround(stamp_s * 1e9); }

// The bag source's keys for out-of-order input, so live and replay count alike.
constexpr const char* kImuTimeNotIncreasing = "imu_time_not_increasing";
constexpr const char* kLidarTimeNotIncreasing = "lidar_time_not_increasing";

}  // namespace

DdsInput::DdsInput(const io::PlumbConfig& config, Pipeline* pipeline)
    : config_(config), pipeline_(pipeline), topics_(io::resolve_dds_topics(config)) {
    scan_.points.reserve(pipeline->max_raw_points());
}

DdsInput::~DdsInput() {
    // Readers first: destroying one waits for its running callback.
    imu_reader_.reset();
    cloud_reader_.reset();
    livox_reader_.reset();
}

io::Expected<std::unique_ptr<DdsInput>> DdsInput::create(const io::DdsParticipant& participant,
                                                         const io::PlumbConfig& config,
                                                         Pipeline* pipeline) {
    std::unique_ptr<DdsInput> in(new DdsInput(config, pipeline));
    io::DdsReaderLimits limits;
    limits.max_points = pipeline->max_raw_points();
    // Malformed wire samples the readers drop are counted straight into the pipeline.
    io::DdsReaderLimits imu_limits;
    imu_limits.dropped_counter = pipeline->input_imu_rejected_counter();
    limits.dropped_counter = pipeline->input_scans_rejected_counter();
    DdsInput* self = in.get();
    // With can.enabled the IMU arrives over SocketCAN, and the IMU ring has one producer only;
    // without an IMU topic (layout lidar_only) there is no IMU reader at all.
    if (!config.can.enabled && !in->topics_.imu.empty()) {
        auto imu = io::DdsReader<io::ImuMsg>::create(
            participant, in->topics_.imu, io::dds_imu_qos(config.dds),
            [self](const io::ImuMsg& m) { self->on_imu(m); }, imu_limits);
        if (!imu) return io::Error{imu.error()};
        in->imu_reader_.emplace(std::move(*imu));
    }
    if (config.preprocess.lidar_type == io::LidarType::kLivox) {
        auto r = io::DdsReader<io::LivoxCustomMsg>::create(
            participant, in->topics_.lidar, io::dds_cloud_qos(config.dds),
            [self](const io::LivoxCustomMsg& m) { self->on_livox(m); }, limits);
        if (!r) return io::Error{r.error()};
        in->livox_reader_.emplace(std::move(*r));
    } else {
        auto r = io::DdsReader<io::PointCloud2Msg>::create(
            participant, in->topics_.lidar, io::dds_cloud_qos(config.dds),
            [self](const io::PointCloud2Msg& m) { self->on_cloud(m); }, limits);
        if (!r) return io::Error{r.error()};
        in->cloud_reader_.emplace(std::move(*r));
    }
    return in;
}

void DdsInput::on_imu(const io::ImuMsg& msg) {
    core::ImuSample s;
    {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        if (!io::decode_imu(msg, topics_.imu, &s, &diag_)) {
            refuse_imu();
            return;
        }
        if (last_imu_stamp_s_ >= 0.0 && s.stamp_s <= last_imu_stamp_s_) {
            diag_.reject(
                kImuTimeNotIncreasing, topics_.imu, s.stamp_s,
                "stamp does not increase (previous " + std::to_string(last_imu_stamp_s_) + " s)");
            refuse_imu();
            return;
        }
        last_imu_stamp_s_ = s.stamp_s;
    }
    pipeline_->push_imu(s);
}

void DdsInput::on_cloud(const io::PointCloud2Msg& msg) {
    take_scan(io::steady_now_ns(), [&] {
        io::PointTimeLayout layout;
        const bool ok =
            io::decode_pointcloud2(msg, config_.preprocess, topics_.lidar, &scan_, &diag_,
                                   config_.estimator.deskew_yaw_fallback, &layout);
        if (layout_version_ == 0 || layout != layout_) {
            layout_ = std::move(layout);
            ++layout_version_;
        }
        return ok;
    });
}

std::string DdsInput::point_time_note(std::uint64_t* seen) const {
    std::lock_guard<std::mutex> lock(diag_mutex_);
    if (layout_version_ == *seen) return {};
    *seen = layout_version_;
    return "input: lidar " + topics_.lidar + ": " +
           io::describe_point_time(layout_, config_.preprocess);
}

void DdsInput::on_livox(const io::LivoxCustomMsg& msg) {
    take_scan(io::steady_now_ns(),
              [&] { return io::decode_livox(msg, topics_.lidar, &scan_, &diag_); });
}

template <class Decode>
void DdsInput::take_scan(std::int64_t received_ns, Decode&& decode) {
    bool ok = false;
    {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        ok = decode();
        // Non-finite points removed from clouds, counted forward as the delta of the decoders'
        // running count.
        const std::uint64_t nonfinite = diag_.count_of(io::kCloudNonfinitePoints);
        pipeline_->count_points_nonfinite(nonfinite - nonfinite_counted_);
        nonfinite_counted_ = nonfinite;
    }
    if (ok) {
        deliver_scan(topics_.lidar, received_ns);
    } else {
        refuse_scan();
    }
}

void DdsInput::refuse_imu() { pipeline_->count_input_rejected(1, 0); }

void DdsInput::refuse_scan() { pipeline_->count_input_rejected(0, 1); }

void DdsInput::deliver_scan(const std::string& topic, std::int64_t received_ns) {
    scan_.start_stamp_s += config_.common.time_offset_lidar_to_imu_s;
    {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        const double stamp_s = scan_.start_stamp_s;
        if (last_scan_stamp_s_ >= 0.0 && stamp_s <= last_scan_stamp_s_) {
            diag_.reject(kLidarTimeNotIncreasing, topic, stamp_s,
                         "scan start does not increase (previous " +
                             std::to_string(last_scan_stamp_s_) + " s)");
            refuse_scan();
            return;
        }
        last_scan_stamp_s_ = stamp_s;
    }
    pipeline_->push_scan(scan_, received_ns);
}

io::Diagnostics DdsInput::diagnostics() const {
    io::Diagnostics d;
    {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        d = diag_;
    }
    // Malformed wire samples the readers dropped before decoding, under their own keys.
    auto add = [&d](const io::DdsReaderStats& st) {
        for (const auto& [reason, n] : st.rejected) d.count(reason, n);
    };
    if (imu_reader_) add(imu_reader_->stats());
    if (cloud_reader_) add(cloud_reader_->stats());
    if (livox_reader_) add(livox_reader_->stats());
    return d;
}

std::size_t DdsInput::matched_writers() const {
    std::size_t n = imu_reader_ ? imu_reader_->matched_writers() : 0;
    if (cloud_reader_) n += cloud_reader_->matched_writers();
    if (livox_reader_) n += livox_reader_->matched_writers();
    return n;
}

bool DdsInput::wait_for_writers(std::size_t n, double timeout_s) const {
    const bool imu = !imu_reader_ || imu_reader_->wait_for_writers(n, timeout_s);
    const bool lidar = (cloud_reader_ && cloud_reader_->wait_for_writers(n, timeout_s)) ||
                       (livox_reader_ && livox_reader_->wait_for_writers(n, timeout_s));
    return imu && lidar;
}

std::string DdsInput::describe() const {
    return "dds " + topics_.lidar + " + " +
           (imu_reader_          ? topics_.imu
            : config_.can.enabled ? std::string("IMU over CAN ") + config_.can.interface
                                  : std::string("no IMU (lidar_only)")) +
           " (domain " + std::to_string(config_.dds.domain_id) + ")";
}

io::Expected<std::unique_ptr<DdsOutput>> DdsOutput::create(const io::DdsParticipant& participant,
                                                           const io::PlumbConfig& config) {
    std::unique_ptr<DdsOutput> out(new DdsOutput(config));
    const io::DdsTopics t = io::resolve_dds_topics(config);
    if (config.dds.publish_odom) {
        auto w = io::DdsWriter<io::OdometrySample>::create(participant, t.odom,
                                                           io::dds_odom_qos(config.dds));
        if (!w) return io::Error{w.error()};
        out->odom_.emplace(std::move(*w));
    }
    if (config.dds.publish_tf) {
        auto w = io::DdsWriter<io::TransformSample>::create(participant, t.tf,
                                                            io::dds_tf_qos(config.dds));
        if (!w) return io::Error{w.error()};
        out->tf_.emplace(std::move(*w));
    }
    if (config.dds.publish_health) {
        auto w = io::DdsWriter<io::HealthSample>::create(participant, t.health,
                                                         io::dds_health_qos(config.dds));
        if (!w) return io::Error{w.error()};
        out->health_.emplace(std::move(*w));
    }
    if (config.service.cloud_every_n > 0) {
        auto w = io::DdsWriter<io::RegisteredCloudSample>::create(
            participant, t.cloud, io::dds_registered_cloud_qos(config.dds));
        if (!w) return io::Error{w.error()};
        out->cloud_.emplace(std::move(*w));
        out->cloud_msg_.frame_id = config.dds.world_frame;
        out->cloud_msg_.points_m.reserve(config.estimator.max_scan_points);
    }
    return out;
}

void DdsOutput::note(const io::Status& st) {
    if (st) return;
    ++write_errors_;
    last_error_ = st.error();
}

io::HealthSample DdsOutput::health(const OutputRecord& r, const PublishInfo& info) {
    longest_gap_s_ = std::max(longest_gap_s_, r.health.longest_gap_s);
    return make_health_sample(r, info, config_.dds.body_frame, longest_gap_s_);
}

io::HealthSample make_health_sample(const OutputRecord& r, const PublishInfo& info,
                                    const std::string& frame_id, double longest_gap_s) {
    const CountersSnapshot& c = info.counters;
    const PublishedHealth merged = merge_health(r, c);
    io::HealthSample h;
    h.stamp_ns = to_ns(r.stamp_s);
    h.frame_id = frame_id;
    h.level = static_cast<io::HealthLevel>(static_cast<int>(merged.level));
    h.status_bits = merged.bits;
    h.message = health_message(merged, r, c);
    h.layout = std::string(core::layout_name(r.layout));
    h.dim = static_cast<std::uint32_t>(r.dim);
    h.gravity_mps2 = r.gravity_world_mps2;
    h.gravity_norm_mps2 = r.gravity_world_mps2.norm();
    h.bias_acc_mps2 = r.bias_acc_mps2;
    h.bias_gyr_radps = r.bias_gyr_radps;
    h.velocity_mps = r.vel_world_mps;
    h.correction_gap_s = r.correction_gap_s;
    h.correction_gap_longest_s = longest_gap_s;
    h.effective_points = static_cast<std::uint32_t>(std::max(0, r.result.effective_points));
    h.corrections = r.health.corrections;
    h.rejections = r.health.rejections;
    h.resets = static_cast<std::uint32_t>(r.health.resets);
    if (r.result.reset) h.last_reset_reason = core::to_string(r.result.reset_reason);
    h.switches = static_cast<std::uint32_t>(r.health.switch_events);
    h.imu_received = c.imu_in;
    h.scans_received = c.scan_in;
    h.imu_dropped = c.imu_ring_full;
    h.scans_dropped = c.scan_ring_full + c.scan_late + c.scan_oversized;
    h.imu_rejected = merged.imu_rejected;
    h.scans_rejected = merged.scans_rejected;
    h.points_nonfinite = c.points_nonfinite;
    h.heartbeat = r.heartbeat;
    h.dds_peers_refused = c.peers_refused;
    h.core_ms_last = r.core_ms;
    h.latency_ms_last = r.heartbeat ? 0.0 : info.latency_ms;
    h.latency_ms_p50 = info.latency.p50_ms;
    h.latency_ms_p99 = info.latency.p99_ms;
    h.core_ms_p50 = info.latency.core_p50_ms;
    h.core_ms_p99 = info.latency.core_p99_ms;
    h.scan_rate_hz = info.latency.rate_hz;
    return h;
}

void DdsOutput::publish(const OutputRecord& r, const PublishInfo& info) {
    if (r.heartbeat) {
        // Between scans: health only (no new pose); the last pose's record stays the one the
        // final health repeats.
        if (health_) note(health_->write(health(r, info)));
        return;
    }
    const std::int64_t stamp_ns = to_ns(r.stamp_s);
    if (odom_) {
        io::OdometrySample o;
        o.header.stamp_ns = stamp_ns;
        o.header.frame_id = config_.dds.world_frame;
        o.child_frame_id = config_.dds.body_frame;
        o.position_m = r.pos_world_m;
        o.orientation = r.q_world_imu;
        o.pose_covariance = r.pose_cov;
        o.linear_velocity_mps = r.vel_imu_mps;
        o.angular_velocity_radps = r.gyr_imu_radps;
        o.twist_covariance = r.twist_cov;
        note(odom_->write(o));
    }
    if (tf_) {
        io::TransformSample t;
        t.stamp_ns = stamp_ns;
        t.parent_frame_id = config_.dds.world_frame;
        t.child_frame_id = config_.dds.body_frame;
        t.translation_m = r.pos_world_m;
        t.rotation = r.q_world_imu;
        note(tf_->write(t));
    }
    if (health_) note(health_->write(health(r, info)));
    last_ = r;
    last_info_ = info;
    have_last_ = true;
}

void DdsOutput::publish_cloud(const CloudRecord& cloud) {
    if (!cloud_) return;
    cloud_msg_.stamp_ns = to_ns(cloud.stamp_s);
    cloud_msg_.points_m = cloud.points_world_m;  // into the reserved capacity
    const io::Status st = cloud_->write(cloud_msg_);
    note(st);
    if (st) ++clouds_written_;
}

void DdsOutput::finish(const CountersSnapshot& counters) {
    // The final health: the last state with the final counters (transient-local, so a late
    // subscriber still reads how the run ended).
    if (health_ && have_last_) {
        PublishInfo final_info = last_info_;
        final_info.counters = counters;
        final_info.latency_ms = 0.0;
        note(health_->write(health(last_, final_info)));
    }
    if (odom_) odom_->wait_for_acks(0.5);
    if (health_) health_->wait_for_acks(0.5);
    if (cloud_) cloud_->wait_for_acks(0.5);
}

}  // namespace plumb::service
