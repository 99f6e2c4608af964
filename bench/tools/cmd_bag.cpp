// `plumb bag info PATH [--json]`: what a recording holds, for any storage (a ROS1 .bag, a rosbag2
// folder, a .db3 or an .mcap), like `rosbag info` / `ros2 bag info`.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/io/bag.hpp"

namespace plumb::bench {
namespace {

void usage(std::FILE* out) {
    std::fprintf(
        out,
        "usage: plumb bag info PATH [--json] [--read]\n"
        "  PATH: a ROS1 .bag, a rosbag2 folder (metadata.yaml), a .db3 or an .mcap\n"
        "  --json  one JSON object: storage, duration_s, start_ns, end_ns,\n"
        "          message_count, topics [{name, type, count, serialization_format}]\n"
        "  --read  also read and decode every message once (PointCloud2, Livox, Imu,\n"
        "          PoseStamped, Odometry) and report the read rate: read_s, read_mb,\n"
        "          read_mb_per_s, read_x_realtime, decoded, undecoded,\n"
        "          undecoded_by_type (types plumb does not decode are skipped, counted)\n");
}

struct ReadRate {
    double seconds = 0.0;
    double megabytes = 0.0;  // serialized message bytes
    std::uint64_t decoded = 0;
    std::uint64_t undecoded = 0;
    std::map<std::string, std::uint64_t> undecoded_by_type;  // unknown types are skipped
    std::string error;
};

// One pass over every message with the typed decoders, timed with the steady clock.
ReadRate read_all(const io::BagReader& bag) {
    ReadRate r;
    io::PointCloud2Msg cloud;
    io::LivoxCustomMsg livox;
    std::uint64_t bytes = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const io::Status st = bag.visit({}, [&](const io::BagMessage& m) {
        bytes += m.raw().size();
        const std::string& t = m.datatype();
        bool ok = false;
        if (t == io::kPointCloud2Type) {
            ok = m.to_pointcloud2(&cloud);
        } else if (t == io::kLivoxCustomType || t == io::kLivoxCustomType2) {
            ok = m.to_livox(&livox);
        } else if (t == io::kImuType) {
            ok = m.as_imu().has_value();
        } else if (t == io::kPoseStampedType) {
            ok = m.as_pose_stamped().has_value();
        } else if (t == io::kOdometryType) {
            ok = m.as_odometry().has_value();
        }
        if (ok) {
            ++r.decoded;
        } else {
            ++r.undecoded;
            ++r.undecoded_by_type[t];
        }
        return true;
    });
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.megabytes = static_cast<double>(bytes) * 1e-6;
    if (!st) r.error = st.error();
    return r;
}

int info(const std::string& path, bool json, bool read) {
    auto bag = io::BagReader::open(path);
    if (!bag) {
        std::fprintf(stderr, "plumb bag info: %s\n", bag.error().c_str());
        return 1;
    }
    const double duration_s = static_cast<double>(bag->end_ns() - bag->start_ns()) * 1e-9;
    const auto topics = bag->topics();
    ReadRate rate;
    if (read) rate = read_all(*bag);
    const double mb_s = rate.seconds > 0.0 ? rate.megabytes / rate.seconds : 0.0;
    const double x_rt = rate.seconds > 0.0 ? duration_s / rate.seconds : 0.0;
    if (json) {
        JsonWriter w(2);
        w.begin_object()
            .field("path", path)
            .field("storage", io::to_string(bag->storage()))
            .field("duration_s", duration_s)
            .field("start_ns", bag->start_ns())
            .field("end_ns", bag->end_ns())
            .field("message_count", bag->message_count())
            .key("topics")
            .begin_array();
        for (const auto& t : topics) {
            w.begin_object()
                .field("name", t.topic)
                .field("type", t.type)
                .field("count", t.count)
                .field("serialization_format", t.serialization_format)
                .end_object();
        }
        w.end_array();
        if (read) {
            w.field("read_s", rate.seconds)
                .field("read_mb", rate.megabytes)
                .field("read_mb_per_s", mb_s)
                .field("read_x_realtime", x_rt)
                .field("decoded", rate.decoded)
                .field("undecoded", rate.undecoded)
                .key("undecoded_by_type")
                .begin_object();
            for (const auto& [type, n] : rate.undecoded_by_type) w.field(type, n);
            w.end_object().field("read_error", rate.error);
        }
        w.end_object();
        std::fputs(w.str().c_str(), stdout);
        return rate.error.empty() ? 0 : 1;
    }
    std::printf("path:       %s\n", path.c_str());
    std::printf("storage:    %s\n", io::to_string(bag->storage()));
    std::printf("duration:   %.9f s\n", duration_s);
    // Seconds printed from the integer nanoseconds, exactly (a double holds 1.7e9 s to ~0.2 us).
    const auto stamp = [](const char* what, std::int64_t ns) {
        std::printf("%-11s %lld.%09lld s (%lld ns)\n", what,
                    static_cast<long long>(ns / 1'000'000'000LL),
                    static_cast<long long>(ns % 1'000'000'000LL), static_cast<long long>(ns));
    };
    stamp("start:", bag->start_ns());
    stamp("end:", bag->end_ns());
    std::printf("messages:   %llu\n", static_cast<unsigned long long>(bag->message_count()));
    std::printf("topics:\n");
    for (const auto& t : topics) {
        std::printf("  %-32s %-40s %8llu msgs  %s\n", t.topic.c_str(), t.type.c_str(),
                    static_cast<unsigned long long>(t.count), t.serialization_format.c_str());
    }
    if (read) {
        std::printf(
            "read:       %.1f MB in %.3f s: %.1f MB/s, %.1f x real time (%llu decoded, "
            "%llu not decoded)\n",
            rate.megabytes, rate.seconds, mb_s, x_rt, static_cast<unsigned long long>(rate.decoded),
            static_cast<unsigned long long>(rate.undecoded));
        for (const auto& [type, n] : rate.undecoded_by_type) {
            std::printf("  not decoded: %-40s %8llu msgs\n", type.c_str(),
                        static_cast<unsigned long long>(n));
        }
        if (!rate.error.empty()) std::printf("read error: %s\n", rate.error.c_str());
    }
    return rate.error.empty() ? 0 : 1;
}

}  // namespace

int cmd_bag(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (std::string(argv[1]) != "info") {
        std::fprintf(stderr, "plumb bag: unknown subcommand '%s'\n\n", argv[1]);
        usage(stderr);
        return 2;
    }
    std::string path;
    bool json = false;
    bool read = false;
    for (int i = 2; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--json") {
            json = true;
        } else if (a == "--read") {
            read = true;
        } else if (a == "--help" || a == "-h") {
            usage(stdout);
            return 0;
        } else if (path.empty() && a.rfind("--", 0) != 0) {
            path = a;
        } else {
            std::fprintf(stderr, "plumb bag info: unexpected argument %s\n\n", a.c_str());
            usage(stderr);
            return 2;
        }
    }
    if (path.empty()) {
        std::fprintf(stderr, "plumb bag info: PATH is required\n\n");
        usage(stderr);
        return 2;
    }
    return info(path, json, read);
}

}  // namespace plumb::bench
