// `plumb bag info PATH [--json]`: what a recording holds, for any storage (a ROS1 .bag, a rosbag2
// folder, a .db3 or an .mcap), like `rosbag info` / `ros2 bag info`.
#include <cstdint>
#include <cstdio>
#include <string>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/io/bag.hpp"

namespace plumb::bench {
namespace {

void usage(std::FILE* out) {
    std::fprintf(out,
                 "usage: plumb bag info PATH [--json]\n"
                 "  PATH: a ROS1 .bag, a rosbag2 folder (metadata.yaml), a .db3 or an .mcap\n"
                 "  --json  one JSON object: storage, duration_s, start_ns, end_ns,\n"
                 "          message_count, topics [{name, type, count, serialization_format}]\n");
}

int info(const std::string& path, bool json) {
    auto bag = io::BagReader::open(path);
    if (!bag) {
        std::fprintf(stderr, "plumb bag info: %s\n", bag.error().c_str());
        return 1;
    }
    const double duration_s = static_cast<double>(bag->end_ns() - bag->start_ns()) * 1e-9;
    const auto topics = bag->topics();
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
        w.end_array().end_object();
        std::fputs(w.str().c_str(), stdout);
        return 0;
    }
    std::printf("path:       %s\n", path.c_str());
    std::printf("storage:    %s\n", io::to_string(bag->storage()));
    std::printf("duration:   %.9f s\n", duration_s);
    std::printf("start:      %.9f s (%lld ns)\n", static_cast<double>(bag->start_ns()) * 1e-9,
                static_cast<long long>(bag->start_ns()));
    std::printf("end:        %.9f s (%lld ns)\n", static_cast<double>(bag->end_ns()) * 1e-9,
                static_cast<long long>(bag->end_ns()));
    std::printf("messages:   %llu\n", static_cast<unsigned long long>(bag->message_count()));
    std::printf("topics:\n");
    for (const auto& t : topics) {
        std::printf("  %-32s %-40s %8llu msgs  %s\n", t.topic.c_str(), t.type.c_str(),
                    static_cast<unsigned long long>(t.count), t.serialization_format.c_str());
    }
    return 0;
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
    for (int i = 2; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--json") {
            json = true;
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
    return info(path, json);
}

}  // namespace plumb::bench
