// `plumb echo`: prints odometry, health or tf samples from a DDS topic, one line each, like
// ros2 topic echo.
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <string>

#include "plumb/bench/cli.hpp"
#include "plumb/bench/commands.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb echo TOPIC [options]\n"
    "\n"
    "Prints the samples on a DDS topic, one line each. TOPIC is a DDS name (rt/plumb/odom) or\n"
    "one of odom, health, tf (the config's topics). The type is the health or tf type when TOPIC\n"
    "is the config's health or tf topic, odometry otherwise, unless --type says.\n"
    "\n"
    "options:\n"
    "  --config FILE       plumb YAML config for domain, XML and topic names (defaults)\n"
    "  --type T            odom | health | tf\n"
    "  --count N           exit after N samples (0: until Ctrl-C)\n"
    "  --timeout-s S       exit 1 when N samples have not come within S seconds (0: no limit)\n"
    "  --enclave DIR       DDS Security from this SROS2 enclave (overrides dds.security.enclave;\n"
    "                      \"\" turns security off)\n";

enum class EchoType { kOdom, kHealth, kTf };

std::atomic<bool> g_stop{false};
void on_signal(int /*sig*/) { g_stop.store(true); }

double seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// sqrt of the diagonal of a row-major 6x6 covariance: the 1-sigma of each coordinate.
std::string sigmas(const std::array<double, 36>& cov) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "[%.3g %.3g %.3g %.3g %.3g %.3g]", std::sqrt(cov[0]),
                  std::sqrt(cov[7]), std::sqrt(cov[14]), std::sqrt(cov[21]), std::sqrt(cov[28]),
                  std::sqrt(cov[35]));
    return buf;
}

void print_odom(const io::OdometryMsg& m) {
    std::printf(
        "odom stamp=%.9f frame=%s child=%s p=[%.4f %.4f %.4f] q=[%.5f %.5f %.5f %.5f] "
        "v=[%.4f %.4f %.4f] w=[%.4f %.4f %.4f] sigma_pose=%s\n",
        seconds(m.header.stamp_ns), m.header.frame_id.c_str(), m.child_frame_id.c_str(),
        m.position_m.x(), m.position_m.y(), m.position_m.z(), m.orientation.x(), m.orientation.y(),
        m.orientation.z(), m.orientation.w(), m.linear_velocity_mps.x(), m.linear_velocity_mps.y(),
        m.linear_velocity_mps.z(), m.angular_velocity_radps.x(), m.angular_velocity_radps.y(),
        m.angular_velocity_radps.z(), sigmas(m.pose_covariance).c_str());
}

void print_health(const io::HealthSample& h) {
    std::printf(
        "health stamp=%.9f level=%s status=0x%x layout=%s dim=%u |g|=%.4f "
        "b_a=[%.4f %.4f %.4f] b_g=[%.5f %.5f %.5f] v=[%.3f %.3f %.3f] gap=%.3fs longest=%.3fs "
        "eff=%u corrections=%llu rejections=%llu resets=%u%s%s%s switches=%u%s%s%s%s "
        "imu=%llu/-%llu drop/-%llu bad scans=%llu/-%llu drop/-%llu bad nonfinite_points=%llu "
        "core_ms=%.2f/%.2f/%.2f latency_ms=%.2f/%.2f/%.2f rate=%.2fHz peers_refused=%llu%s%s%s%s\n",
        seconds(h.stamp_ns), io::to_string(h.level), h.status_bits, h.layout.c_str(), h.dim,
        h.gravity_norm_mps2, h.bias_acc_mps2.x(), h.bias_acc_mps2.y(), h.bias_acc_mps2.z(),
        h.bias_gyr_radps.x(), h.bias_gyr_radps.y(), h.bias_gyr_radps.z(), h.velocity_mps.x(),
        h.velocity_mps.y(), h.velocity_mps.z(), h.correction_gap_s, h.correction_gap_longest_s,
        h.effective_points, static_cast<unsigned long long>(h.corrections),
        static_cast<unsigned long long>(h.rejections), h.resets,
        h.last_reset_reason.empty() ? "" : " (", h.last_reset_reason.c_str(),
        h.last_reset_reason.empty() ? "" : ")", h.switches, h.layout_before.empty() ? "" : " (",
        h.layout_before.c_str(), h.layout_before.empty() ? "" : " -> ",
        (h.layout_after + (h.layout_before.empty() ? "" : ")")).c_str(),
        static_cast<unsigned long long>(h.imu_received),
        static_cast<unsigned long long>(h.imu_dropped),
        static_cast<unsigned long long>(h.imu_rejected),
        static_cast<unsigned long long>(h.scans_received),
        static_cast<unsigned long long>(h.scans_dropped),
        static_cast<unsigned long long>(h.scans_rejected),
        static_cast<unsigned long long>(h.points_nonfinite), h.core_ms_last, h.core_ms_p50,
        h.core_ms_p99, h.latency_ms_last, h.latency_ms_p50, h.latency_ms_p99, h.scan_rate_hz,
        static_cast<unsigned long long>(h.dds_peers_refused), h.message.empty() ? "" : " msg=\"",
        h.message.c_str(), h.message.empty() ? "" : "\"", h.heartbeat ? " heartbeat" : "");
}

void print_tf(const io::TransformSample& t) {
    std::printf("tf stamp=%.9f %s -> %s t=[%.4f %.4f %.4f] q=[%.5f %.5f %.5f %.5f]\n",
                seconds(t.stamp_ns), t.parent_frame_id.c_str(), t.child_frame_id.c_str(),
                t.translation_m.x(), t.translation_m.y(), t.translation_m.z(), t.rotation.x(),
                t.rotation.y(), t.rotation.z(), t.rotation.w());
}

// Counts what was printed and wakes the main thread when --count is reached.
struct Counter {
    std::mutex mutex;
    std::condition_variable cv;
    std::uint64_t n = 0;
    std::uint64_t limit = 0;

    template <class Msg, class Print>
    typename io::DdsReader<Msg>::Callback make(Print print) {
        return [this, print](const Msg& m) {
            const std::lock_guard<std::mutex> lock(mutex);
            if (limit > 0 && n >= limit) return;
            print(m);
            std::fflush(stdout);
            ++n;
            cv.notify_all();
        };
    }
};

template <class Msg, class Print>
int run_echo(const io::DdsParticipant& participant, const std::string& topic, const io::DdsQos& qos,
             Print print, std::uint64_t count, double timeout_s) {
    Counter counter;
    counter.limit = count;
    auto reader = io::DdsReader<Msg>::create(participant, topic, qos, counter.make<Msg>(print));
    if (!reader) {
        std::fprintf(stderr, "plumb echo: %s\n", reader.error().c_str());
        return 1;
    }
    const auto start = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(counter.mutex);
    while (!g_stop.load() && (count == 0 || counter.n < count)) {
        counter.cv.wait_for(lock, std::chrono::milliseconds(100));
        const double waited_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (timeout_s > 0.0 && waited_s >= timeout_s && (count == 0 || counter.n < count)) {
            if (count == 0) return 0;  // a plain time limit
            std::fprintf(stderr, "plumb echo: %llu of %llu samples on %s within %g s\n",
                         static_cast<unsigned long long>(counter.n),
                         static_cast<unsigned long long>(count), topic.c_str(), timeout_s);
            return 1;
        }
    }
    return 0;
}

}  // namespace

int cmd_echo(int argc, char** argv) {
    std::string topic;
    std::string config_path;
    std::string type_name;
    std::uint64_t count = 0;
    double timeout_s = 0.0;
    std::optional<std::string> enclave;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) { return option_value(argc, argv, &i, "echo", name); };
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        } else if (a == "--config") {
            config_path = value("--config");
        } else if (a == "--type") {
            type_name = value("--type");
            if (type_name != "odom" && type_name != "health" && type_name != "tf") {
                std::fprintf(stderr, "plumb echo: --type is odom, health or tf, got '%s'\n",
                             type_name.c_str());
                return 2;
            }
        } else if (a == "--enclave") {
            enclave = value("--enclave");
        } else if (a == "--count") {
            const char* v = value("--count");
            char* end = nullptr;
            const unsigned long long n = std::strtoull(v, &end, 10);
            if (end == v || *end != '\0' || *v == '-') {
                std::fprintf(stderr, "plumb echo: --count needs an integer >= 0, got '%s'\n", v);
                return 2;
            }
            count = n;
        } else if (a == "--timeout-s") {
            const char* v = value("--timeout-s");
            char* end = nullptr;
            timeout_s = std::strtod(v, &end);
            if (end == v || *end != '\0' || !(timeout_s >= 0.0)) {
                std::fprintf(stderr, "plumb echo: --timeout-s needs a number >= 0, got '%s'\n", v);
                return 2;
            }
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "plumb echo: unknown option '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        } else if (topic.empty()) {
            topic = a;
        } else {
            std::fprintf(stderr, "plumb echo: one topic only ('%s')\n", a.c_str());
            return 2;
        }
    }
    if (topic.empty()) {
        std::fprintf(stderr, "plumb echo: TOPIC is required\n\n%s", kUsage);
        return 2;
    }
    io::PlumbConfig config;
    if (!config_path.empty()) {
        auto loaded = io::load_config(config_path);
        if (!loaded) {
            std::fprintf(stderr, "plumb echo: %s\n", loaded.error().c_str());
            return 1;
        }
        config = std::move(loaded).value();
    }
    if (!apply_enclave_option("echo", enclave, &config.dds)) return 1;
    const io::DdsTopics topics = io::resolve_dds_topics(config);
    if (topic == "odom") topic = topics.odom;
    if (topic == "health") topic = topics.health;
    if (topic == "tf") topic = topics.tf;
    EchoType type = EchoType::kOdom;
    if (type_name == "health" || (type_name.empty() && topic == topics.health)) {
        type = EchoType::kHealth;
    } else if (type_name == "tf" || (type_name.empty() && topic == topics.tf)) {
        type = EchoType::kTf;
    }

    auto participant = io::DdsParticipant::create(config.dds);
    if (!participant) {
        std::fprintf(stderr, "plumb echo: %s\n", participant.error().c_str());
        return 1;
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const io::DdsConfig& dds = config.dds;
    switch (type) {
        case EchoType::kHealth:
            return run_echo<io::HealthSample>(*participant, topic, io::dds_health_qos(dds),
                                              print_health, count, timeout_s);
        case EchoType::kTf:
            return run_echo<io::TransformSample>(*participant, topic, io::dds_tf_qos(dds), print_tf,
                                                 count, timeout_s);
        case EchoType::kOdom:
            break;
    }
    return run_echo<io::OdometryMsg>(*participant, topic, io::dds_odom_qos(dds), print_odom, count,
                                     timeout_s);
}

}  // namespace plumb::bench
