// Writes the fuzz targets' seed corpus into OUT/TARGET/: messages made by our own encoders
// (every LiDAR layout, Livox, IMU, CAN frames of several frame maps, DDS samples from our
// writers' serialiser, bags from our writer, configs and trajectories as shipped or written by
// us) plus small pieces of ../shared/testdata where it is present. Deterministic: the same
// build writes the same bytes. Usage: make_corpus OUT

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "common/private_netns.hpp"
#include "fuzz/can_map.hpp"
#include "fuzz/fuzz_bytes.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/can_codec.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/encode.hpp"
#include "plumb/io/rosbag2.hpp"
#include "plumb/io/trajectory_io.hpp"

namespace fs = std::filesystem;
using namespace plumb;
using fuzz::ByteWriter;

namespace {

fs::path g_out;

void seed(const std::string& target, const std::string& name, const std::vector<std::uint8_t>& b) {
    fs::create_directories(g_out / target);
    std::ofstream(g_out / target / name, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

std::vector<std::uint8_t> text_bytes(const std::string& s) { return {s.begin(), s.end()}; }

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The first `lines` lines of a text file.
std::string head(const fs::path& p, int lines) {
    std::ifstream in(p);
    std::string out, line;
    for (int i = 0; i < lines && std::getline(in, line); ++i) out += line + "\n";
    return out;
}

// A small scan: a ring of points on a wall, with per-point times over 0.1 s.
core::Scan small_scan(int n) {
    core::Scan s;
    s.start_stamp_s = 100.0;
    s.duration_s = 0.1;
    for (int i = 0; i < n; ++i) {
        core::LidarPoint p;
        const double a = 2.0 * M_PI * i / n;
        p.x_m = static_cast<float>(5.0 * std::cos(a));
        p.y_m = static_cast<float>(5.0 * std::sin(a));
        p.z_m = static_cast<float>(0.1 * (i % 16) - 0.8);
        p.intensity = static_cast<float>(i % 100);
        p.time_s = static_cast<float>(0.1 * i / n);
        p.ring = static_cast<std::uint16_t>(i % 16);
        s.points.push_back(p);
    }
    return s;
}

core::ImuSample imu_sample(double t) {
    core::ImuSample s;
    s.stamp_s = t;
    s.gyr_radps = Eigen::Vector3d(0.01, -0.02, 0.3);
    s.acc_mps2 = Eigen::Vector3d(0.2, -0.1, 9.81);
    return s;
}

// The ROS1 bytes of each message our writer puts in a bag, in write order.
std::vector<std::vector<std::uint8_t>> ros1_bytes(const fs::path& bag_path) {
    std::vector<std::vector<std::uint8_t>> out;
    auto bag = io::BagReader::open(bag_path.string());
    if (!bag) return out;
    (void)bag->visit({}, [&](const io::BagMessage& m) {
        out.push_back(m.raw());
        return true;
    });
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_corpus OUT\n");
        return 2;
    }
    g_out = argv[1];
    const fs::path shared = PLUMB_SHARED_TESTDATA;
    const fs::path tmp = g_out / "tmp";
    fs::create_directories(tmp);

    // Messages through our ROS1 writer: clouds of every layout, Livox, IMU.
    const io::Header h{0, 100'000'000'000, "lidar"};
    const core::Scan scan = small_scan(48);
    const io::PointCloud2Msg clouds[] = {io::encode_velodyne(scan, h), io::encode_ouster(scan, h),
                                         io::encode_hesai(scan, h), io::encode_luminar(scan, h)};
    const fs::path bag_path = tmp / "messages.bag";
    {
        auto w = io::BagWriter::open(bag_path.string());
        if (!w) return 1;
        for (const auto& c : clouds) (void)w->write("/points", c);  // 4 clouds
        (void)w->write("/livox/lidar", io::encode_livox(scan, h));
        for (int i = 0; i < 3; ++i) {
            (void)w->write("/imu",
                           io::encode_imu(imu_sample(100.0 + 0.005 * i),
                                          io::Header{0, 100'000'000'000 + 5'000'000 * i, "imu"}));
        }
        (void)w->close();
    }
    const auto raw = ros1_bytes(bag_path);
    if (raw.size() != 8) {
        std::fprintf(stderr, "make_corpus: expected 8 messages back, got %zu\n", raw.size());
        return 1;
    }
    // Selector bytes: Velodyne s, Ouster ns (unit 3), Hesai absolute, generic, with the
    // preprocessing bit on some.
    // The second byte: scan stamp auto, auto, auto, and for Luminar last_point with the split
    // pair named.
    const std::uint8_t sel[] = {0x00, 0x31, 0x8A, 0x03};
    const std::uint8_t sel2[] = {0x00, 0x00, 0x00, 0x06};
    for (int k = 0; k < 4; ++k) {
        for (int j = 0; j < 2; ++j) {
            const std::uint8_t s = j == 0 ? sel[k] : static_cast<std::uint8_t>(sel[k] | 0x80U);
            seed("pointcloud2", "cloud" + std::to_string(k) + "_" + std::to_string(j),
                 ByteWriter().put(s).put(sel2[k]).raw(raw[static_cast<std::size_t>(k)]).bytes());
        }
    }
    seed("pointcloud2", "generic_missing_time",
         ByteWriter().put(std::uint8_t{0x43}).put(std::uint8_t{0}).raw(raw[0]).bytes());
    seed("pointcloud2", "luminar_auto",
         ByteWriter().put(std::uint8_t{0x03}).put(std::uint8_t{0}).raw(raw[3]).bytes());
    seed("livox", "livox", raw[4]);
    for (int i = 0; i < 3; ++i) seed("imu", "imu" + std::to_string(i), raw[5U + i]);

    // Bags: ours (uncompressed, bz2, lz4) and the small recorded fixtures.
    seed("bag", "ours_none", text_bytes(read_file(bag_path)));
    for (const auto c : {io::BagCompression::kBz2, io::BagCompression::kLz4}) {
        const fs::path p = tmp / (c == io::BagCompression::kBz2 ? "bz2.bag" : "lz4.bag");
        {
            auto w = io::BagWriter::open(p.string(), c);
            if (!w) return 1;
            (void)w->write("/points", clouds[0]);
            (void)w->write("/imu", io::encode_imu(imu_sample(100.0), h));
            (void)w->close();
        }
        seed("bag", p.stem().string(), text_bytes(read_file(p)));
    }
    for (const char* f : {"bags/no-messages.bag", "bags/example-unsorted-chunks.bag"}) {
        if (fs::exists(shared / f)) {
            seed("bag", fs::path(f).stem().string(), text_bytes(read_file(shared / f)));
        }
    }

    // MCAP (mcap_fuzz): ours with zstd chunks and a summary, and the same cut after DataEnd
    // (no summary, no footer: the linear scan).
    {
        const fs::path p = tmp / "ours.mcap";
        {
            auto w = io::Rosbag2Writer::open(p.string(), io::BagStorage::kMcap);
            if (!w) {
                std::fprintf(stderr, "make_corpus: %s\n", w.error().c_str());
                return 1;
            }
            (void)w->write("/points", clouds[0]);
            for (int i = 0; i < 3; ++i) {
                (void)w->write("/imu",
                               io::encode_imu(imu_sample(100.0 + 0.005 * i),
                                              io::Header{0, h.stamp_ns + 5'000'000 * i, "imu"}));
            }
            (void)w->close();
        }
        const std::string whole = read_file(p);
        seed("mcap", "ours_zstd_summary", text_bytes(whole));
        const std::string data_end("\x0f\x04\0\0\0\0\0\0\0", 9);
        const auto at = whole.rfind(data_end);
        if (at != std::string::npos) {
            seed("mcap", "ours_no_summary", text_bytes(whole.substr(0, at + 13)));
        }
    }

    // CAN: several frame maps, each with frames from our encoder, plus a heartbeat.
    std::vector<fuzz::CanMapBytes> maps(4);
    maps[1].flags = 1 | 16 | 32 | 128;  // combined, big endian, xor, counter
    maps[1].dlc = 8;
    maps[1].accel_bytes[0] = 0;
    maps[1].accel_bytes[1] = 1;
    maps[1].accel_bytes[2] = 2;
    maps[1].gyro_bytes[0] = 3;
    maps[1].gyro_bytes[1] = 4;
    maps[1].gyro_bytes[2] = 5;
    maps[1].value_bytes = 1;
    maps[1].counter_byte = 6;
    maps[2].flags = 2 | 4 | 64;  // extended, FD, sum
    maps[2].dlc = 16;
    maps[2].value_bytes = 4;
    maps[2].accel_bytes[1] = 4;
    maps[2].accel_bytes[2] = 8;
    maps[2].gyro_bytes[1] = 4;
    maps[2].gyro_bytes[2] = 8;
    maps[2].checksum_byte = 15;
    maps[2].accel_id = 0x18FF0100;
    maps[2].gyro_id = 0x18FF0101;
    maps[2].heartbeat_flags = 1 | 4;
    maps[3].flags = 8 | 128;  // split, unsigned, counter
    maps[3].heartbeat_flags = 2;
    for (std::size_t k = 0; k < maps.size(); ++k) {
        ByteWriter w;
        maps[k].write(&w);
        const io::CanConfig cfg = maps[k].config();
        const auto map = io::make_imu_frame_map(cfg);
        const auto hb = io::make_heartbeat_map(cfg);
        if (!map || !hb) {
            std::fprintf(stderr, "make_corpus: CAN map %zu refused: %s\n", k,
                         !map ? map.error().c_str() : hb.error().c_str());
            return 1;
        }
        for (int i = 0; i < 4; ++i) {
            io::CanFrame a, g;
            const int n = io::encode_imu_frames(*map, imu_sample(0.005 * i),
                                                static_cast<std::uint8_t>(i), &a, &g);
            fuzz::write_frame(&w, a, 100);
            if (n == 2) fuzz::write_frame(&w, g, 100);
        }
        io::Heartbeat beat;
        beat.gap_ms = 120;
        beat.counter = 3;
        fuzz::write_frame(&w, io::encode_heartbeat(*hb, beat), 1000);
        seed("can", "map" + std::to_string(k), w.bytes());
    }

    // Configs: the shipped files as they are (their includes resolve beside them).
    for (const auto& e : fs::directory_iterator(fs::path(PLUMB_SOURCE_DIR) / "config")) {
        if (e.path().extension() == ".yaml") {
            seed("config", e.path().stem().string(), text_bytes(read_file(e.path())));
        }
    }
    for (const auto& e : fs::directory_iterator(fs::path(PLUMB_SOURCE_DIR) / "config/rigs")) {
        seed("config", "rig_" + e.path().stem().string(), text_bytes(read_file(e.path())));
    }

    // Trajectories: written by us in each format, and heads of recorded ones.
    io::Trajectory traj;
    for (int i = 0; i < 6; ++i) {
        io::StampedPose p;
        p.stamp_s = 10.0 + 0.1 * i;
        p.pos_m = Eigen::Vector3d(0.5 * i, 0.1 * i, 0.0);
        p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitZ()));
        traj.push_back(p);
    }
    const std::pair<io::TrajectoryFormat, std::uint8_t> formats[] = {
        {io::TrajectoryFormat::kTum, 0},
        {io::TrajectoryFormat::kKitti, 1},
        {io::TrajectoryFormat::kEuroc, 2}};
    for (const auto& [f, s] : formats) {
        const fs::path p = tmp / (std::string("traj.") + io::to_string(f));
        if (!io::write_trajectory(p.string(), traj, f)) return 1;
        seed("trajectory", std::string("ours_") + io::to_string(f),
             ByteWriter().put(s).text(read_file(p)).bytes());
    }
    const std::pair<const char*, std::uint8_t> recorded[] = {
        {"trajectories/freiburg1_xyz-groundtruth.txt", 0},
        {"real/kitti00/poses_gt.txt", 1},
        {"euroc_v1_02/groundtruth.csv", 2}};
    for (const auto& [f, s] : recorded) {
        if (fs::exists(shared / f)) {
            seed("trajectory", fs::path(f).stem().string(),
                 ByteWriter().put(s).text(head(shared / f, 12)).bytes());
        }
    }

    // DDS: our writers' bytes for each type the deserialiser target reads.
    (void)test::enter_private_netns();
    io::DdsConfig dcfg;
    dcfg.config_xml = std::string(PLUMB_SOURCE_DIR) + "/config/cyclonedds-loopback.xml";
    auto pp = io::DdsParticipant::create(dcfg);
    if (!pp) {
        std::fprintf(stderr, "make_corpus: %s\n", pp.error().c_str());
        return 1;
    }
    const auto dds_seed = [&](const std::string& name, std::uint8_t s, const auto& msg) {
        auto b = io::dds_serialize(*pp, msg);
        if (b) seed("dds", name, ByteWriter().put(s).raw(*b).bytes());
    };
    dds_seed("velodyne", 0, clouds[0]);
    dds_seed("ouster", 0, clouds[1]);
    dds_seed("livox", 1, io::encode_livox(scan, h));
    dds_seed("imu", 2, io::encode_imu(imu_sample(100.0), h));
    io::OdometryMsg odom;
    odom.header = h;
    odom.child_frame_id = "body";
    dds_seed("odometry", 3, odom);
    io::HealthSample health;
    health.frame_id = "map";
    health.message = "ok";
    health.layout = "online";
    dds_seed("health", 4, health);

    // The estimator: a few programs (IMU samples, a fuzzed scan, library scans, polls).
    {
        ByteWriter w;
        for (int i = 0; i < 20; ++i) {
            w.put(std::uint8_t{0}).put(std::uint16_t{500});  // IMU every 5 ms
            w.put(std::int16_t{10}).put(std::int16_t{-20}).put(std::int16_t{300});
            w.put(std::int16_t{200}).put(std::int16_t{-100}).put(std::int16_t{9810});
        }
        w.put(std::uint8_t{4}).put(std::uint8_t{0});  // a library scan
        w.put(std::uint8_t{5});                       // poll
        w.put(std::uint8_t{1}).put(std::uint8_t{8});  // a fuzzed scan of 8 points
        w.put(std::uint16_t{0}).put(std::uint16_t{1000});
        for (int i = 0; i < 8; ++i) {
            w.put(std::int16_t(500 + 10 * i)).put(std::int16_t(-300)).put(std::int16_t(50));
            w.put(std::uint8_t(i * 30));
        }
        w.put(std::uint8_t{2}).put(std::uint8_t{3}).put(std::int32_t{-200});  // dup, jump back
        w.put(std::uint8_t{0x88}).put(std::uint16_t{500});  // IMU with a NaN, then poll
        for (int i = 0; i < 6; ++i) w.put(std::int16_t{0});
        w.put(std::uint8_t{0});
        seed("estimator", "program0", w.bytes());
    }
    fs::remove_all(tmp);
    for (const auto& e : fs::directory_iterator(g_out)) {
        std::size_t n = 0;
        for (const auto& f : fs::directory_iterator(e.path())) {
            (void)f;
            ++n;
        }
        std::printf("%s: %zu seeds\n", e.path().filename().c_str(), n);
    }
    return 0;
}
