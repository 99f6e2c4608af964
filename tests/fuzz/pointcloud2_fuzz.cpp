// PointCloud2 decoding, every LiDAR type: one selector byte (type, time unit, absolute time,
// missing-time fallback, preprocessing), one for the scan stamp convention and a named split
// time pair, then a serialized ROS1 sensor_msgs/PointCloud2 (the
// bytes a bag carries). The ROS1 deserializer, decode_pointcloud2 and the preprocessor must
// refuse or count anything malformed; the decoded scan must hold only finite points with
// non-negative times.
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "fuzz_bytes.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/decode.hpp"
#include "plumb/io/preprocess.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::ByteReader in(data, size);
    const std::uint8_t sel = in.u8();
    static const io::LidarType kTypes[] = {io::LidarType::kVelodyne, io::LidarType::kOuster,
                                           io::LidarType::kHesai, io::LidarType::kGeneric,
                                           io::LidarType::kLivox};
    io::PreprocessConfig cfg;
    cfg.lidar_type = kTypes[(sel & 7U) % 5];
    cfg.time_absolute = (sel & 8U) != 0;
    cfg.timestamp_unit = static_cast<io::TimeUnit>((sel >> 4) & 3U);
    const bool allow_missing_time = (sel & 64U) != 0;
    const bool preprocess = (sel & 128U) != 0;
    // Second selector: the scan stamp convention, and a split sec/nsec time pair named.
    const std::uint8_t sel2 = in.u8();
    static const char* const kStamps[] = {"auto", "first_point", "last_point", "absolute"};
    cfg.scan_stamp = kStamps[sel2 & 3U];
    if ((sel2 & 4U) != 0) {
        cfg.time_field = "time_sec";
        cfg.time_field_nsec = "time_nsec";
    }

    const io::BagMessage msg = io::BagMessage::from_raw(
        "/points", io::kPointCloud2Type, io::ros1_md5sum(io::kPointCloud2Type), 1, in.rest());
    io::PointCloud2Msg cloud;
    if (!msg.to_pointcloud2(&cloud)) return 0;  // refused by the ROS1 deserializer
    core::Scan scan;
    io::Diagnostics diag;
    io::PointTimeLayout layout;
    if (!io::decode_pointcloud2(cloud, cfg, "/points", &scan, &diag, allow_missing_time, &layout)) {
        return 0;
    }
    for (const core::LidarPoint& p : scan.points) {
        if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m) ||
            !std::isfinite(p.time_s) || p.time_s < 0.0F) {
            std::abort();
        }
    }
    if (!std::isfinite(scan.start_stamp_s) || !(scan.duration_s >= 0.0)) std::abort();
    if (preprocess) {
        io::Preprocessor pre(cfg, 4096);
        core::Scan out;
        const io::PreprocessStats st = pre.run(scan, &out);
        if (st.points_down != out.points.size() || st.points_in != scan.points.size()) std::abort();
    }
    return 0;
}
