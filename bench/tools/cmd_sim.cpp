// `plumb sim`: one simulated sequence into a bag (ROS1, rosbag2 sqlite3 or MCAP) + TUM ground
// truth, or the standard suite.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/io/sim/simulator.hpp"

namespace plumb::bench {
namespace {

using sim::SimSpec;
using sim::SimSummary;

void usage(std::FILE* out) {
    std::fprintf(out,
                 "usage: plumb sim [options] --out X.bag          one sequence (+ X.gt.tum)\n"
                 "       plumb sim --format mcap [options] --out X.mcap   (db3: --out DIR)\n"
                 "       plumb sim --suite core [options] --out DIR   the standard population\n"
                 "\n"
                 "  --scene urban|hall|campus|corridor|tunnel   (urban)\n"
                 "  --motion vehicle|handheld|quadruped  (vehicle)\n"
                 "  --lidar vlp16|os1-64|avia            (vlp16; the rig of config/<lidar>.yaml)\n"
                 "  --start static|dynamic               (static: still for 2 s)\n"
                 "  --duration-s D                       (60)\n"
                 "  --seed N                             (1)\n"
                 "  --imu-rate-hz 200|400                (200)\n"
                 "  --gravity-mps2 G                     (9.809)\n"
                 "  --imu-g-units                        accelerometer in g\n"
                 "  --noise-scale S                      IMU and range noise x S (1)\n"
                 "  --compression none|bz2|lz4           (none; ROS1 bags only)\n"
                 "  --format bag|db3|mcap                (bag: ROS1; db3: a rosbag2 sqlite3\n"
                 "                                        folder; mcap: zstd chunks + summary)\n"
                 "  --suite core                         write >= 12 sequences and DIR/suite.csv\n"
                 "  --suite-scale F                      suite durations x F, 0 < F <= 1 (1)\n"
                 "  --help\n");
}

bool parse_double(const char* s, double* out) {
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0') return false;
    *out = v;
    return true;
}

bool parse_u64(const char* s, std::uint64_t* out) {
    if (*s == '-') return false;
    errno = 0;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s, &end, 10);
    if (errno != 0 || end == s || *end != '\0') return false;
    *out = v;
    return true;
}

// `parse(v)` into *out, or its message into *err.
template <class T, class Parse>
void parse_into(Parse parse, const char* v, T* out, std::string* err) {
    const auto r = parse(v);
    if (r) {
        *out = *r;
    } else {
        *err = r.error();
    }
}

void print_spec(const SimSpec& s, io::BagCompression compression, io::BagStorage format,
                const std::string& out) {
    const sim::LidarRig& rig = sim::lidar_rig(s.lidar);
    std::printf("plumb sim configuration\n");
    std::printf("  %-18s %s\n", "scene", sim::to_string(s.scene));
    std::printf("  %-18s %s\n", "motion", sim::to_string(s.motion));
    std::printf("  %-18s %s (%s, %s; %s)\n", "lidar", rig.name.c_str(), rig.lidar_topic.c_str(),
                rig.lidar_frame.c_str(), rig.config_file.c_str());
    std::printf("  %-18s %s\n", "start", sim::to_string(s.start));
    std::printf("  %-18s %.3f s\n", "duration", s.duration_s);
    std::printf("  %-18s %llu\n", "seed", static_cast<unsigned long long>(s.seed));
    std::printf("  %-18s %d Hz on %s%s\n", "imu", s.imu_rate_hz, rig.imu_topic.c_str(),
                s.imu_g_units ? " (acc in g)" : "");
    std::printf("  %-18s %.4f m/s^2\n", "gravity", s.gravity_mps2);
    std::printf("  %-18s %.3f (range sigma %.3f m, dropout %.1f%%)\n", "noise scale", s.noise_scale,
                rig.range_sigma_m * s.noise_scale, 100.0 * s.dropout_fraction);
    std::printf("  %-18s t=[%.5f %.5f %.5f] m\n", "extrinsic T_il", rig.t_imu_lidar_m.x(),
                rig.t_imu_lidar_m.y(), rig.t_imu_lidar_m.z());
    std::printf("  %-18s %s\n", "compression", to_string(compression));
    std::printf("  %-18s %s\n", "format", format_name(format));
    std::printf("  %-18s %s\n", "out", out.c_str());
}

void print_header() {
    std::printf("\n%-36s %8s %10s %8s %6s %8s %9s %9s %12s\n", "sequence", "dur[s]", "path[m]",
                "dz[m]", "scans", "imu", "pts/scan", "v[m/s]", "cpu ms/scan");
}

void print_row(const std::string& name, const SimSummary& s) {
    char speed[32];
    if (s.speed_max_mps > 0.0) {
        std::snprintf(speed, sizeof(speed), "%.1f-%.1f", s.speed_min_mps, s.speed_max_mps);
    } else {
        std::snprintf(speed, sizeof(speed), "-");  // still accelerating at the end
    }
    std::printf("%-36s %8.1f %10.1f %8.1f %6lld %8lld %9.0f %9s %12.2f\n", name.c_str(),
                s.duration_s, s.path_length_m, s.height_span_m, static_cast<long long>(s.scans),
                static_cast<long long>(s.imu_samples), s.mean_points_per_scan(), speed,
                s.ms_per_scan());
}

int run_suite(const SimSpec& base, io::BagCompression compression, io::BagStorage format,
              double scale, const std::string& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        std::fprintf(stderr, "plumb sim: cannot create %s: %s\n", dir.c_str(),
                     ec.message().c_str());
        return 1;
    }
    const auto entries = sim::core_suite(base.seed);
    std::printf("suite core: %zu sequences, durations x %.3f\n", entries.size(), scale);
    print_header();
    const std::string csv_path = dir + "/suite.csv";
    std::FILE* csv = std::fopen(csv_path.c_str(), "w");
    if (csv == nullptr) {
        std::fprintf(stderr, "plumb sim: cannot write %s\n", csv_path.c_str());
        return 1;
    }
    std::fprintf(csv,
                 "name,bag,gt,lidar,config,duration_s,path_length_m,motion,scene,start,seed,"
                 "scans,imu_samples,height_span_m\n");
    int rc = 0;
    for (const auto& e : entries) {
        SimSpec s = e.spec;
        s.duration_s = e.spec.duration_s * scale;
        s.imu_rate_hz = base.imu_rate_hz;
        s.gravity_mps2 = base.gravity_mps2;
        s.imu_g_units = base.imu_g_units;
        s.noise_scale = base.noise_scale;
        const std::string bag = e.name + (format == io::BagStorage::kRos1   ? ".bag"
                                          : format == io::BagStorage::kMcap ? ".mcap"
                                                                            : "");
        const auto result = simulate_to_bag(s, dir + "/" + bag, compression, format);
        if (!result) {
            std::fprintf(stderr, "plumb sim: %s: %s\n", e.name.c_str(), result.error().c_str());
            rc = 1;
            continue;
        }
        print_row(e.name, *result);
        std::fflush(stdout);
        std::fprintf(csv, "%s,%s,%s,%s,%s,%.3f,%.3f,%s,%s,%s,%llu,%lld,%lld,%.3f\n", e.name.c_str(),
                     bag.c_str(), ground_truth_path(bag).c_str(), sim::to_string(s.lidar),
                     sim::lidar_rig(s.lidar).config_file.c_str(), s.duration_s,
                     result->path_length_m, sim::to_string(s.motion), sim::to_string(s.scene),
                     sim::to_string(s.start), static_cast<unsigned long long>(s.seed),
                     static_cast<long long>(result->scans),
                     static_cast<long long>(result->imu_samples), result->height_span_m);
    }
    if (std::fclose(csv) != 0) rc = 1;
    std::printf("\nwrote %s\n", csv_path.c_str());
    return rc;
}

}  // namespace

int cmd_sim(int argc, char** argv) {
    SimSpec spec;
    io::BagCompression compression = io::BagCompression::kNone;
    io::BagStorage format = io::BagStorage::kRos1;
    std::string out;
    std::string suite;
    double suite_scale = 1.0;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            usage(stdout);
            return 0;
        }
        if (a == "--imu-g-units") {
            spec.imu_g_units = true;
            continue;
        }
        if (i + 1 >= argc) {
            std::fprintf(stderr, "plumb sim: %s needs a value (or is unknown)\n\n", a.c_str());
            usage(stderr);
            return 2;
        }
        const char* v = argv[++i];
        bool ok = true;
        std::string err;
        if (a == "--scene") {
            parse_into(sim::parse_scene, v, &spec.scene, &err);
        } else if (a == "--motion") {
            parse_into(sim::parse_motion, v, &spec.motion, &err);
        } else if (a == "--lidar") {
            parse_into(sim::parse_lidar, v, &spec.lidar, &err);
        } else if (a == "--start") {
            parse_into(sim::parse_start, v, &spec.start, &err);
        } else if (a == "--compression") {
            parse_into(parse_compression, v, &compression, &err);
        } else if (a == "--format") {
            parse_into(parse_format, v, &format, &err);
        } else if (a == "--duration-s") {
            ok = parse_double(v, &spec.duration_s);
        } else if (a == "--gravity-mps2") {
            ok = parse_double(v, &spec.gravity_mps2);
        } else if (a == "--noise-scale") {
            ok = parse_double(v, &spec.noise_scale);
        } else if (a == "--suite-scale") {
            ok = parse_double(v, &suite_scale) && suite_scale > 0.0 && suite_scale <= 1.0;
        } else if (a == "--seed") {
            ok = parse_u64(v, &spec.seed);
        } else if (a == "--imu-rate-hz") {
            double r = 0.0;
            ok = parse_double(v, &r) && r == static_cast<int>(r);
            spec.imu_rate_hz = ok ? static_cast<int>(r) : 0;
        } else if (a == "--out") {
            out = v;
        } else if (a == "--suite") {
            suite = v;
            if (suite != "core") err = "unknown suite '" + suite + "' (core)";
        } else {
            std::fprintf(stderr, "plumb sim: unknown option %s\n\n", a.c_str());
            usage(stderr);
            return 2;
        }
        if (!ok) err = "bad value '" + std::string(v) + "' for " + a;
        if (!err.empty()) {
            std::fprintf(stderr, "plumb sim: %s\n", err.c_str());
            return 2;
        }
    }
    if (out.empty()) {
        std::fprintf(stderr, "plumb sim: --out is required\n\n");
        usage(stderr);
        return 2;
    }
    const io::Status valid = sim::validate(spec);
    if (!valid) {
        std::fprintf(stderr, "plumb sim: %s\n", valid.error().c_str());
        return 2;
    }
    if (!suite.empty()) {
        std::printf(
            "plumb sim --suite %s: imu %d Hz, gravity %.4f m/s^2%s, noise x %.3f, "
            "compression %s, format %s, seed %llu, out %s\n",
            suite.c_str(), spec.imu_rate_hz, spec.gravity_mps2,
            spec.imu_g_units ? ", acc in g" : "", spec.noise_scale, to_string(compression),
            format_name(format), static_cast<unsigned long long>(spec.seed), out.c_str());
        return run_suite(spec, compression, format, suite_scale, out);
    }
    print_spec(spec, compression, format, out);
    std::fflush(stdout);
    const auto result = simulate_to_bag(spec, out, compression, format);
    if (!result) {
        std::fprintf(stderr, "plumb sim: %s\n", result.error().c_str());
        return 1;
    }
    print_header();
    print_row(sim::sequence_name(spec), *result);
    std::printf("\nwrote %s and %s (%lld points, %lld returns dropped, %lld GT poses)\n",
                out.c_str(), ground_truth_path(out).c_str(), static_cast<long long>(result->points),
                static_cast<long long>(result->dropped_returns),
                static_cast<long long>(result->ground_truth_poses));
    return 0;
}

}  // namespace plumb::bench
