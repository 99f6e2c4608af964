// The whole plumb configuration, as loaded from one YAML file (DESIGN.md §4). Keys are grouped
// like FAST-LIO2's (`common`, `preprocess`, `mapping`) so its users can port their files, plus
// `estimator`, `health`, `dds`, `can`, `service`. `load_config` is the only YAML parser.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "plumb/core/config.hpp"
#include "plumb/core/health_config.hpp"
#include "plumb/io/can_config.hpp"
#include "plumb/io/dds_config.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/service_config.hpp"
#include "plumb/smoother/smoother_config.hpp"

namespace plumb::io {

// FAST-LIO2's preprocess.lidar_type numbering is kept for porting (1 Livox, 2 Velodyne,
// 3 Ouster); Hesai and generic are plumb's additions.
enum class LidarType : int { kLivox = 1, kVelodyne = 2, kOuster = 3, kHesai = 4, kGeneric = 5 };

// FAST-LIO2's preprocess.timestamp_unit numbering: 0 s, 1 ms, 2 us, 3 ns.
enum class TimeUnit : int { kSecond = 0, kMillisecond = 1, kMicrosecond = 2, kNanosecond = 3 };

// Where a recorded message's stamp comes from: its header (the sensor's clock, the default), or
// the bag's record time (the recording host's clock at arrival), for drivers that leave header
// stamps zero or not increasing. Live DDS input always uses the header.
enum class StampSource : int { kHeader = 0, kRecordTime = 1 };

struct CommonConfig {
    std::string lid_topic = "/velodyne_points";  // LiDAR topic (bag) or DDS topic suffix
    std::string imu_topic = "/imu/data";
    std::string gt_topic;                     // optional ground truth (PoseStamped/Odometry)
    double time_offset_lidar_to_imu_s = 0.0;  // added to LiDAR stamps
    std::string lid_stamp = "header";         // "header" | "record_time" (StampSource)
    std::string imu_stamp = "header";         // "header" | "record_time" (StampSource)

    StampSource lid_stamp_source() const { return parse_stamp_source(lid_stamp); }
    StampSource imu_stamp_source() const { return parse_stamp_source(imu_stamp); }
    static StampSource parse_stamp_source(const std::string& name) {
        return name == "record_time" ? StampSource::kRecordTime : StampSource::kHeader;
    }
};

// How a PointCloud2's header stamp relates to its points (preprocess.scan_stamp).
enum class ScanStamp : int {
    kAuto = 0,        // per-point times are relative to the header stamp; a negative one moves
                      // the scan start back (drivers that stamp the end with negative offsets)
    kFirstPoint = 1,  // the header stamp is the time of the earliest point
    kLastPoint = 2,   // the header stamp is the time of the latest point (Luminar)
    kAbsolute = 3,    // per-point times are absolute; the scan starts at the earliest point and
                      // the header stamp is not used (zero or meaningless header stamps)
};

struct PreprocessConfig {
    LidarType lidar_type = LidarType::kVelodyne;
    int scan_line = 16;                           // rings
    double scan_rate_hz = 10.0;                   // sweeps per second
    TimeUnit timestamp_unit = TimeUnit::kSecond;  // unit of the per-point time field
    std::string time_field;                       // empty: the type's default (time, t, timestamp)
    bool time_absolute = false;       // per-point time is absolute (Hesai) rather than an offset
    std::string time_field_nsec;      // nanosecond field of a split pair (time_field = seconds)
    std::string scan_stamp = "auto";  // auto | first_point | last_point | absolute (ScanStamp)

    ScanStamp scan_stamp_convention() const {
        if (scan_stamp == "first_point") return ScanStamp::kFirstPoint;
        if (scan_stamp == "last_point") return ScanStamp::kLastPoint;
        if (scan_stamp == "absolute") return ScanStamp::kAbsolute;
        return ScanStamp::kAuto;
    }
    double blind_m = 0.5;             // points closer than this are dropped
    int point_filter_num = 2;         // keep every n-th point (FAST-LIO2)
    double filter_size_surf_m = 0.5;  // input VoxelGrid leaf
    // Who downsamples: "plumb" (our grid, the default) or "pcl" (PCL's VoxelGrid, the reference
    // it reproduces bit for bit; kept for comparison, it allocates per scan).
    std::string voxel_impl = "plumb";
    double det_range_m = 300.0;  // points farther are dropped
};

struct PlumbConfig {
    std::string source_file;  // where it was loaded from (for messages)
    CommonConfig common;
    PreprocessConfig preprocess;
    core::EstimatorConfig estimator;
    // estimator.kind: "iekf" (the filter) or "smoother" (the keyframe smoother, which reads
    // `estimator` too and `smoother` for its own settings).
    std::string estimator_kind = "iekf";
    smoother::SmootherConfig smoother;
    core::HealthConfig health;
    DdsConfig dds;
    ServiceConfig service;
    CanConfig can;

    bool uses_smoother() const { return estimator_kind == "smoother"; }
};

// Loads and validates a config file. An unknown key, a wrong type, an out-of-range value or a
// missing file is an error naming the key, the file and the line.
//
// A top-level `include: FILE` (or `include: [A, B]`) loads those files first, paths relative to
// the including file; the including file's keys then override theirs (a later list entry
// overrides an earlier one), alias spellings included. Included files may include others, up to
// 8 files deep; a cycle, a missing file or a non-name is an error at the include's line, and a
// problem inside an included file names that file and its line. config/rigs/ and config/base/
// hold the files the shipped configs include.
Expected<PlumbConfig> load_config(const std::string& path);

// The same, then each "KEY=VALUE" of `overrides` (a dotted key path, a YAML value) replaces or
// adds that key before validation, as `plumb replay --set` and campaign files use it. A bad
// override is an error that names it.
Expected<PlumbConfig> load_config(const std::string& path,
                                  const std::vector<std::string>& overrides);

// Parses YAML text (used by tests and by `plumb` for built-in defaults); `origin` names the
// source in messages, and its directory is where relative includes are looked up.
Expected<PlumbConfig> parse_config(const std::string& yaml_text, const std::string& origin,
                                   const std::vector<std::string>& overrides = {});

// One row of the loader's schema, for listings and documentation.
struct ConfigKeyInfo {
    std::string path;      // e.g. "mapping.acc_cov"
    std::string expected;  // e.g. "a number >= 0"
    std::string note;      // unit, alias or "accepted, unused" remark
};
std::vector<ConfigKeyInfo> config_keys();

// Writes every canonical key with its value as YAML that parse_config reads back to the same
// config (tools print it as their full configuration; the manifest hashes it).
std::string dump_config(const PlumbConfig& config);

}  // namespace plumb::io
