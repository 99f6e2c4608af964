#include "plumb/service/pipeline.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>

#include "plumb/io/percentile.hpp"
#include "plumb/io/steady_clock.hpp"

namespace plumb::service {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kLatencyWindow = 1024;
constexpr std::size_t kLatencyAllCapacity = 1 << 17;  // 3.6 h at 10 Hz
// Registered clouds waiting for the publisher: at one cloud every n >= 1 scans the publisher
// needs to fall four scans behind before one is skipped.
constexpr std::size_t kCloudRingCapacity = 4;

using io::percentile;

using io::steady_now_ns;

std::uint64_t load(const std::atomic<std::uint64_t>& a) {
    return a.load(std::memory_order_relaxed);
}

DriverOptions driver_options(const io::ServiceConfig& s) {
    DriverOptions o;
    o.preprocess_inline = false;  // push_scan preprocesses on the reader thread
    o.health_period_s = s.health_period_s;
    return o;
}

// `v` sorted into `out`, within its reserved capacity.
void sorted_into(const std::vector<double>& v, std::vector<double>* out) {
    out->assign(v.begin(), v.end());
    std::sort(out->begin(), out->end());
}

// The sum of a per-status count over every status but the good ones.
template <class Status, std::size_t N>
std::uint64_t sum_except(const std::array<std::atomic<std::uint64_t>, N>& by_status,
                         std::initializer_list<Status> good) {
    std::uint64_t n = 0;
    for (std::size_t i = 0; i < N; ++i) {
        const auto st = static_cast<Status>(i);
        if (std::find(good.begin(), good.end(), st) == good.end()) n += load(by_status[i]);
    }
    return n;
}

RingSourceOptions ring_options(const io::PlumbConfig& c) {
    RingSourceOptions o;
    o.sync_wait_s = c.service.sync_wait_s;
    o.late_scan_s = c.service.late_scan_s;
    o.imu_expected = core::layout_uses_imu(c.estimator.layout);
    return o;
}

}  // namespace

CountersSnapshot snapshot(const PipelineCounters& c) {
    CountersSnapshot s;
    s.imu_in = load(c.imu_in);
    s.imu_ring_full = load(c.imu_ring_full);
    s.imu_processed = load(c.imu_processed);
    s.imu_rejected =
        sum_except(c.imu_status, {core::ImuStatus::kAccepted, core::ImuStatus::kUsedForInit});
    s.input_imu_rejected = load(c.input_imu_rejected);
    s.input_scans_rejected = load(c.input_scans_rejected);
    s.points_nonfinite = load(c.input_points_nonfinite);
    s.scan_in = load(c.scan_in);
    s.scan_ring_full = load(c.scan_ring_full);
    s.scan_oversized = load(c.scan_oversized);
    s.scan_late = load(c.scan_late);
    s.scan_queue_rejected = sum_except(c.scan_queue_status, {core::ScanQueueStatus::kQueued});
    s.scans_processed = load(c.scans_processed);
    s.corrected = load(c.corrected);
    s.output_ring_full = load(c.output_ring_full);
    s.published = load(c.published);
    s.log_dropped = load(c.log_ring_full);
    s.cloud_ring_full = load(c.cloud_ring_full);
    s.clouds_published = load(c.clouds_published);
    s.heartbeats = load(c.heartbeats);
    s.peers_refused = load(c.peers_refused);
    return s;
}

Pipeline::Pipeline(const io::PlumbConfig& config)
    : config_(config),
      max_raw_points_(config.service.max_scan_points > 0 ? config.service.max_scan_points
                                                         : config.estimator.max_scan_points),
      imu_ring_(config.service.imu_ring_capacity),
      scan_ring_(
          config.service.scan_ring_capacity,
          [&config](ScanRecord& r) { r.scan.points.reserve(config.estimator.max_scan_points); }),
      out_ring_(config.service.output_ring_capacity),
      cloud_ring_(kCloudRingCapacity,
                  [&config](CloudRecord& r) {
                      // Only when clouds are on: 4 x 12 bytes x max_scan_points otherwise unused.
                      if (config.service.cloud_every_n > 0) {
                          r.points_world_m.reserve(config.estimator.max_scan_points);
                      }
                  }),
      source_(&imu_ring_, &scan_ring_, &input_bell_, &counters_, ring_options(config)),
      driver_(config, driver_options(config.service), this, &counters_),
      builder_(config.estimator.noise.gyr_cov),
      preprocessor_(config.preprocess, config.estimator.max_scan_points),
      log_queue_(config.service.log_ring_capacity) {
    latency_window_ms_.reserve(kLatencyWindow);
    core_window_ms_.reserve(kLatencyWindow);
    publish_ns_window_.reserve(kLatencyWindow);
    latency_all_ms_.reserve(kLatencyAllCapacity);
    scratch_ms_.reserve(kLatencyWindow);
}

Pipeline::~Pipeline() { stop(0.0); }

void Pipeline::set_logger(Logger* logger) {
    logger_ = logger;
    if (logger_ != nullptr) logger_->attach(&log_queue_);
}

void Pipeline::set_sensor_clock_offset(double steady_minus_sensor_s) {
    have_offset_ = true;
    offset_s_ = steady_minus_sensor_s;
}

void Pipeline::set_modifiers(const io::ModifierSpec& spec) { modifier_spec_ = spec; }

std::vector<io::ModifierReport> Pipeline::modifier_reports() const {
    return modifiers_ ? modifiers_->reports() : std::vector<io::ModifierReport>{};
}

std::vector<std::string> Pipeline::start() {
    if (started_) return {};
    started_ = true;
    if (!modifier_spec_.empty())
        modifiers_ = std::make_unique<io::ModifierChain>(source_, modifier_spec_);
    estimator_thread_ = std::thread([this] { estimator_main(); });
    publisher_thread_ = std::thread([this] { publisher_main(); });
    // The estimator thread sets its own scheduling first thing; wait for its verdict so the
    // caller can log it (bounded: it does nothing else before).
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    while (sched_result_.load(std::memory_order_acquire) == 0 && Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return sched_result_.load(std::memory_order_acquire) < 0 ? sched_warnings_
                                                             : std::vector<std::string>{};
}

bool Pipeline::push_imu(const core::ImuSample& imu) {
    counters_.imu_in.fetch_add(1, std::memory_order_relaxed);
    const bool ok = imu_ring_.try_push(ImuRecord{imu, steady_now_ns()});
    if (!ok) {
        counters_.imu_ring_full.fetch_add(1, std::memory_order_relaxed);
        return false;
    }
    input_bell_.ring();
    return true;
}

bool Pipeline::push_scan(const core::Scan& raw, std::int64_t received_ns) {
    const std::int64_t decoded = steady_now_ns();
    const std::int64_t arrival = received_ns > 0 ? received_ns : decoded;
    return push_scan_slot(raw.points.size(), max_raw_points_, [&](ScanRecord& slot) {
        const auto t0 = Clock::now();
        const io::PreprocessStats st = preprocessor_.run(raw, &slot.scan);
        slot.facts.points_raw = st.points_in;
        slot.facts.points_nonfinite = st.nonfinite;
        slot.facts.pre_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        slot.facts.arrival_ns = arrival;
        slot.facts.decoded_ns = decoded;
        slot.facts.queued_ns = steady_now_ns();
    });
}

bool Pipeline::push_preprocessed(const core::Scan& down, const ScanFacts& facts) {
    return push_scan_slot(down.points.size(), config_.estimator.max_scan_points,
                          [&](ScanRecord& slot) {
                              slot.scan = down;
                              slot.facts = facts;
                          });
}

template <class Fill>
bool Pipeline::push_scan_slot(std::size_t points, std::size_t max_points, Fill&& fill) {
    counters_.scan_in.fetch_add(1, std::memory_order_relaxed);
    if (points > max_points) {
        counters_.scan_oversized.fetch_add(1, std::memory_order_relaxed);
        return false;
    }
    const bool ok = scan_ring_.try_push_with([&](ScanRecord& slot) {
        fill(slot);
        return true;
    });
    if (!ok) {
        counters_.scan_ring_full.fetch_add(1, std::memory_order_relaxed);
        return false;
    }
    input_bell_.ring();
    return true;
}

void Pipeline::count_input_rejected(std::uint64_t imu, std::uint64_t scans) noexcept {
    if (imu > 0) counters_.input_imu_rejected.fetch_add(imu, std::memory_order_relaxed);
    if (scans > 0) counters_.input_scans_rejected.fetch_add(scans, std::memory_order_relaxed);
}

void Pipeline::count_peers_refused(std::uint64_t n) noexcept {
    if (n > 0) counters_.peers_refused.fetch_add(n, std::memory_order_relaxed);
}

void Pipeline::count_points_nonfinite(std::uint64_t n) noexcept {
    if (n > 0) counters_.input_points_nonfinite.fetch_add(n, std::memory_order_relaxed);
}

void Pipeline::close_input() { source_.close(); }

bool Pipeline::wait_finished(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!(estimator_done_.load() && publisher_done_.load())) {
        if (Clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
}

void Pipeline::stop(double drain_timeout_s) {
    if (stopped_) return;
    stopped_ = true;
    if (!started_) return;
    close_input();
    if (!wait_finished(drain_timeout_s)) {
        source_.request_stop();
        publisher_stop_.store(true);
        output_bell_.ring();
    }
    estimator_thread_.join();
    publisher_thread_.join();
}

void Pipeline::estimator_main() {
    std::vector<int> cpus;
    if (auto parsed = io::parse_cpu_list(config_.service.cpu_affinity)) cpus = *parsed;
    sched_warnings_ = apply_thread_scheduling(config_.service.sched_fifo_priority, cpus);
    sched_result_.store(sched_warnings_.empty() ? 1 : -1, std::memory_order_release);

    if (modifiers_) {
        driver_.run(*modifiers_);
    } else {
        driver_.run(source_);
    }
    estimator_done_.store(true);
    output_bell_.ring();
}

void Pipeline::on_event(const io::SourceEvent& event) {
    builder_.set_trigger(steady_now_ns(), event.arrival_ns);
}

void Pipeline::on_imu(const core::ImuSample& imu, core::ImuStatus status) {
    builder_.on_imu(imu, status);
}

void Pipeline::on_initialized(const AnyEstimator& est) {
    log_queue_.post(LogLevel::kInfo, "estimator initialised at t=%.3f s (%s, %dD)",
                    est.init_report().stamp_s, core::layout_name(est.layout()).data(), est.dim());
}

void Pipeline::on_result(const AnyEstimator& est, const ScanOutcome& outcome) {
    forward(builder_.result(est, outcome));
}

void Pipeline::on_heartbeat(const AnyEstimator& est, const HeartbeatOutcome& beat) {
    forward(builder_.heartbeat(est, beat));
}

void Pipeline::forward(const OutputRecord& record) noexcept {
    if (record.heartbeat) {
        // Health only: a full output ring means a pose is waiting, which carries health too.
        if (out_ring_.try_push(record)) output_bell_.ring();
        return;
    }
    last_result_ns_.store(record.done_ns, std::memory_order_relaxed);
    const bool cloud = push_cloud(record);
    const bool pushed = out_ring_.try_push_with([&](OutputRecord& slot) {
        slot = record;
        slot.has_cloud = cloud;
        return true;
    });
    if (!pushed) {
        counters_.output_ring_full.fetch_add(1, std::memory_order_relaxed);
        log_queue_.post(LogLevel::kWarn, "publisher behind: result at t=%.3f s not published",
                        record.stamp_s);
    } else {
        output_bell_.ring();
    }
    if (record.result.status != core::ScanStatus::kCorrected &&
        record.result.status != core::ScanStatus::kMapInitialized) {
        log_queue_.post(LogLevel::kWarn, "scan at t=%.3f s: %s (%d effective points)",
                        record.stamp_s, core::to_string(record.result.status),
                        record.result.effective_points);
    }
}

bool Pipeline::push_cloud(const OutputRecord& record) noexcept {
    const int every_n = config_.service.cloud_every_n;
    if (every_n <= 0 || record.result.status != core::ScanStatus::kCorrected) return false;
    if (++corrected_since_cloud_ < every_n) return false;
    corrected_since_cloud_ = 0;
    // Called from the estimator's result callback, right after the scan was processed, so the
    // estimator's last scan and state belong to this record. p_world = R (R_IL p + t_IL) + p.
    const AnyEstimator& est = driver_.estimator();
    const core::NavState& x = est.state();
    const Eigen::Matrix3f R_world_lidar = (x.R_world_imu * x.R_imu_lidar).cast<float>();
    const Eigen::Vector3f t_world_lidar =
        (x.R_world_imu * x.t_imu_lidar_m + x.pos_world_m).cast<float>();
    const std::vector<Eigen::Vector3f>& pts = est.last_scan_lidar();
    const bool ok = cloud_ring_.try_push_with([&](CloudRecord& slot) {
        slot.stamp_s = record.stamp_s;
        slot.scan_index = record.scan_index;
        slot.points_world_m.clear();
        // Never beyond the reserved capacity (the estimator holds at most max_scan_points).
        const std::size_t n = std::min(pts.size(), slot.points_world_m.capacity());
        for (std::size_t i = 0; i < n; ++i) {
            slot.points_world_m.push_back(R_world_lidar * pts[i] + t_world_lidar);
        }
        return true;
    });
    if (!ok) counters_.cloud_ring_full.fetch_add(1, std::memory_order_relaxed);
    return ok;
}

void Pipeline::publisher_main() {
    OutputRecord rec;
    LatencyStats published_latency;
    for (;;) {
        const std::uint32_t seen = output_bell_.value();
        const bool done = estimator_done_.load();
        if (publisher_stop_.load()) break;
        if (!out_ring_.try_pop(&rec)) {
            if (done) break;  // estimator_done_ was read before the ring: nothing more comes
            output_bell_.wait(seen, 0.1);
            continue;
        }
        PublishInfo info;
        const std::int64_t now = steady_now_ns();
        info.publish_ns = now;
        // Computed after the previous record went out, off this record's latency path.
        info.latency = published_latency;
        if (rec.heartbeat) {
            info.counters = snapshot(counters_);
            for (OutputSink* s : sinks_) s->publish(rec, info);
            continue;
        }
        if (have_offset_) {
            info.latency_ms = 1e3 * (1e-9 * static_cast<double>(now) - (rec.stamp_s + offset_s_));
        } else {
            info.latency_ms = 1e-6 * static_cast<double>(now - rec.scan_arrival_ns);
        }
        info.counters = snapshot(counters_);
        for (OutputSink* s : sinks_) s->publish(rec, info);
        counters_.published.fetch_add(1, std::memory_order_relaxed);
        if (rec.has_cloud) {
            // Clouds whose result never made it into the output ring are stale: skip them.
            CloudRecord* c = cloud_ring_.front();
            while (c != nullptr && c->scan_index < rec.scan_index) {
                cloud_ring_.pop();
                c = cloud_ring_.front();
            }
            if (c != nullptr && c->scan_index == rec.scan_index) {
                for (OutputSink* s : sinks_) s->publish_cloud(*c);
                cloud_ring_.pop();
                counters_.clouds_published.fetch_add(1, std::memory_order_relaxed);
            }
        }
        std::lock_guard<std::mutex> lock(stats_mutex_);
        if (latency_window_ms_.size() < kLatencyWindow) {
            latency_window_ms_.push_back(info.latency_ms);
            core_window_ms_.push_back(rec.core_ms);
            publish_ns_window_.push_back(now);
        } else {
            latency_window_ms_[latency_next_] = info.latency_ms;
            core_window_ms_[latency_next_] = rec.core_ms;
            publish_ns_window_[latency_next_] = now;
        }
        latency_next_ = (latency_next_ + 1) % kLatencyWindow;
        if (latency_all_ms_.size() < kLatencyAllCapacity)
            latency_all_ms_.push_back(info.latency_ms);
        latency_max_ms_ = std::max(latency_max_ms_, info.latency_ms);
        last_ = rec;
        have_last_ = true;
        published_latency = latency_locked(false);
    }
    const CountersSnapshot final_counters = snapshot(counters_);
    for (OutputSink* s : sinks_) s->finish(final_counters);
    publisher_done_.store(true);
}

LatencyStats Pipeline::latency(bool whole_run) const {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    return latency_locked(whole_run);
}

LatencyStats Pipeline::latency_locked(bool whole_run) const {
    LatencyStats st;
    const std::vector<double>& v = whole_run ? latency_all_ms_ : latency_window_ms_;
    st.samples = v.size();
    st.max_ms = v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
    if (whole_run) {
        st.p50_ms = percentile(v, 0.5);  // the owner's thread, at the end: may allocate
        st.p99_ms = percentile(v, 0.99);
    } else {
        // The publisher computes these after every result: one sort of a reserved scratch copy.
        sorted_into(v, &scratch_ms_);
        st.p50_ms = io::percentile_of_sorted(scratch_ms_, 0.5);
        st.p99_ms = io::percentile_of_sorted(scratch_ms_, 0.99);
    }
    sorted_into(core_window_ms_, &scratch_ms_);
    st.core_p50_ms = io::percentile_of_sorted(scratch_ms_, 0.5);
    st.core_p99_ms = io::percentile_of_sorted(scratch_ms_, 0.99);
    if (publish_ns_window_.size() >= 2) {
        const auto [lo, hi] =
            std::minmax_element(publish_ns_window_.begin(), publish_ns_window_.end());
        const double span_s = 1e-9 * static_cast<double>(*hi - *lo);
        if (span_s > 0.0) st.rate_hz = static_cast<double>(publish_ns_window_.size() - 1) / span_s;
    }
    return st;
}

bool Pipeline::last_output(OutputRecord* out) const {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (!have_last_) return false;
    *out = last_;
    return true;
}

std::vector<std::string> apply_thread_scheduling(int priority, const std::vector<int>& cpus) {
    std::vector<std::string> warnings;
    if (priority > 0) {
        sched_param p{};
        p.sched_priority = priority;
        const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
        if (rc != 0) {
            warnings.push_back("SCHED_FIFO priority " + std::to_string(priority) +
                               " not granted (" + std::strerror(rc) +
                               "); running with normal scheduling");
        }
    }
    if (!cpus.empty()) {
        cpu_set_t set;
        CPU_ZERO(&set);
        for (int c : cpus) {
            if (c >= 0 && c < CPU_SETSIZE) CPU_SET(c, &set);
        }
        const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
        if (rc != 0) {
            warnings.push_back(std::string("CPU affinity not applied (") + std::strerror(rc) +
                               "); the estimator thread may run on any CPU");
        }
    }
    return warnings;
}

}  // namespace plumb::service
