// `plumb play`: publishes a bag's LiDAR and IMU topics onto DDS with the original timing, like
// rosbag play, so plumbd (or any ROS 2 node) can be fed from a recording.
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "plumb/bench/cli.hpp"
#include "plumb/bench/commands.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/decode.hpp"
#include "plumb/io/rosbag2.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb play BAG --config FILE [options]\n"
    "\n"
    "Publishes the bag's common.lid_topic and common.imu_topic onto DDS (topic names, domain and\n"
    "QoS from the config's dds section) at the pace of their record times, like rosbag play.\n"
    "\n"
    "options:\n"
    "  --config FILE      plumb YAML config; required\n"
    "  --rate R           play at R x real time (1); 0: as fast as the writers go\n"
    "  --loop             start over at the end (stamps repeat, as with rosbag play --loop)\n"
    "  --wait-readers N   before playing, wait until N readers match each topic (0)\n"
    "  --wait-s S         give up waiting for readers after S seconds (10)\n"
    "  --mute-lidar S,D   publish no LiDAR from S to S+D seconds into the bag (a sensor outage;\n"
    "                     may be given several times)\n"
    "  --mute-imu S,D     the same for the IMU\n"
    "  --clouds-at-end    publish each cloud when its last point was measured (header stamp plus\n"
    "                     its largest point time), as a driver does, not at its record time\n"
    "  --clock-out FILE   write the wall-clock mapping: steady-clock ns at which bag time T0 is\n"
    "                     played, T0 in ns and the rate (for latency measurements)\n"
    "  --enclave DIR      DDS Security from this SROS2 enclave (overrides dds.security.enclave;\n"
    "                     \"\" turns security off)\n"
    "  --quiet            no configuration or summary lines\n";

struct MuteWindow {
    double start_s = 0.0;  // from the first message of the bag
    double duration_s = 0.0;
    bool contains(double t_s) const { return t_s >= start_s && t_s < start_s + duration_s; }
};

// A recording is played without loss: a deep writer history lets the reliable protocol repair
// what a busy reader's socket dropped, and makes the writer wait at Cyclone's high-water mark
// instead of overwriting clouds never acknowledged (keep-last cloud_depth would, at --rate 0).
constexpr std::size_t kPlayCloudDepth = 64;

std::atomic<bool> g_stop{false};

void on_signal(int /*sig*/) { g_stop.store(true); }

struct PlayOptions {
    std::string bag_path;
    std::string config_path;
    double rate = 1.0;
    bool loop = false;
    std::size_t wait_readers = 0;
    double wait_s = 10.0;
    bool quiet = false;
    std::vector<MuteWindow> mute_lidar;
    std::vector<MuteWindow> mute_imu;
    bool clouds_at_end = false;
    std::string clock_out;
    std::optional<std::string> enclave;  // --enclave: replaces dds.security.enclave
};

bool parse_window(const char* s, MuteWindow* w) {
    const std::string text = s;
    const std::size_t comma = text.find(',');
    if (comma == std::string::npos) return false;
    char* end = nullptr;
    const std::string a = text.substr(0, comma);
    const std::string b = text.substr(comma + 1);
    w->start_s = std::strtod(a.c_str(), &end);
    if (a.empty() || *end != '\0' || !(w->start_s >= 0.0)) return false;
    w->duration_s = std::strtod(b.c_str(), &end);
    return !b.empty() && *end == '\0' && w->duration_s > 0.0;
}

bool muted(const std::vector<MuteWindow>& windows, double t_s) {
    return std::any_of(windows.begin(), windows.end(),
                       [t_s](const MuteWindow& w) { return w.contains(t_s); });
}

bool parse_number(const char* s, double* out) {
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0') return false;
    *out = v;
    return true;
}

// Sleeps until `deadline` in short steps, so Ctrl-C stops a slow-rate play promptly.
void sleep_until(std::chrono::steady_clock::time_point deadline) {
    constexpr auto kStep = std::chrono::milliseconds(50);
    while (!g_stop.load()) {
        const auto now = std::chrono::steady_clock::now();
        if (now >= deadline) return;
        std::this_thread::sleep_for(
            std::min<std::chrono::steady_clock::duration>(deadline - now, kStep));
    }
}

// One bag message read, converted and (for --clouds-at-end) decoded ahead of its due time,
// so the playing thread only sleeps and writes: reading and decoding a 3 MB sweep takes
// milliseconds, and done on the playing thread it would make every IMU sample after the
// sweep late by as much.
struct PlayItem {
    enum class Kind { kImu, kCloud, kLivox, kPassEnd, kFailed };
    Kind kind = Kind::kImu;
    std::int64_t time_ns = 0;  // record time
    io::ImuMsg imu;
    std::unique_ptr<io::PointCloud2Msg> cloud;  // kCloud, from the read-ahead's pool
    std::unique_ptr<io::LivoxCustomMsg> livox;  // kLivox
    double end_stamp_s = -1.0;                  // kCloud with --clouds-at-end; < 0: unknown
    std::string error;                          // kFailed
};

// The reading thread and a bounded queue between it and the playing thread. At most
// kMaxItems messages and kCloudBuffers clouds are in flight; cloud buffers go back to a pool
// and are reused, so a sweep is read into warm memory of the right size.
class ReadAhead {
  public:
    static constexpr std::size_t kMaxItems = 2048;  // 2 s of 1 kHz IMU
    static constexpr std::size_t kCloudBuffers = 6;

    ReadAhead(io::BagReader* bag, const io::PlumbConfig* config, bool lidar_is_livox,
              bool decode_end, bool loop)
        : bag_(bag), config_(config), livox_(lidar_is_livox), decode_end_(decode_end), loop_(loop) {
        for (std::size_t i = 0; i < kCloudBuffers; ++i) {
            if (livox_) {
                free_livox_.push_back(std::make_unique<io::LivoxCustomMsg>());
            } else {
                free_clouds_.push_back(std::make_unique<io::PointCloud2Msg>());
            }
        }
        thread_ = std::thread([this] { run(); });
    }
    ReadAhead(const ReadAhead&) = delete;
    ReadAhead& operator=(const ReadAhead&) = delete;
    ~ReadAhead() {
        close();
        thread_.join();
    }

    // The next item in bag order; false once the bag (every pass) is played or close() ran.
    bool pop(PlayItem* out) {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return !items_.empty() || done_ || closed_; });
        if (items_.empty() || closed_) return false;
        *out = std::move(items_.front());
        items_.pop_front();
        changed_.notify_all();
        return true;
    }
    // Hands a cloud buffer back for reuse (null: nothing to hand back).
    void recycle(std::unique_ptr<io::PointCloud2Msg> b) { give_back(std::move(b), &free_clouds_); }
    void recycle(std::unique_ptr<io::LivoxCustomMsg> b) { give_back(std::move(b), &free_livox_); }
    void close() {
        const std::lock_guard<std::mutex> lock(mutex_);
        closed_ = true;
        changed_.notify_all();
    }
    std::uint64_t unreadable() const { return unreadable_.load(); }

  private:
    // Waits for room (and, for a cloud, a free buffer); false once closed.
    bool wait_room(bool need_cloud) {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] {
            if (closed_) return true;
            if (items_.size() >= kMaxItems) return false;
            return !need_cloud || !(livox_ ? free_livox_.empty() : free_clouds_.empty());
        });
        return !closed_;
    }
    void push(PlayItem item) {
        const std::lock_guard<std::mutex> lock(mutex_);
        items_.push_back(std::move(item));
        changed_.notify_all();
    }
    template <class T>
    void give_back(std::unique_ptr<T> b, std::vector<std::unique_ptr<T>>* pool) {
        if (!b) return;
        const std::lock_guard<std::mutex> lock(mutex_);
        pool->push_back(std::move(b));
        changed_.notify_all();
    }
    template <class T>
    std::unique_ptr<T> take_buffer(std::vector<std::unique_ptr<T>>* pool) {
        const std::lock_guard<std::mutex> lock(mutex_);
        std::unique_ptr<T> b = std::move(pool->back());
        pool->pop_back();
        return b;
    }
    // A pooled buffer that convert() fills from the message; when the message is unreadable it
    // is counted, the buffer goes back to its pool and the result is null.
    template <class T, class Convert>
    std::unique_ptr<T> fill_buffer(std::vector<std::unique_ptr<T>>* pool, Convert convert) {
        std::unique_ptr<T> b = take_buffer(pool);
        if (convert(b.get())) return b;
        ++unreadable_;
        give_back(std::move(b), pool);
        return nullptr;
    }
    void finish() {
        const std::lock_guard<std::mutex> lock(mutex_);
        done_ = true;
        changed_.notify_all();
    }

    void run() {
        const std::string& lid_topic = config_->common.lid_topic;
        const std::string& imu_topic = config_->common.imu_topic;
        io::BagMessage msg;
        core::Scan decoded;
        io::Diagnostics diag;
        do {
            io::BagCursor cursor = bag_->read({lid_topic, imu_topic});
            bool any = false;
            while (cursor.next(&msg)) {
                any = true;
                const bool is_lidar = msg.topic() == lid_topic;
                if (!wait_room(is_lidar)) return finish();
                PlayItem item;
                item.time_ns = msg.time_ns();
                if (is_lidar && livox_) {
                    item.kind = PlayItem::Kind::kLivox;
                    item.livox = fill_buffer(
                        &free_livox_, [&](io::LivoxCustomMsg* b) { return msg.to_livox(b); });
                    if (!item.livox) continue;
                } else if (is_lidar) {
                    item.kind = PlayItem::Kind::kCloud;
                    item.cloud = fill_buffer(&free_clouds_, [&](io::PointCloud2Msg* b) {
                        return msg.to_pointcloud2(b);
                    });
                    if (!item.cloud) continue;
                    if (decode_end_ && io::decode_pointcloud2(*item.cloud, config_->preprocess,
                                                              lid_topic, &decoded, &diag, true)) {
                        item.end_stamp_s = decoded.end_stamp_s();
                    }
                } else {
                    std::optional<io::ImuMsg> imu = msg.as_imu();
                    if (!imu) {
                        ++unreadable_;
                        continue;
                    }
                    item.kind = PlayItem::Kind::kImu;
                    item.imu = *imu;
                }
                push(std::move(item));
            }
            PlayItem end;
            end.kind = cursor.failed() ? PlayItem::Kind::kFailed : PlayItem::Kind::kPassEnd;
            end.error = cursor.error();
            if (!wait_room(false)) return finish();
            push(std::move(end));
            if (cursor.failed() || !any) break;  // --loop over nothing would spin
        } while (loop_);
        finish();
    }

    io::BagReader* bag_;
    const io::PlumbConfig* config_;
    const bool livox_;
    const bool decode_end_;
    const bool loop_;
    std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<PlayItem> items_;
    std::vector<std::unique_ptr<io::PointCloud2Msg>> free_clouds_;
    std::vector<std::unique_ptr<io::LivoxCustomMsg>> free_livox_;
    bool done_ = false;
    bool closed_ = false;
    std::atomic<std::uint64_t> unreadable_{0};
    std::thread thread_;
};

// The command line into *opt; -1 to go on, else the exit code (0 after --help, 2 on a usage
// error, with its message printed).
int parse_args(int argc, char** argv, PlayOptions* opt) {
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) { return option_value(argc, argv, &i, "play", name); };
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        } else if (a == "--config") {
            opt->config_path = value("--config");
        } else if (a == "--rate") {
            const char* v = value("--rate");
            if (!parse_number(v, &opt->rate) || !(opt->rate >= 0.0)) {
                std::fprintf(stderr, "plumb play: --rate needs a number >= 0, got '%s'\n", v);
                return 2;
            }
        } else if (a == "--loop") {
            opt->loop = true;
        } else if (a == "--wait-readers") {
            const char* v = value("--wait-readers");
            double n = 0.0;
            if (!parse_number(v, &n) || n < 0.0 || n > 1000.0 || n != static_cast<int>(n)) {
                std::fprintf(stderr, "plumb play: --wait-readers needs 0..1000, got '%s'\n", v);
                return 2;
            }
            opt->wait_readers = static_cast<std::size_t>(n);
        } else if (a == "--wait-s") {
            const char* v = value("--wait-s");
            if (!parse_number(v, &opt->wait_s) || !(opt->wait_s >= 0.0)) {
                std::fprintf(stderr, "plumb play: --wait-s needs a number >= 0, got '%s'\n", v);
                return 2;
            }
        } else if (a == "--mute-lidar" || a == "--mute-imu") {
            const char* v = value(a.c_str());
            MuteWindow w;
            if (!parse_window(v, &w)) {
                std::fprintf(stderr,
                             "plumb play: %s needs START,DURATION in s (>= 0, > 0), got '%s'\n",
                             a.c_str(), v);
                return 2;
            }
            (a == "--mute-lidar" ? opt->mute_lidar : opt->mute_imu).push_back(w);
        } else if (a == "--clouds-at-end") {
            opt->clouds_at_end = true;
        } else if (a == "--clock-out") {
            opt->clock_out = value("--clock-out");
        } else if (a == "--enclave") {
            opt->enclave = value("--enclave");
        } else if (a == "--quiet") {
            opt->quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "plumb play: unknown option '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        } else if (opt->bag_path.empty()) {
            opt->bag_path = a;
        } else {
            std::fprintf(stderr, "plumb play: one bag only ('%s')\n", a.c_str());
            return 2;
        }
    }
    if (opt->bag_path.empty() || opt->config_path.empty()) {
        std::fprintf(stderr, "plumb play: BAG and --config are required\n\n%s", kUsage);
        return 2;
    }
    return -1;
}

// The bag's two topics as the config names them, checked for their types.
struct PlayTopics {
    std::optional<io::BagTopicInfo> lid_info;
    std::optional<io::BagTopicInfo> imu_info;
    bool livox = false;  // the LiDAR topic holds Livox CustomMsg
};

// False, with the message printed, when the bag has neither topic or one of another type.
bool check_topics(const PlayOptions& opt, const io::PlumbConfig& config, const io::BagReader& bag,
                  PlayTopics* t) {
    const std::string& lid_topic = config.common.lid_topic;
    const std::string& imu_topic = config.common.imu_topic;
    t->lid_info = bag.topic(lid_topic);
    t->imu_info = bag.topic(imu_topic);
    if (!t->lid_info && !t->imu_info) {
        std::string have;
        for (const auto& info : bag.topics()) {
            have += " " + info.topic + " (" + info.datatype + ")";
        }
        std::fprintf(stderr, "plumb play: %s has neither %s nor %s; it has:%s\n",
                     opt.bag_path.c_str(), lid_topic.c_str(), imu_topic.c_str(), have.c_str());
        return false;
    }
    t->livox = t->lid_info && (t->lid_info->datatype == io::kLivoxCustomType ||
                               t->lid_info->datatype == io::kLivoxCustomType2);
    if (t->lid_info && !t->livox && t->lid_info->datatype != io::kPointCloud2Type) {
        std::fprintf(stderr, "plumb play: %s is %s; expected %s or a Livox CustomMsg\n",
                     lid_topic.c_str(), t->lid_info->datatype.c_str(), io::kPointCloud2Type);
        return false;
    }
    if (t->imu_info && t->imu_info->datatype != io::kImuType) {
        std::fprintf(stderr, "plumb play: %s is %s; expected %s\n", imu_topic.c_str(),
                     t->imu_info->datatype.c_str(), io::kImuType);
        return false;
    }
    return true;
}

// The DDS side: one participant and a writer per topic the bag has. Declared before the
// writers, the participant outlives them.
struct PlayWriters {
    io::DdsTopics topics;
    io::DdsQos cloud_qos;
    std::optional<io::DdsParticipant> participant;
    std::optional<io::DdsWriter<io::PointCloud2Msg>> cloud;
    std::optional<io::DdsWriter<io::LivoxCustomMsg>> livox;
    std::optional<io::DdsWriter<io::ImuMsg>> imu;
};

// Creates one writer into *slot: "" on success, else its error.
template <class Msg>
std::string open_writer(const io::DdsParticipant& participant, const std::string& topic,
                        const io::DdsQos& qos, std::optional<io::DdsWriter<Msg>>* slot) {
    auto writer = io::DdsWriter<Msg>::create(participant, topic, qos);
    if (!writer) return writer.error();
    slot->emplace(std::move(writer).value());
    return {};
}

// "" when every writer the topics need exists, else the first error.
std::string open_writers(const io::PlumbConfig& config, const PlayTopics& t, PlayWriters* w) {
    const io::DdsConfig& dds = config.dds;
    w->topics = io::resolve_dds_topics(config);
    w->cloud_qos = io::dds_cloud_writer_qos(dds);
    w->cloud_qos.depth = std::max(w->cloud_qos.depth, kPlayCloudDepth);
    auto participant = io::DdsParticipant::create(dds);
    if (!participant) return participant.error();
    w->participant.emplace(std::move(participant).value());
    std::string error;
    if (t.lid_info && t.livox) {
        error = open_writer(*w->participant, w->topics.lidar, w->cloud_qos, &w->livox);
    } else if (t.lid_info) {
        error = open_writer(*w->participant, w->topics.lidar, w->cloud_qos, &w->cloud);
    }
    if (t.imu_info && error.empty()) {
        error = open_writer(*w->participant, w->topics.imu, io::dds_imu_writer_qos(dds), &w->imu);
    }
    return error;
}

void print_configuration(const PlayOptions& opt, const io::PlumbConfig& config, const PlayTopics& t,
                         const PlayWriters& w) {
    const io::DdsConfig& dds = config.dds;
    std::printf("plumb play configuration\n");
    std::printf("  %-14s %s\n", "bag", opt.bag_path.c_str());
    std::printf("  %-14s %s\n", "config", opt.config_path.c_str());
    std::printf("  %-14s domain %d, xml %s\n", "dds", dds.domain_id,
                dds.config_xml.empty() ? "(CYCLONEDDS_URI or defaults)" : dds.config_xml.c_str());
    if (t.lid_info) {
        std::printf("  %-14s %s -> %s (%s, %llu msgs, %s depth %zu)\n", "lidar",
                    config.common.lid_topic.c_str(), w.topics.lidar.c_str(),
                    t.livox ? io::kDdsLivoxCustomTypeName : io::kDdsPointCloud2TypeName,
                    static_cast<unsigned long long>(t.lid_info->count),
                    w.cloud_qos.reliable ? "reliable" : "best effort", w.cloud_qos.depth);
    }
    if (t.imu_info) {
        std::printf("  %-14s %s -> %s (%s, %llu msgs, %s depth %zu)\n", "imu",
                    config.common.imu_topic.c_str(), w.topics.imu.c_str(), io::kDdsImuTypeName,
                    static_cast<unsigned long long>(t.imu_info->count), "reliable", dds.imu_depth);
    }
    std::printf("  %-14s %g%s%s\n", "rate", opt.rate, opt.rate == 0.0 ? " (flat out)" : " x",
                opt.loop ? ", loop" : "");
    std::fflush(stdout);
}

// --wait-readers: false, with the message printed, when too few matched within --wait-s.
bool wait_for_readers(const PlayOptions& opt, const PlayWriters& w) {
    auto matched = [&] {
        const bool c = !w.cloud || w.cloud->matched_readers() >= opt.wait_readers;
        const bool l = !w.livox || w.livox->matched_readers() >= opt.wait_readers;
        const bool m = !w.imu || w.imu->matched_readers() >= opt.wait_readers;
        return c && l && m;
    };
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(opt.wait_s));
    while (!matched() && !g_stop.load()) {
        if (std::chrono::steady_clock::now() >= deadline) {
            std::fprintf(stderr, "plumb play: fewer than %zu readers matched within %g s\n",
                         opt.wait_readers, opt.wait_s);
            return false;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
}

// The playing thread: paces the read-ahead's items to their record times and writes them, with
// the mute windows and --clouds-at-end's held cloud; counts what went out.
class Player {
  public:
    Player(const PlayOptions& opt, PlayWriters* writers, ReadAhead* ahead)
        : opt_(opt), w_(*writers), ahead_(*ahead) {}

    // Every item of every pass; false after a failure (its message printed).
    bool run() {
        PlayItem item;
        while (!g_stop.load() && ahead_.pop(&item)) {
            if (item.kind == PlayItem::Kind::kPassEnd || item.kind == PlayItem::Kind::kFailed) {
                if (!g_stop.load()) send_held();
                ahead_.recycle(std::move(held_cloud_));
                bag_t0_ns_ = -1;
                if (item.kind == PlayItem::Kind::kFailed) {
                    std::fprintf(stderr, "plumb play: %s\n", item.error.c_str());
                    return false;
                }
                continue;
            }
            if (bag_t0_ns_ < 0 && !start_pass(item.time_ns)) return false;
            const double offset_s = static_cast<double>(item.time_ns - bag_t0_ns_) * 1e-9;
            // A cloud held for its end time goes out before anything recorded after that time.
            if (held_cloud_ && held_due_s_ <= offset_s) send_held();
            if (opt_.rate > 0.0) {
                sleep_until(due(offset_s));
                if (g_stop.load()) break;
            }
            play(&item, offset_s);
        }
        return true;
    }

    std::uint64_t clouds = 0;
    std::uint64_t imus = 0;
    std::uint64_t muted_msgs = 0;
    std::uint64_t write_errors = 0;

  private:
    // A pass starts when its first message is played (the read-ahead is filling before that);
    // the first pass writes --clock-out. False when that file cannot be written.
    bool start_pass(std::int64_t time_ns) {
        bag_t0_ns_ = time_ns;
        pass_start_ = std::chrono::steady_clock::now();
        if (opt_.clock_out.empty() || clock_written_) return true;
        clock_written_ = true;
        std::FILE* f = std::fopen(opt_.clock_out.c_str(), "w");
        if (f == nullptr) {
            std::fprintf(stderr, "plumb play: cannot write %s\n", opt_.clock_out.c_str());
            return false;
        }
        // steady_clock is CLOCK_MONOTONIC: other processes on the host read the same.
        std::fprintf(f, "steady_t0_ns %lld\nbag_t0_ns %lld\nrate %.9g\n",
                     static_cast<long long>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                pass_start_.time_since_epoch())
                                                .count()),
                     static_cast<long long>(bag_t0_ns_), opt_.rate);
        std::fclose(f);
        return true;
    }

    std::chrono::steady_clock::time_point due(double offset_s) const {
        return pass_start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(offset_s / opt_.rate));
    }

    void report(const io::Status& st) {
        if (!st && write_errors++ < 5) std::fprintf(stderr, "plumb play: %s\n", st.error().c_str());
    }

    void send_held() {
        if (!held_cloud_) return;
        if (opt_.rate > 0.0) sleep_until(due(held_due_s_));
        const io::Status st = w_.cloud->write(*held_cloud_);
        if (st) ++clouds;
        report(st);
        ahead_.recycle(std::move(held_cloud_));
    }

    // One item at its due time: muted, held for its end time, or written.
    void play(PlayItem* item, double offset_s) {
        const bool is_lidar = item->kind != PlayItem::Kind::kImu;
        if (muted(is_lidar ? opt_.mute_lidar : opt_.mute_imu, offset_s)) {
            ++muted_msgs;
            ahead_.recycle(std::move(item->cloud));
            ahead_.recycle(std::move(item->livox));
            return;
        }
        io::Status st = io::Ok{};
        if (item->kind == PlayItem::Kind::kCloud && w_.cloud) {
            if (item->end_stamp_s >= 0.0) {
                send_held();  // the previous sweep ended before this one's record time
                held_due_s_ =
                    std::max(offset_s, item->end_stamp_s - static_cast<double>(bag_t0_ns_) * 1e-9);
                held_cloud_ = std::move(item->cloud);
                return;
            }
            st = w_.cloud->write(*item->cloud);
            if (st) ++clouds;
            ahead_.recycle(std::move(item->cloud));
        } else if (item->kind == PlayItem::Kind::kLivox && w_.livox) {
            st = w_.livox->write(*item->livox);
            if (st) ++clouds;
            ahead_.recycle(std::move(item->livox));
        } else if (item->kind == PlayItem::Kind::kImu && w_.imu) {
            st = w_.imu->write(item->imu);
            if (st) ++imus;
        }
        report(st);
    }

    const PlayOptions& opt_;
    PlayWriters& w_;
    ReadAhead& ahead_;
    std::int64_t bag_t0_ns_ = -1;
    std::chrono::steady_clock::time_point pass_start_;
    std::unique_ptr<io::PointCloud2Msg> held_cloud_;  // --clouds-at-end: waits for its end time
    double held_due_s_ = -1.0;                        // bag-relative
    bool clock_written_ = false;
};

}  // namespace

int cmd_play(int argc, char** argv) {
    // Each cloud written is serialised into a buffer of megabytes that Cyclone frees once it is
    // acknowledged. Keep freed memory in the heap (not handed back to the kernel), so the next
    // cloud reuses warm pages instead of faulting in fresh ones while it is due on the wire.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    PlayOptions opt;
    if (const int rc = parse_args(argc, argv, &opt); rc >= 0) return rc;

    auto config = io::load_config(opt.config_path);
    if (!config) {
        std::fprintf(stderr, "plumb play: %s\n", config.error().c_str());
        return 1;
    }
    if (!apply_enclave_option("play", opt.enclave, &config->dds)) return 1;
    auto bag = io::BagReader::open(opt.bag_path);
    if (!bag) {
        std::fprintf(stderr, "plumb play: %s\n", bag.error().c_str());
        return 1;
    }
    PlayTopics topics;
    if (!check_topics(opt, *config, *bag, &topics)) return 1;
    PlayWriters writers;
    if (const std::string error = open_writers(*config, topics, &writers); !error.empty()) {
        std::fprintf(stderr, "plumb play: %s\n", error.c_str());
        return 1;
    }
    if (!opt.quiet) print_configuration(opt, *config, topics, writers);

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    if (opt.wait_readers > 0 && !wait_for_readers(opt, writers)) return 1;

    ReadAhead ahead(&*bag, &*config, topics.livox, opt.clouds_at_end && writers.cloud.has_value(),
                    opt.loop);
    const auto wall_start = std::chrono::steady_clock::now();
    Player player(opt, &writers, &ahead);
    const bool played = player.run();
    ahead.close();
    const std::uint64_t unreadable = ahead.unreadable();
    if (!played) return 1;

    // Reliable readers get everything before the writers go away.
    constexpr double kAckTimeoutS = 5.0;
    bool acked = true;
    if (writers.cloud) acked = writers.cloud->wait_for_acks(kAckTimeoutS) && acked;
    if (writers.livox) acked = writers.livox->wait_for_acks(kAckTimeoutS) && acked;
    if (writers.imu) acked = writers.imu->wait_for_acks(kAckTimeoutS) && acked;
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (!opt.quiet) {
        std::printf("published %llu clouds and %llu IMU samples in %.2f s (%llu muted)%s%s\n",
                    static_cast<unsigned long long>(player.clouds),
                    static_cast<unsigned long long>(player.imus), wall_s,
                    static_cast<unsigned long long>(player.muted_msgs),
                    g_stop.load() ? " (stopped)" : "",
                    acked ? "" : "; some readers did not acknowledge everything");
    }
    if (unreadable > 0) {
        std::fprintf(stderr, "plumb play: %llu messages could not be read and were skipped\n",
                     static_cast<unsigned long long>(unreadable));
    }
    if (player.write_errors > 0) {
        std::fprintf(stderr, "plumb play: %llu messages could not be written\n",
                     static_cast<unsigned long long>(player.write_errors));
    }
    return player.write_errors > 0 || unreadable > 0 ? 1 : 0;
}

}  // namespace plumb::bench
