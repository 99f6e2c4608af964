#include "plumb/bench/write_bag.hpp"

#include <cinttypes>
#include <cstdio>
#include <memory>

#include "plumb/io/bag.hpp"
#include "plumb/io/encode.hpp"
#include "plumb/io/rosbag2.hpp"
#include "plumb/io/sim/names.hpp"

namespace plumb::bench {
namespace {

using sim::LidarKind;
using sim::LidarRig;
using sim::Simulator;

struct FileCloser {
    void operator()(std::FILE* f) const {
        if (f != nullptr) std::fclose(f);
    }
};

// TUM line with the stamp printed from integer nanoseconds, so it is exact (a double holds a
// 1.7e9 s stamp only to ~0.2 us).
bool write_gt_line(std::FILE* f, std::int64_t stamp_ns, const io::GroundTruthPose& gt) {
    const std::int64_t sec = stamp_ns / 1'000'000'000LL;
    const std::int64_t frac = stamp_ns % 1'000'000'000LL;
    const Eigen::Quaterniond q = gt.q_world_body.normalized();
    return std::fprintf(f, "%" PRId64 ".%09" PRId64 " %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", sec,
                        frac, gt.pos_world_m.x(), gt.pos_world_m.y(), gt.pos_world_m.z(), q.x(),
                        q.y(), q.z(), q.w()) > 0;
}

}  // namespace

constexpr sim::NameTable<io::BagCompression, 3> kCompressionNames = {
    {io::BagCompression::kNone, "none"},
    {io::BagCompression::kBz2, "bz2"},
    {io::BagCompression::kLz4, "lz4"}};

const char* to_string(io::BagCompression c) { return sim::name_of(kCompressionNames, c); }

io::Expected<io::BagCompression> parse_compression(const std::string& name) {
    return sim::parse_name(kCompressionNames, name, "compression");
}

constexpr sim::NameTable<io::BagStorage, 3> kFormatNames = {{io::BagStorage::kRos1, "bag"},
                                                            {io::BagStorage::kSqlite3, "db3"},
                                                            {io::BagStorage::kMcap, "mcap"}};

const char* format_name(io::BagStorage s) { return sim::name_of(kFormatNames, s); }

io::Expected<io::BagStorage> parse_format(const std::string& name) {
    return sim::parse_name(kFormatNames, name, "format");
}

std::string ground_truth_path(const std::string& bag_path) {
    std::string p = bag_path;
    while (p.size() > 1 && p.back() == '/') p.pop_back();  // a rosbag2 folder
    for (const std::string ext : {".bag", ".mcap", ".db3"}) {
        if (p.size() > ext.size() && p.compare(p.size() - ext.size(), ext.size(), ext) == 0) {
            return p.substr(0, p.size() - ext.size()) + ".gt.tum";
        }
    }
    return p + ".gt.tum";
}

namespace {

// The two writers behind one call: today's ROS1 BagWriter, or a Rosbag2Writer.
class AnyWriter {
  public:
    static io::Expected<AnyWriter> open(const std::string& path, io::BagCompression c,
                                        io::BagStorage s) {
        AnyWriter w;
        if (s == io::BagStorage::kRos1) {
            auto b = io::BagWriter::open(path, c);
            if (!b) return io::Error{b.error()};
            w.ros1_ = std::make_unique<io::BagWriter>(std::move(b).value());
        } else {
            auto r = io::Rosbag2Writer::open(path, s);
            if (!r) return io::Error{r.error()};
            w.ros2_ = std::make_unique<io::Rosbag2Writer>(std::move(r).value());
        }
        return w;
    }
    template <class Msg>
    io::Status write(const std::string& topic, const Msg& m) {
        return ros1_ ? ros1_->write(topic, m) : ros2_->write(topic, m);
    }
    io::Status close() { return ros1_ ? ros1_->close() : ros2_->close(); }

  private:
    std::unique_ptr<io::BagWriter> ros1_;
    std::unique_ptr<io::Rosbag2Writer> ros2_;
};

}  // namespace

io::Expected<sim::SimSummary> simulate_to_bag(const sim::SimSpec& spec, const std::string& bag_path,
                                              io::BagCompression compression,
                                              io::BagStorage storage) {
    auto created = Simulator::create(spec);
    if (!created) return io::Error{created.error()};
    Simulator& sim = **created;
    auto writer = AnyWriter::open(bag_path, compression, storage);
    if (!writer) return io::Error{writer.error()};
    const std::string gt_path = ground_truth_path(bag_path);
    std::unique_ptr<std::FILE, FileCloser> gt(std::fopen(gt_path.c_str(), "w"));
    if (!gt) return io::Error{"cannot open " + gt_path + " for writing"};

    const LidarRig& rig = sim.rig();
    std::uint32_t seq_imu = 0;
    std::uint32_t seq_scan = 0;
    std::uint32_t seq_gt = 0;
    io::SourceEvent ev;
    while (sim.next(&ev)) {
        const std::int64_t stamp_ns = sim.last_stamp_ns();
        io::Status st = io::Ok{};
        switch (ev.kind) {
            case io::EventKind::kImu: {
                const io::Header h{seq_imu++, stamp_ns, "imu_link"};
                st = writer->write(rig.imu_topic, io::encode_imu(ev.imu, h));
                break;
            }
            case io::EventKind::kGroundTruth: {
                io::PoseStampedMsg m;
                m.header = io::Header{seq_gt++, stamp_ns, "world"};
                m.position_m = ev.ground_truth.pos_world_m;
                m.orientation = ev.ground_truth.q_world_body;
                st = writer->write(sim::kGroundTruthTopic, m);
                if (st && !write_gt_line(gt.get(), stamp_ns, ev.ground_truth)) {
                    return io::Error{"write failed on " + gt_path};
                }
                break;
            }
            case io::EventKind::kScan: {
                const io::Header h{seq_scan++, stamp_ns, rig.lidar_frame};
                switch (rig.kind) {
                    case LidarKind::kVlp16:
                        st = writer->write(rig.lidar_topic, io::encode_velodyne(ev.scan, h));
                        break;
                    case LidarKind::kOs1_64:
                        st = writer->write(rig.lidar_topic, io::encode_ouster(ev.scan, h));
                        break;
                    case LidarKind::kAvia:
                        st = writer->write(rig.lidar_topic, io::encode_livox(ev.scan, h));
                        break;
                }
                break;
            }
        }
        if (!st) return io::Error{"writing " + bag_path + ": " + st.error()};
    }
    const io::Status closed = writer->close();
    if (!closed) return io::Error{"closing " + bag_path + ": " + closed.error()};
    if (std::fflush(gt.get()) != 0) return io::Error{"write failed on " + gt_path};
    return sim.summary();
}

}  // namespace plumb::bench
