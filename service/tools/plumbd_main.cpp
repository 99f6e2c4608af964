// plumbd: the vehicle daemon (DESIGN.md §5).
//   plumbd --config F                 field mode: sensors in over DDS, pose/tf/health out
//   plumbd --demo [--duration-s D]    the built-in simulator publishes over DDS into the
//                                     daemon's own readers in real time; live status line
// systemd: Type=notify. READY=1 once config and buffers are ready, WATCHDOG=1 while the estimator
// loop makes progress, STATUS= lines, STOPPING=1 and a clean shutdown on SIGTERM / SIGINT.
#include <malloc.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include "plumb/io/sim/simulator.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/encode.hpp"
#include "plumb/service/log.hpp"
#include "plumb/service/pipeline.hpp"
#include "plumb/service/sd_notify.hpp"
#include "plumb/service/timing_sink.hpp"
#include "plumb/service/trajectory_sink.hpp"
#ifdef PLUMB_HAVE_CAN
#include "plumb/io/can_socket.hpp"
#endif
#ifdef PLUMB_HAVE_DDS
#include "plumb/io/dds.hpp"
#include "plumb/service/dds_io.hpp"
#endif

namespace {

using plumb::service::LogLevel;
using Clock = std::chrono::steady_clock;

void usage(std::FILE* out) {
    std::fprintf(out,
                 "usage: plumbd --config FILE           field mode: DDS in, DDS out\n"
                 "       plumbd --demo [options]        built-in simulator as the sensor\n"
                 "\n"
                 "  --config FILE       plumb YAML config (demo default: config/sim.yaml)\n"
                 "  --demo              run the simulator (VLP-16 rig, urban, vehicle) in real\n"
                 "                      time, published over DDS into the daemon's own readers\n"
                 "  --duration-s D      demo length in seconds (default 60)\n"
                 "  --seed N            demo simulator seed (default 1)\n"
                 "  --help\n"
                 "\n"
                 "Under systemd (Type=notify) it sends READY=1 when the config is valid and the\n"
                 "buffers are allocated, WATCHDOG=1 while the estimator makes progress, and\n"
                 "STOPPING=1 on SIGTERM/SIGINT before a clean shutdown.\n");
}

double steady_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

std::string default_demo_config() {
    for (const std::string& p :
         {std::string(PLUMB_SOURCE_DIR_STR) + "/config/sim.yaml",
          std::string("/etc/plumb/sim.yaml"), std::string("/usr/local/etc/plumb/sim.yaml")}) {
        if (std::filesystem::exists(p)) return p;
    }
    return std::string(PLUMB_SOURCE_DIR_STR) + "/config/sim.yaml";
}

struct Args {
    std::string config_path;
    bool demo = false;
    double duration_s = 60.0;
    std::uint64_t seed = 1;
};

int parse_args(int argc, char** argv, Args* a) {
    for (int i = 1; i < argc; ++i) {
        const std::string s = argv[i];
        if (s == "--help" || s == "-h") {
            usage(stdout);
            return 0;
        }
        if (s == "--demo") {
            a->demo = true;
            continue;
        }
        if (i + 1 >= argc) {
            std::fprintf(stderr, "plumbd: %s needs a value (or is unknown)\n\n", s.c_str());
            usage(stderr);
            return 2;
        }
        const char* v = argv[++i];
        char* end = nullptr;
        if (s == "--config") {
            a->config_path = v;
        } else if (s == "--duration-s") {
            a->duration_s = std::strtod(v, &end);
            if (end == v || *end != '\0' || !(a->duration_s > 0.0)) {
                std::fprintf(stderr, "plumbd: --duration-s expects a number > 0, got %s\n", v);
                return 2;
            }
        } else if (s == "--seed") {
            a->seed = std::strtoull(v, &end, 10);
            if (end == v || *end != '\0') {
                std::fprintf(stderr, "plumbd: --seed expects an integer, got %s\n", v);
                return 2;
            }
        } else {
            std::fprintf(stderr, "plumbd: unknown option %s\n\n", s.c_str());
            usage(stderr);
            return 2;
        }
    }
    if (!a->demo && a->config_path.empty()) {
        std::fprintf(stderr, "plumbd: give --config FILE (field mode) or --demo\n\n");
        usage(stderr);
        return 2;
    }
    return -1;
}

// Paces the simulator in real time and hands its events to `emit`.
template <class Emit>
void run_simulator(plumb::sim::Simulator& sim, double t0_steady_s, double stamp0_s,
                   const std::atomic<bool>& stop, Emit&& emit) {
    plumb::io::SourceEvent ev;
    while (!stop.load() && sim.next(&ev)) {
        if (ev.kind == plumb::io::EventKind::kGroundTruth) continue;
        const double stamp =
            ev.kind == plumb::io::EventKind::kImu ? ev.imu.stamp_s : ev.scan.end_stamp_s();
        const double due = t0_steady_s + (stamp - stamp0_s);
        while (!stop.load()) {
            const double wait = due - steady_s();
            if (wait <= 0.0) break;
            std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wait, 0.05)));
        }
        emit(ev, sim.last_stamp_ns());
    }
}

std::string status_line(const plumb::service::Pipeline& p, std::uint64_t rejected_in) {
    const plumb::service::LatencyStats l = p.latency();
    const plumb::service::CountersSnapshot c = plumb::service::snapshot(p.counters());
    plumb::service::OutputRecord last;
    const bool have = p.last_output(&last);
    char buf[320];
    std::snprintf(
        buf, sizeof(buf),
        "%5.1f Hz | latency p50 %5.1f ms p99 %5.1f ms | gap %5.2f s | health %s | "
        "scans %llu (%llu corrected) | dropped %llu | rejected %llu",
        l.rate_hz, l.p50_ms, l.p99_ms, have ? last.correction_gap_s : 0.0,
        have ? plumb::core::to_string(last.health.level) : "WAIT",
        static_cast<unsigned long long>(c.scans_processed),
        static_cast<unsigned long long>(c.corrected), static_cast<unsigned long long>(c.drops()),
        static_cast<unsigned long long>(c.imu_rejected + c.scan_queue_rejected + rejected_in));
    return buf;
}

}  // namespace

#ifdef PLUMB_HAVE_CAN
// Hands each result's health to the CAN heartbeat sender (set_status is lock-free), from the
// publisher thread like every other output.
class CanHeartbeatSink final : public plumb::service::OutputSink {
  public:
    explicit CanHeartbeatSink(plumb::io::CanHeartbeatSender* sender) : sender_(sender) {}
    void publish(const plumb::service::OutputRecord& record,
                 const plumb::service::PublishInfo& /*info*/) override {
        const auto level = static_cast<plumb::io::HeartbeatLevel>(record.health.level);
        sender_->set_status(level, static_cast<int>(record.health.layout),
                            record.health.current_gap_s, record.health.resets);
    }

  private:
    plumb::io::CanHeartbeatSender* sender_;
};
#endif

int main(int argc, char** argv) {
    // Every scan's cloud passes through buffers of megabytes that the DDS reader, decoding and
    // preprocessing allocate and free. By default glibc serves them with mmap and gives them
    // back, so each cloud lands on fresh pages and pays a first-touch fault per 4 KiB (on a VM,
    // milliseconds per cloud). Keep freed memory in the heap for reuse: RSS then stays at its
    // high-water mark instead of breathing with every scan.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest allowed value
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    Args args;
    if (const int rc = parse_args(argc, argv, &args); rc >= 0) return rc;
    if (args.demo && args.config_path.empty()) args.config_path = default_demo_config();

    // Validate before anything touches a sensor or the network.
    auto loaded = plumb::io::load_config(args.config_path);
    if (!loaded) {
        std::fprintf(stderr, "plumbd: %s\n", loaded.error().c_str());
        return 2;
    }
    plumb::io::PlumbConfig config = std::move(loaded.value());
#ifndef PLUMB_HAVE_DDS
    if (!args.demo) {
        std::fprintf(stderr, "plumbd: built without Cyclone DDS: only --demo is available\n");
        return 2;
    }
#endif
    if (args.demo && config.dds.config_xml.empty()) {
        // The demo talks to itself: keep its traffic on loopback when the file is there.
        const std::string xml =
            std::string(PLUMB_SOURCE_DIR_STR) + "/config/cyclonedds-loopback.xml";
        if (std::filesystem::exists(xml)) config.dds.config_xml = xml;
    }

    // Signals are taken synchronously by the main thread (sigtimedwait); every thread started
    // below inherits the blocked mask, so no handler ever runs on the estimator thread.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGTERM);
    sigaddset(&stop_signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    plumb::service::Logger logger(plumb::service::Logger::options_from(config.service));
    auto log = [&](LogLevel l, const std::string& m) { logger.log(l, m); };
    plumb::service::SdNotifier notifier = plumb::service::SdNotifier::from_environment();

    plumb::service::Pipeline pipeline(config);
    pipeline.set_logger(&logger);
    std::unique_ptr<plumb::service::TrajectorySink> traj;
    if (!config.service.trajectory_path.empty()) {
        auto t = plumb::service::TrajectorySink::open(config.service.trajectory_path);
        if (!t) {
            std::fprintf(stderr, "plumbd: %s\n", t.error().c_str());
            return 2;
        }
        traj = std::move(*t);
        pipeline.add_sink(traj.get());
    }

#ifdef PLUMB_HAVE_DDS
    auto participant = plumb::io::DdsParticipant::create(config.dds);
    if (!participant) {
        std::fprintf(stderr, "plumbd: DDS: %s\n", participant.error().c_str());
        return 1;
    }
    auto output = plumb::service::DdsOutput::create(*participant, config);
    if (!output) {
        std::fprintf(stderr, "plumbd: DDS output: %s\n", output.error().c_str());
        return 1;
    }
    output.value()->set_pipeline(&pipeline);
    pipeline.add_sink(output.value().get());
#endif
    // Last, so its time stamp is taken once the DDS writers are done with the pose.
    std::unique_ptr<plumb::service::TimingSink> timing;
    if (!config.service.timing_path.empty()) {
        auto t = plumb::service::TimingSink::open(config.service.timing_path);
        if (!t) {
            std::fprintf(stderr, "plumbd: %s\n", t.error().c_str());
            return 2;
        }
        timing = std::move(*t);
        pipeline.add_sink(timing.get());
    }
#ifdef PLUMB_HAVE_CAN
    // Bad CAN frames (wrong DLC, unknown id, counter jump, checksum, unpaired) reach Health's
    // imu_rejected through this count, refreshed by the main loop from the reader's stats.
    std::atomic<std::uint64_t> can_imu_rejected{0};
#ifdef PLUMB_HAVE_DDS
    output.value()->set_extra_imu_rejections(&can_imu_rejected);
#endif
    // The heartbeat sink must be in place before the publisher thread starts.
    std::unique_ptr<plumb::io::CanHeartbeatSender> can_beat;
    std::unique_ptr<CanHeartbeatSink> can_beat_sink;
    if (config.can.heartbeat.enabled) {
        auto b = plumb::io::CanHeartbeatSender::open(config.can);
        if (!b) {
            std::fprintf(stderr, "plumbd: CAN heartbeat: %s\n", b.error().c_str());
            return 1;
        }
        can_beat = std::move(*b);
        can_beat_sink = std::make_unique<CanHeartbeatSink>(can_beat.get());
        pipeline.add_sink(can_beat_sink.get());
    }
#endif

    logger.start();
    log(LogLevel::kInfo, "plumbd " + std::string(args.demo ? "demo" : "field") + " mode, config " +
                             args.config_path + ", layout " +
                             std::string(plumb::core::layout_name(config.estimator.layout)));
    std::unique_ptr<plumb::sim::Simulator> sim;
    if (args.demo) {
        plumb::sim::SimSpec spec;
        spec.duration_s = args.duration_s;
        spec.seed = args.seed;
        auto s = plumb::sim::Simulator::create(spec);
        if (!s) {
            std::fprintf(stderr, "plumbd: simulator: %s\n", s.error().c_str());
            return 1;
        }
        sim = std::move(*s);
        log(LogLevel::kInfo, "demo source: " + sim->describe());
    }
    for (const std::string& w : pipeline.start()) log(LogLevel::kWarn, w);

    std::atomic<bool> stop_feed{false};
    std::atomic<bool> feed_done{false};
    std::thread feeder;
#ifdef PLUMB_HAVE_DDS
    auto input = plumb::service::DdsInput::create(*participant, config, &pipeline);
    if (!input) {
        log(LogLevel::kError, "DDS input: " + input.error());
        pipeline.stop();
        logger.stop();
        return 1;
    }
    output.value()->set_input(input.value().get());
    log(LogLevel::kInfo, "input: " + input.value()->describe());
    // A dense sweep (3 MB for 64 beams) arrives as one burst. A receive socket smaller than
    // that drops fragments whenever Cyclone's receive thread is late, and each repair waits
    // for a heartbeat and a NACK. The kernel caps every socket at net.core.rmem_max.
    {
        constexpr long kWantRmemB = 4L << 20;
        long rmem_max_b = 0;
        std::ifstream("/proc/sys/net/core/rmem_max") >> rmem_max_b;
        if (rmem_max_b > 0 && rmem_max_b < kWantRmemB) {
            log(LogLevel::kWarn, "net.core.rmem_max is " + std::to_string(rmem_max_b) +
                                     " B: DDS receive sockets cannot reach the 4 MiB a dense "
                                     "cloud burst needs, expect 100+ ms latency spikes on lost "
                                     "fragments (sysctl -w net.core.rmem_max=4194304)");
        }
    }
#endif
#ifdef PLUMB_HAVE_CAN
    // IMU over SocketCAN (field mode): the CAN reader is the IMU ring's one producer and the
    // DDS IMU reader is not created. The heartbeat goes out at its own rate.
    std::unique_ptr<plumb::io::CanImuReader> can_reader;
    std::thread can_reader_thread;
    std::thread can_beat_thread;
    if (config.can.enabled && args.demo) {
        log(LogLevel::kError,
            "can.enabled: the demo sends its IMU over DDS; disable can for --demo");
        pipeline.stop();
        logger.stop();
        return 2;
    }
    if (config.can.enabled) {
        auto r = plumb::io::CanImuReader::open(config.can);
        if (!r) {
            log(LogLevel::kError, "CAN IMU input: " + r.error());
            pipeline.stop();
            logger.stop();
            return 1;
        }
        can_reader = std::move(*r);
        can_reader_thread = std::thread([&] {
            const auto st =
                can_reader->run([&](const plumb::core::ImuSample& s) { pipeline.push_imu(s); });
            if (!st) log(LogLevel::kError, "CAN IMU input stopped: " + st.error());
        });
        log(LogLevel::kInfo, "IMU input: SocketCAN " + config.can.interface);
    }
    if (can_beat) {
        can_beat_thread = std::thread([&] {
            const auto st = can_beat->run();
            if (!st) log(LogLevel::kError, "CAN heartbeat stopped: " + st.error());
        });
    }
#endif
    // Every buffer is allocated and every thread started: lock the pages now, so the estimator
    // never waits for a page fault on memory it already uses (and MCL_FUTURE covers what the
    // DDS and logging threads still allocate). Needs LimitMEMLOCK (plumbd-realtime.conf).
    if (config.service.mlockall) {
        if (::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
            log(LogLevel::kWarn, std::string("mlockall refused (") + std::strerror(errno) +
                                     "); pages may be swapped out: raise LimitMEMLOCK or run "
                                     "with CAP_IPC_LOCK");
        } else {
            log(LogLevel::kInfo, "memory locked (mlockall MCL_CURRENT | MCL_FUTURE)");
        }
    }
    // Config valid, buffers allocated, readers up: ready.
    if (auto st = notifier.ready(); !st) log(LogLevel::kWarn, st.error());

    if (sim) {
        const double t0 = steady_s() + 0.2;
        const double stamp0 = plumb::sim::Simulator::kEpoch_s;
        pipeline.set_sensor_clock_offset(t0 - stamp0);
#ifdef PLUMB_HAVE_DDS
        const plumb::io::DdsTopics topics = plumb::io::resolve_dds_topics(config);
        auto imu_w = plumb::io::DdsWriter<plumb::io::ImuMsg>::create(
            *participant, topics.imu, plumb::io::dds_imu_qos(config.dds));
        auto cloud_w = plumb::io::DdsWriter<plumb::io::PointCloud2Msg>::create(
            *participant, topics.lidar, plumb::io::dds_cloud_qos(config.dds));
        if (!imu_w || !cloud_w) {
            log(LogLevel::kError, "demo writers: " + (imu_w ? cloud_w.error() : imu_w.error()));
            pipeline.stop();
            logger.stop();
            return 1;
        }
        input.value()->wait_for_writers(1, 2.0);
        feeder = std::thread([&, t0, stamp0, imu = std::move(*imu_w),
                              cloud = std::move(*cloud_w)]() mutable {
            std::uint32_t seq_imu = 0;
            std::uint32_t seq_scan = 0;
            const std::string lidar_frame = sim->rig().lidar_frame;
            run_simulator(
                *sim, t0, stamp0, stop_feed,
                [&](const plumb::io::SourceEvent& ev, std::int64_t stamp_ns) {
                    if (ev.kind == plumb::io::EventKind::kImu) {
                        static_cast<void>(imu.write(plumb::io::encode_imu(
                            ev.imu, plumb::io::Header{seq_imu++, stamp_ns, "imu_link"})));
                    } else {
                        // The header carries the scan start, as the bag does.
                        const auto start_ns =
                            static_cast<std::int64_t>(std::llround(ev.scan.start_stamp_s * 1e9));
                        static_cast<void>(cloud.write(plumb::io::encode_velodyne(
                            ev.scan, plumb::io::Header{seq_scan++, start_ns, lidar_frame})));
                    }
                    static_cast<void>(stamp_ns);
                });
            imu.wait_for_acks(1.0);
            cloud.wait_for_acks(1.0);
            feed_done.store(true);
        });
#else
        feeder = std::thread([&, t0, stamp0] {
            run_simulator(*sim, t0, stamp0, stop_feed,
                          [&](const plumb::io::SourceEvent& ev, std::int64_t) {
                              if (ev.kind == plumb::io::EventKind::kImu) {
                                  pipeline.push_imu(ev.imu);
                              } else {
                                  pipeline.push_scan(ev.scan);
                              }
                          });
            feed_done.store(true);
        });
#endif
    }

    // Main loop: signals, watchdog, status.
    const bool tty = isatty(fileno(stdout)) != 0;
    const double wd_period_s = notifier.watchdog_usec() > 0
                                   ? 1e-6 * static_cast<double>(notifier.watchdog_usec()) / 2.0
                                   : 0.0;
    const double status_period_s = config.service.status_period_s;
    double tick_s = 0.25;
    if (wd_period_s > 0.0) tick_s = std::min(tick_s, wd_period_s);
    double next_status = steady_s() + (status_period_s > 0.0 ? status_period_s : 1e300);
    std::uint64_t last_beat = pipeline.heartbeat();
    double last_beat_s = steady_s();
    plumb::service::CountersSnapshot last_counts;
    int exit_code = 0;
    std::uint64_t rejected_in = 0;
    std::map<std::string, std::uint64_t> logged_rejections;
    for (;;) {
        timespec ts{};
        ts.tv_sec = static_cast<time_t>(tick_s);
        ts.tv_nsec = static_cast<long>((tick_s - std::floor(tick_s)) * 1e9);
        const int sig = sigtimedwait(&stop_signals, nullptr, &ts);
        if (sig == SIGTERM || sig == SIGINT) {
            log(LogLevel::kInfo, std::string("received ") +
                                     (sig == SIGTERM ? "SIGTERM" : "SIGINT") + ", shutting down");
            break;
        }
        const double now = steady_s();
        // Watchdog: the estimator loop's heartbeat moves on every event and every idle wake; a
        // loop stuck inside the estimator stops it.
        const std::uint64_t beat = pipeline.heartbeat();
        if (beat != last_beat) {
            last_beat = beat;
            last_beat_s = now;
        }
        const bool progressing = now - last_beat_s < config.service.stall_timeout_s;
        if (config.service.watchdog && wd_period_s > 0.0 && progressing) notifier.watchdog();
#ifdef PLUMB_HAVE_DDS
        rejected_in = input.value()->rejected();
        // Bad input is logged from here, once per reason per tick with the new count; the
        // reader callbacks only count it.
        const plumb::io::Diagnostics diag = input.value()->diagnostics();
        for (const auto& [reason, n] : diag.counts()) {
            std::uint64_t& seen = logged_rejections[reason];
            if (n > seen) {
                log(LogLevel::kWarn, "input: " + reason + " +" + std::to_string(n - seen) +
                                         " (total " + std::to_string(n) + ")");
                seen = n;
            }
        }
#endif
#ifdef PLUMB_HAVE_CAN
        if (can_reader) {
            const plumb::io::CanReaderStats cs = can_reader->stats();
            const std::uint64_t bad = cs.rejects.total();
            if (bad > can_imu_rejected.load()) {
                log(LogLevel::kWarn, "CAN: " + std::to_string(bad) + " bad IMU frames rejected");
            }
            can_imu_rejected.store(bad);
        }
#endif
        // Drops are logged from here (the counters are atomics), never from the real-time side.
        const plumb::service::CountersSnapshot c = plumb::service::snapshot(pipeline.counters());
        if (c.imu_ring_full > last_counts.imu_ring_full) {
            log(LogLevel::kError,
                "IMU ring full: " + std::to_string(c.imu_ring_full - last_counts.imu_ring_full) +
                    " samples refused (estimator behind)");
        }
        if (c.scan_ring_full + c.scan_late + c.scan_oversized >
            last_counts.scan_ring_full + last_counts.scan_late + last_counts.scan_oversized) {
            log(LogLevel::kWarn, "scans dropped whole: ring full " +
                                     std::to_string(c.scan_ring_full) + ", late " +
                                     std::to_string(c.scan_late) + ", oversized " +
                                     std::to_string(c.scan_oversized) + " (totals)");
        }
        last_counts = c;
        if (now >= next_status) {
            next_status = now + status_period_s;
            const std::string line = status_line(pipeline, rejected_in);
            notifier.status(line);
            if (args.demo) {
                std::fprintf(stdout, tty ? "\r%s" : "%s\n", line.c_str());
                std::fflush(stdout);
            } else {
                log(LogLevel::kInfo, line);
            }
        }
        if (feed_done.load()) {
            std::this_thread::sleep_for(std::chrono::milliseconds(300));  // last DDS samples
            break;
        }
    }
    if (tty && args.demo) std::fputc('\n', stdout);
    notifier.stopping();
    const auto t_stop = Clock::now();
    stop_feed.store(true);
    if (feeder.joinable()) feeder.join();
#ifdef PLUMB_HAVE_DDS
    // The final health still reports the input's rejections: hand them over before the input
    // (and its counters) goes.
    output.value()->detach_input();
    input.value().reset();  // no more callbacks into the pipeline
#endif
#ifdef PLUMB_HAVE_CAN
    if (can_reader) can_reader->request_stop();
    if (can_reader_thread.joinable()) can_reader_thread.join();
#endif
    pipeline.stop(0.5);
    const double stop_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_stop).count();
    const plumb::service::LatencyStats all = pipeline.latency(true);
    const plumb::service::CountersSnapshot c = plumb::service::snapshot(pipeline.counters());
    char summary[512];
    std::snprintf(summary, sizeof(summary),
                  "stopped in %.0f ms: %llu scans (%llu corrected), %llu IMU, dropped %llu, "
                  "latency p50 %.2f ms p99 %.2f ms max %.2f ms over %llu poses, core p50 %.2f ms "
                  "p99 %.2f ms, %llu clouds",
                  stop_ms, static_cast<unsigned long long>(c.scans_processed),
                  static_cast<unsigned long long>(c.corrected),
                  static_cast<unsigned long long>(c.imu_processed),
                  static_cast<unsigned long long>(c.drops()), all.p50_ms, all.p99_ms, all.max_ms,
                  static_cast<unsigned long long>(all.samples), all.core_p50_ms, all.core_p99_ms,
                  static_cast<unsigned long long>(c.clouds_published));
#ifdef PLUMB_HAVE_CAN
    if (can_beat) can_beat->request_stop();  // after the final health went out
    if (can_beat_thread.joinable()) can_beat_thread.join();
#endif
    log(LogLevel::kInfo, summary);
    if (args.demo) std::printf("%s\n", summary);
    logger.stop();
    return exit_code;
}
