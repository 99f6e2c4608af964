// plumbd: the vehicle daemon (docs/design.md, "The daemon").
//   plumbd --config F                 field mode: sensors in, pose/tf/health out
//   plumbd --demo [--duration-s D]    the built-in simulator publishes into the daemon's own
//                                     readers in real time; live status line
// systemd: Type=notify. READY=1 once config and buffers are ready, WATCHDOG=1 while the estimator
// loop makes progress, STATUS= lines, STOPPING=1 and a clean shutdown on SIGTERM / SIGINT.
//
// The transports (DDS, SocketCAN) are Edges (service/edge.hpp); this file knows none of them.
#include <malloc.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/modifier_flags.hpp"
#include "plumb/io/sim/simulator.hpp"
#include "plumb/service/any_estimator.hpp"
#include "plumb/service/edge.hpp"
#include "plumb/service/log.hpp"
#include "plumb/service/pipeline.hpp"
#include "plumb/service/sd_notify.hpp"
#include "plumb/service/timing_sink.hpp"
#include "plumb/service/trajectory_sink.hpp"

namespace {

namespace sim = plumb::sim;
using plumb::service::LogLevel;
using Clock = std::chrono::steady_clock;

void usage(std::FILE* out) {
    std::fprintf(
        out,
        "usage: plumbd --config FILE           field mode: sensors in, pose out\n"
        "       plumbd --demo [options]        built-in simulator as the sensor\n"
        "\n"
        "  --config FILE       plumb YAML config (demo default: sim.yaml from the\n"
        "                      configuration folder, see below)\n"
        "  --demo              run the simulator (VLP-16 rig, urban, vehicle) in real\n"
        "                      time, published over DDS into the daemon's own readers\n"
        "  --duration-s D      demo length in seconds (default 60)\n"
        "  --seed N            demo simulator seed (default 1)\n"
        "  --help\n"
        "\n"
        "stream modifiers, between the input rings and the estimator (as in plumb replay;\n"
        "point modifiers see the preprocessed scan here):\n"
        "%s"
        "\n"
        "The demo's files (sim.yaml, cyclonedds-loopback.xml) are looked up in\n"
        "$PLUMB_CONFIG_DIR, then BINDIR/../etc/plumb (a build tree or a relocated\n"
        "install), then %s.\n"
        "\n"
        "Under systemd (Type=notify) it sends READY=1 when the config is valid and the\n"
        "buffers are allocated, WATCHDOG=1 while the estimator makes progress, and\n"
        "STOPPING=1 on SIGTERM/SIGINT before a clean shutdown.\n",
        plumb::io::kModifierFlagsHelp, PLUMB_INSTALL_CONFIG_DIR);
}

double steady_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// Where the demo's files are: never a path of the machine that built the binary.
std::string find_config_file(const std::string& name) {
    std::vector<std::filesystem::path> dirs;
    if (const char* env = std::getenv("PLUMB_CONFIG_DIR"); env != nullptr && *env != '\0') {
        dirs.emplace_back(env);
    }
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) dirs.push_back(exe.parent_path().parent_path() / "etc" / "plumb");
    dirs.emplace_back(PLUMB_INSTALL_CONFIG_DIR);
    for (const auto& d : dirs) {
        if (std::filesystem::exists(d / name, ec)) return (d / name).string();
    }
    return "";
}

struct Args {
    std::string config_path;
    bool demo = false;
    double duration_s = 60.0;
    std::uint64_t seed = 1;
    plumb::io::ModifierSpec modifiers;
};

// One option with its value; 0 when accepted, else the exit code.
int parse_option(const std::string& s, const char* v, Args* a) {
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
    } else if (plumb::io::modifier_flag(s) == plumb::io::ModifierFlag::kTakesValue) {
        if (const auto st = plumb::io::apply_modifier_flag(s, v, &a->modifiers); !st) {
            std::fprintf(stderr, "plumbd: %s\n", st.error().c_str());
            return 2;
        }
    } else {
        std::fprintf(stderr, "plumbd: unknown option %s\n\n", s.c_str());
        usage(stderr);
        return 2;
    }
    return 0;
}

// -1: run; otherwise the exit code.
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
        if (plumb::io::modifier_flag(s) == plumb::io::ModifierFlag::kSwitch) {
            static_cast<void>(plumb::io::apply_modifier_flag(s, "", &a->modifiers));
            continue;
        }
        if (i + 1 >= argc) {
            std::fprintf(stderr, "plumbd: %s needs a value (or is unknown)\n\n", s.c_str());
            usage(stderr);
            return 2;
        }
        if (const int rc = parse_option(s, argv[++i], a); rc != 0) return rc;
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
void run_simulator(sim::Simulator& simulator, double t0_steady_s, double stamp0_s,
                   const std::atomic<bool>& stop, Emit&& emit) {
    plumb::io::SourceEvent ev;
    while (!stop.load() && simulator.next(&ev)) {
        if (ev.kind == plumb::io::EventKind::kGroundTruth) continue;
        const double stamp =
            ev.kind == plumb::io::EventKind::kImu ? ev.imu.stamp_s : ev.scan.end_stamp_s();
        const double due = t0_steady_s + (stamp - stamp0_s);
        while (!stop.load()) {
            const double wait = due - steady_s();
            if (wait <= 0.0) break;
            std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wait, 0.05)));
        }
        emit(ev, simulator.last_stamp_ns());
    }
}

std::string status_line(const plumb::service::Pipeline& p) {
    const plumb::service::LatencyStats l = p.latency();
    const plumb::service::CountersSnapshot c = plumb::service::snapshot(p.counters());
    plumb::service::OutputRecord last;
    const bool have = p.last_output(&last);
    char buf[320];
    std::snprintf(buf, sizeof(buf),
                  "%5.1f Hz | latency p50 %5.1f ms p99 %5.1f ms | gap %5.2f s | health %s | "
                  "scans %llu (%llu corrected) | dropped %llu | rejected %llu",
                  l.rate_hz, l.p50_ms, l.p99_ms, have ? last.correction_gap_s : 0.0,
                  have ? plumb::core::to_string(last.health.level) : "WAIT",
                  static_cast<unsigned long long>(c.scans_processed),
                  static_cast<unsigned long long>(c.corrected),
                  static_cast<unsigned long long>(c.drops()),
                  static_cast<unsigned long long>(c.imu_rejected + c.scan_queue_rejected +
                                                  c.input_imu_rejected + c.input_scans_rejected));
    return buf;
}

// Everything plumbd runs, owned together so that shutdown happens in one order.
struct Daemon {
    Args args;
    plumb::io::PlumbConfig config;
    std::unique_ptr<plumb::service::Logger> logger;
    plumb::service::SdNotifier notifier = plumb::service::SdNotifier::from_environment();
    std::unique_ptr<plumb::service::Pipeline> pipeline;
    std::unique_ptr<plumb::service::TrajectorySink> traj;
    std::unique_ptr<plumb::service::TimingSink> timing;
    std::vector<std::unique_ptr<plumb::service::Edge>> edges;
    std::unique_ptr<sim::Simulator> simulator;
    std::thread feeder;
    std::atomic<bool> stop_feed{false};
    std::atomic<bool> feed_done{false};

    void log(LogLevel l, const std::string& m) { logger->log(l, m); }
};

// A sink that writes a file (TrajectorySink, TimingSink) when `path` is set; false when it
// cannot be opened (said on stderr).
template <class Sink>
bool add_file_sink(const std::string& path, plumb::service::Pipeline& pipeline,
                   std::unique_ptr<Sink>* sink) {
    if (path.empty()) return true;
    auto opened = Sink::open(path);
    if (!opened) {
        std::fprintf(stderr, "plumbd: %s\n", opened.error().c_str());
        return false;
    }
    *sink = std::move(*opened);
    pipeline.add_sink(sink->get());
    return true;
}

// Config, pipeline, sinks and transports: everything that can fail before a sensor is touched.
// 0 when ready, else the exit code.
int build(Daemon& d) {
    auto loaded = plumb::io::load_config(d.args.config_path);
    if (!loaded) {
        std::fprintf(stderr, "plumbd: %s\n", loaded.error().c_str());
        return 2;
    }
    d.config = std::move(loaded.value());
    if (const std::string e = plumb::service::estimator_kind_error(d.config); !e.empty()) {
        std::fprintf(stderr, "plumbd: %s: %s\n", d.args.config_path.c_str(), e.c_str());
        return 2;
    }
    if (d.args.demo && d.config.can.enabled) {
        std::fprintf(stderr,
                     "plumbd: can.enabled: the demo sends its IMU over DDS; disable can for "
                     "--demo\n");
        return 2;
    }
    if (d.args.demo && d.config.dds.config_xml.empty()) {
        // The demo talks to itself: keep its traffic on loopback when the file is there.
        d.config.dds.config_xml = find_config_file("cyclonedds-loopback.xml");
    }
    d.logger = std::make_unique<plumb::service::Logger>(
        plumb::service::Logger::options_from(d.config.service));
    d.pipeline = std::make_unique<plumb::service::Pipeline>(d.config);
    d.pipeline->set_logger(d.logger.get());
    d.pipeline->set_modifiers(d.args.modifiers);
    if (!add_file_sink(d.config.service.trajectory_path, *d.pipeline, &d.traj)) return 2;
    auto edges = plumb::service::make_edges(d.config, d.args.demo);
    if (!edges) {
        std::fprintf(stderr, "plumbd: %s\n", edges.error().c_str());
        return 1;
    }
    d.edges = std::move(*edges);
    for (auto& e : d.edges) {
        if (const auto st = e->attach_outputs(*d.pipeline); !st) {
            std::fprintf(stderr, "plumbd: %s\n", st.error().c_str());
            return 1;
        }
    }
    // Last, so its time stamp is taken once the transports are done with the pose.
    if (!add_file_sink(d.config.service.timing_path, *d.pipeline, &d.timing)) return 2;
    return 0;
}

// The demo's simulator publishing onto the first transport that takes sensor input, or, with
// none, straight into the rings.
void start_demo_feeder(Daemon& d) {
    const double t0 = steady_s() + 0.2;
    const double stamp0 = sim::Simulator::kEpoch_s;
    d.pipeline->set_sensor_clock_offset(t0 - stamp0);
    plumb::service::DemoWriter write;
    plumb::service::Edge* carrier = nullptr;
    for (auto& e : d.edges) {
        write = e->demo_writer(d.simulator->rig().lidar_frame, 2.0);
        if (write) {
            carrier = e.get();
            break;
        }
    }
    if (!write) {
        plumb::service::Pipeline* p = d.pipeline.get();
        write = [p](const plumb::io::SourceEvent& ev, std::int64_t) {
            return ev.kind == plumb::io::EventKind::kImu ? p->push_imu(ev.imu)
                                                         : p->push_scan(ev.scan);
        };
    }
    d.feeder = std::thread([&d, t0, stamp0, carrier, write = std::move(write)] {
        run_simulator(*d.simulator, t0, stamp0, d.stop_feed,
                      [&](const plumb::io::SourceEvent& ev, std::int64_t stamp_ns) {
                          static_cast<void>(write(ev, stamp_ns));
                      });
        if (carrier != nullptr) carrier->demo_done();
        d.feed_done.store(true);
    });
}

// Simulator, threads, inputs, memory lock, READY. 0 when running, else the exit code.
int start(Daemon& d) {
    d.logger->start();
    d.log(LogLevel::kInfo, "plumbd " + std::string(d.args.demo ? "demo" : "field") +
                               " mode, config " + d.args.config_path + ", layout " +
                               std::string(plumb::core::layout_name(d.config.estimator.layout)));
    if (!d.args.modifiers.empty()) {
        d.log(LogLevel::kInfo, "stream modifiers between the rings and the estimator (as replay)");
    }
    if (d.args.demo) {
        sim::SimSpec spec;
        spec.duration_s = d.args.duration_s;
        spec.seed = d.args.seed;
        auto s = sim::Simulator::create(spec);
        if (!s) {
            std::fprintf(stderr, "plumbd: simulator: %s\n", s.error().c_str());
            return 1;
        }
        d.simulator = std::move(*s);
        d.log(LogLevel::kInfo, "demo source: " + d.simulator->describe());
    }
    for (const std::string& w : d.pipeline->start()) d.log(LogLevel::kWarn, w);
    for (auto& e : d.edges) {
        if (const auto st = e->start_inputs(*d.pipeline, *d.logger); !st) {
            d.log(LogLevel::kError, st.error());
            return 1;
        }
    }
    // Every buffer is allocated and every thread started: lock the pages now, so the estimator
    // never waits for a page fault on memory it already uses (and MCL_FUTURE covers what the
    // transport and logging threads still allocate). Needs LimitMEMLOCK (plumbd-realtime.conf).
    if (d.config.service.mlockall) {
        if (::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
            d.log(LogLevel::kWarn, std::string("mlockall refused (") + std::strerror(errno) +
                                       "); pages may be swapped out: raise LimitMEMLOCK or run "
                                       "with CAP_IPC_LOCK");
        } else {
            d.log(LogLevel::kInfo, "memory locked (mlockall MCL_CURRENT | MCL_FUTURE)");
        }
    }
    // Config valid, buffers allocated, readers up: ready.
    if (auto st = d.notifier.ready(); !st) d.log(LogLevel::kWarn, st.error());
    if (d.simulator) start_demo_feeder(d);
    return 0;
}

// Drops are logged from the main loop (the counters are atomics), never from the real-time side.
void log_drops(Daemon& d, const plumb::service::CountersSnapshot& c,
               const plumb::service::CountersSnapshot& last) {
    if (c.imu_ring_full > last.imu_ring_full) {
        d.log(LogLevel::kError,
              "IMU ring full: " + std::to_string(c.imu_ring_full - last.imu_ring_full) +
                  " samples refused (estimator behind)");
    }
    if (c.scan_ring_full + c.scan_late + c.scan_oversized >
        last.scan_ring_full + last.scan_late + last.scan_oversized) {
        d.log(LogLevel::kWarn, "scans dropped whole: ring full " +
                                   std::to_string(c.scan_ring_full) + ", late " +
                                   std::to_string(c.scan_late) + ", oversized " +
                                   std::to_string(c.scan_oversized) + " (totals)");
    }
}

// Signals, watchdog, status; returns when asked to stop or when the demo is over.
void main_loop(Daemon& d, const sigset_t& stop_signals) {
    const bool tty = isatty(fileno(stdout)) != 0;
    const double wd_period_s = d.notifier.watchdog_usec() > 0
                                   ? 1e-6 * static_cast<double>(d.notifier.watchdog_usec()) / 2.0
                                   : 0.0;
    const double status_period_s = d.config.service.status_period_s;
    double tick_s = 0.25;
    if (wd_period_s > 0.0) tick_s = std::min(tick_s, wd_period_s);
    double next_status = steady_s() + (status_period_s > 0.0 ? status_period_s : 1e300);
    std::uint64_t last_beat = d.pipeline->heartbeat();
    double last_beat_s = steady_s();
    plumb::service::CountersSnapshot last_counts;
    for (;;) {
        timespec ts{};
        ts.tv_sec = static_cast<time_t>(tick_s);
        ts.tv_nsec = static_cast<long>((tick_s - std::floor(tick_s)) * 1e9);
        const int sig = sigtimedwait(&stop_signals, nullptr, &ts);
        if (sig == SIGTERM || sig == SIGINT) {
            d.log(LogLevel::kInfo, std::string("received ") +
                                       (sig == SIGTERM ? "SIGTERM" : "SIGINT") + ", shutting down");
            break;
        }
        const double now = steady_s();
        // Watchdog: the estimator loop's heartbeat moves on every event and every idle wake; a
        // loop stuck inside the estimator stops it.
        const std::uint64_t beat = d.pipeline->heartbeat();
        if (beat != last_beat) {
            last_beat = beat;
            last_beat_s = now;
        }
        const bool progressing = now - last_beat_s < d.config.service.stall_timeout_s;
        if (d.config.service.watchdog && wd_period_s > 0.0 && progressing) d.notifier.watchdog();
        for (auto& e : d.edges) e->poll(*d.logger);
        const plumb::service::CountersSnapshot c = plumb::service::snapshot(d.pipeline->counters());
        log_drops(d, c, last_counts);
        last_counts = c;
        if (now >= next_status) {
            next_status = now + status_period_s;
            const std::string line = status_line(*d.pipeline);
            d.notifier.status(line);
            if (d.args.demo) {
                std::fprintf(stdout, tty ? "\r%s" : "%s\n", line.c_str());
                std::fflush(stdout);
            } else {
                d.log(LogLevel::kInfo, line);
            }
        }
        if (d.feed_done.load()) {
            std::this_thread::sleep_for(std::chrono::milliseconds(300));  // last samples
            break;
        }
    }
    if (tty && d.args.demo) std::fputc('\n', stdout);
}

// Inputs stop, the pipeline drains (the final health goes out), outputs stop; a summary line.
void shut_down(Daemon& d) {
    d.notifier.stopping();
    const auto t_stop = Clock::now();
    d.stop_feed.store(true);
    if (d.feeder.joinable()) d.feeder.join();
    for (auto& e : d.edges) e->stop_inputs();  // no more pushes into the pipeline
    d.pipeline->stop(0.5);
    const double stop_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_stop).count();
    const plumb::service::LatencyStats all = d.pipeline->latency(true);
    const plumb::service::CountersSnapshot c = plumb::service::snapshot(d.pipeline->counters());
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
    for (auto& e : d.edges) e->stop_outputs();  // after the final health went out
    std::string summary_line = summary;
    if (!d.config.dds.security_enclave.empty()) {
        summary_line += ", DDS Security refused " + std::to_string(c.peers_refused) + " peers";
    }
    d.log(LogLevel::kInfo, summary_line);
    if (d.args.demo) std::printf("%s\n", summary_line.c_str());
    for (const plumb::io::ModifierReport& m : d.pipeline->modifier_reports()) {
        d.log(LogLevel::kInfo, "modifier " + m.name + " " + m.params + ": " +
                                   std::to_string(m.scans_removed) + " of " +
                                   std::to_string(m.scans_seen) + " scans removed, " +
                                   std::to_string(m.points_removed) + " points removed");
    }
}

// An early failure after the threads started: stop them and say so.
int abort_run(Daemon& d, int code) {
    d.stop_feed.store(true);
    if (d.feeder.joinable()) d.feeder.join();
    for (auto& e : d.edges) e->stop_inputs();
    d.pipeline->stop();
    for (auto& e : d.edges) e->stop_outputs();
    d.logger->stop();
    return code;
}

}  // namespace

int main(int argc, char** argv) {
    // Every scan's cloud passes through buffers of megabytes that the DDS reader, decoding and
    // preprocessing allocate and free. By default glibc serves them with mmap and gives them
    // back, so each cloud lands on fresh pages and pays a first-touch fault per 4 KiB (on a VM,
    // milliseconds per cloud). Keep freed memory in the heap for reuse: RSS then stays at its
    // high-water mark instead of breathing with every scan.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest allowed value
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    Daemon d;
    if (const int rc = parse_args(argc, argv, &d.args); rc >= 0) return rc;
    if (d.args.demo && d.args.config_path.empty()) {
        d.args.config_path = find_config_file("sim.yaml");
        if (d.args.config_path.empty()) {
            std::fprintf(stderr,
                         "plumbd: --demo: no sim.yaml found (set PLUMB_CONFIG_DIR or "
                         "give --config)\n");
            return 2;
        }
    }
    // Signals are taken synchronously by the main thread (sigtimedwait); every thread started
    // below inherits the blocked mask, so no handler ever runs on the estimator thread.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGTERM);
    sigaddset(&stop_signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    // Validate before anything touches a sensor or the network.
    if (const int rc = build(d); rc != 0) return rc;
    if (const int rc = start(d); rc != 0) return abort_run(d, rc);
    main_loop(d, stop_signals);
    shut_down(d);
    d.logger->stop();
    return 0;
}
