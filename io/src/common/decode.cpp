#include "plumb/io/decode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <limits>
#include <string>

namespace plumb::io {
namespace {

// |q| within 1 +- this counts as a unit quaternion: float32 drivers round to ~1e-7, a
// non-normalised filter output or a zero "no estimate" quaternion is far outside.
constexpr double kUnitQuaternionTolerance = 1e-3;

template <class T>
double read_as(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));  // unaligned-safe; the fields of a point are packed
    return static_cast<double>(v);
}

// The sensor_msgs/PointField datatypes, one row each, in the order of their values (1..8).
struct FieldTypeInfo {
    PointFieldType type;
    const char* name;
    std::uint32_t size;
    double (*read)(const std::uint8_t*);
};
constexpr FieldTypeInfo kFieldTypes[] = {
    {PointFieldType::kInt8, "int8", 1, &read_as<std::int8_t>},
    {PointFieldType::kUint8, "uint8", 1, &read_as<std::uint8_t>},
    {PointFieldType::kInt16, "int16", 2, &read_as<std::int16_t>},
    {PointFieldType::kUint16, "uint16", 2, &read_as<std::uint16_t>},
    {PointFieldType::kInt32, "int32", 4, &read_as<std::int32_t>},
    {PointFieldType::kUint32, "uint32", 4, &read_as<std::uint32_t>},
    {PointFieldType::kFloat32, "float32", 4, &read_as<float>},
    {PointFieldType::kFloat64, "float64", 8, &read_as<double>},
};

constexpr bool rows_follow_the_values() {
    for (std::size_t i = 0; i < std::size(kFieldTypes); ++i) {
        if (static_cast<std::size_t>(kFieldTypes[i].type) != i + 1) return false;
    }
    return true;
}
static_assert(rows_follow_the_values(), "kFieldTypes row i must be datatype i + 1");

// The row of a datatype; nullptr when it is not a sensor_msgs/PointField datatype.
const FieldTypeInfo* field_type(std::uint8_t datatype) {
    if (datatype == 0 || datatype > std::size(kFieldTypes)) return nullptr;
    return &kFieldTypes[datatype - 1];
}

std::uint32_t field_type_size(std::uint8_t datatype) {
    const FieldTypeInfo* t = field_type(datatype);
    return t == nullptr ? 0 : t->size;
}

const char* field_type_name(std::uint8_t datatype) {
    const FieldTypeInfo* t = field_type(datatype);
    return t == nullptr ? "invalid" : t->name;
}

// Reads one field value as double. The type was validated before the point loop.
double read_value(const std::uint8_t* p, std::uint8_t datatype) {
    const FieldTypeInfo* t = field_type(datatype);
    return t == nullptr ? 0.0 : t->read(p);
}

double unit_scale_s(TimeUnit unit) {
    switch (unit) {
        case TimeUnit::kSecond:
            return 1.0;
        case TimeUnit::kMillisecond:
            return 1e-3;
        case TimeUnit::kMicrosecond:
            return 1e-6;
        case TimeUnit::kNanosecond:
            return 1e-9;
    }
    return 1.0;
}

// A field located in the message and checked to fit inside a point.
struct FieldAccess {
    bool present = false;
    std::uint32_t offset = 0;
    std::uint8_t datatype = 0;
};

std::string list_fields(const PointCloud2Msg& msg) {
    std::string names;
    for (const auto& f : msg.fields) {
        if (!names.empty()) names += ", ";
        names += f.name + ":" + field_type_name(f.datatype);
    }
    return names.empty() ? std::string("none") : names;
}

// Finds `name`; false (after a rejection) when it is present but unusable.
bool locate(const PointCloud2Msg& msg, const std::string& name, const std::string& topic,
            Diagnostics* diag, FieldAccess* out) {
    *out = FieldAccess{};
    const auto it = std::find_if(msg.fields.begin(), msg.fields.end(),
                                 [&](const PointField& f) { return f.name == name; });
    if (it == msg.fields.end()) return true;
    const std::uint32_t size = field_type_size(it->datatype);
    if (size == 0 || it->count == 0) {
        diag->reject(kCloudBadFieldType, topic, msg.header.stamp_s(),
                     "field '" + name + "' has datatype " + std::to_string(it->datatype) +
                         " and count " + std::to_string(it->count) +
                         " (sensor_msgs/PointField datatypes are 1..8, count >= 1)");
        return false;
    }
    if (static_cast<std::uint64_t>(it->offset) + size > msg.point_step) {
        diag->reject(kCloudBadPointStep, topic, msg.header.stamp_s(),
                     "field '" + name + "' at offset " + std::to_string(it->offset) + " (" +
                         field_type_name(it->datatype) + ") does not fit in point_step " +
                         std::to_string(msg.point_step));
        return false;
    }
    out->present = true;
    out->offset = it->offset;
    out->datatype = it->datatype;
    return true;
}

bool is_float_type(std::uint8_t datatype) {
    return datatype == static_cast<std::uint8_t>(PointFieldType::kFloat32) ||
           datatype == static_cast<std::uint8_t>(PointFieldType::kFloat64);
}

// Counts the non-finite points a decoder skipped; a scan left with none is refused, with the
// detail `describe()` gives (built only then).
template <class Describe>
bool keep_finite_points(std::uint64_t nonfinite, const std::string& topic, double stamp_s,
                        const core::Scan* out, Diagnostics* diag, Describe describe) {
    if (nonfinite > 0) diag->count(kCloudNonfinitePoints, nonfinite);
    if (!out->points.empty()) return true;
    diag->reject(kCloudEmpty, topic, stamp_s, describe());
    return false;
}

// Shifts the start back to the earliest point when offsets are negative, then checks the span.
bool finish_times(double min_offset_s, double max_offset_s, double limit_s,
                  const std::string& topic, double stamp_s, const std::string& unit_hint,
                  core::Scan* out, Diagnostics* diag) {
    if (max_offset_s - min_offset_s > limit_s) {
        diag->reject(kCloudTimeOutOfRange, topic, stamp_s,
                     "per-point times span " + std::to_string(max_offset_s - min_offset_s) +
                         " s, more than " + std::to_string(limit_s) + " s for one sweep" +
                         unit_hint);
        return false;
    }
    if (min_offset_s < 0.0) {
        out->start_stamp_s += min_offset_s;
        for (auto& p : out->points) p.time_s -= static_cast<float>(min_offset_s);
        max_offset_s -= min_offset_s;
    }
    out->duration_s = std::max(0.0, max_offset_s);
    return true;
}

}  // namespace

std::string default_time_field(LidarType type) {
    switch (type) {
        case LidarType::kOuster:
            return "t";
        case LidarType::kHesai:
            return "timestamp";
        case LidarType::kVelodyne:
        case LidarType::kLivox:
        case LidarType::kGeneric:
            return "time";
    }
    return "time";
}

double max_scan_duration_s(const PreprocessConfig& cfg) {
    const double period_s = cfg.scan_rate_hz > 0.0 ? 1.0 / cfg.scan_rate_hz : 1.0;
    return std::max(1.0, 3.0 * period_s);
}

bool decode_pointcloud2(const PointCloud2Msg& msg, const PreprocessConfig& cfg,
                        const std::string& topic, core::Scan* out, Diagnostics* diag,
                        bool allow_missing_time) {
    const double stamp_s = msg.header.stamp_s();
    out->points.clear();
    out->start_stamp_s = stamp_s;
    out->duration_s = 0.0;
    out->has_point_time = true;

    if (msg.is_bigendian) {
        diag->reject(kCloudBigEndian, topic, stamp_s,
                     "big-endian point data is not supported (no ROS1 LiDAR driver writes it)");
        return false;
    }
    if (msg.point_step == 0) {
        diag->reject(kCloudBadPointStep, topic, stamp_s, "point_step is 0");
        return false;
    }
    const std::uint64_t width = msg.width;
    const std::uint64_t height = msg.height;
    if (width * height == 0) {
        diag->reject(
            kCloudEmpty, topic, stamp_s,
            "cloud has " + std::to_string(width) + " x " + std::to_string(height) + " points");
        return false;
    }
    const std::uint64_t row_bytes = width * msg.point_step;
    if (msg.row_step < row_bytes ||
        static_cast<std::uint64_t>(msg.data.size()) < (height - 1) * msg.row_step + row_bytes) {
        diag->reject(kCloudBadDataSize, topic, stamp_s,
                     "data has " + std::to_string(msg.data.size()) + " bytes for " +
                         std::to_string(width) + " x " + std::to_string(height) +
                         " points (point_step " + std::to_string(msg.point_step) + ", row_step " +
                         std::to_string(msg.row_step) + ")");
        return false;
    }

    const std::string time_name =
        cfg.time_field.empty() ? default_time_field(cfg.lidar_type) : cfg.time_field;
    FieldAccess fx, fy, fz, fi, fr, ft;
    if (!locate(msg, "x", topic, diag, &fx) || !locate(msg, "y", topic, diag, &fy) ||
        !locate(msg, "z", topic, diag, &fz) || !locate(msg, "intensity", topic, diag, &fi) ||
        !locate(msg, "ring", topic, diag, &fr) || !locate(msg, time_name, topic, diag, &ft)) {
        return false;
    }
    if (!fx.present || !fy.present || !fz.present) {
        diag->reject(kCloudMissingXyz, topic, stamp_s,
                     "cloud lacks x, y or z; its fields are: " + list_fields(msg));
        return false;
    }
    if (!is_float_type(fx.datatype) || !is_float_type(fy.datatype) || !is_float_type(fz.datatype)) {
        diag->reject(kCloudBadFieldType, topic, stamp_s,
                     "x, y, z must be float32 or float64; fields are: " + list_fields(msg));
        return false;
    }
    if (!ft.present) {
        if (!allow_missing_time) {
            diag->reject(kCloudMissingTimeField, topic, stamp_s,
                         "no per-point time field '" + time_name +
                             "' (fields: " + list_fields(msg) +
                             "); set preprocess.time_field, or estimator.deskew_yaw_fallback "
                             "to accept scans without deskew");
            return false;
        }
        diag->count(kCloudNoPointTime);
        out->has_point_time = false;
    }

    const bool absolute = cfg.time_absolute || cfg.lidar_type == LidarType::kHesai;
    const double scale_s = unit_scale_s(cfg.timestamp_unit);
    double min_offset_s = std::numeric_limits<double>::infinity();
    double max_offset_s = -std::numeric_limits<double>::infinity();
    std::uint64_t nonfinite = 0;
    out->points.reserve(static_cast<std::size_t>(width * height));
    for (std::uint64_t row = 0; row < height; ++row) {
        const std::uint8_t* row_ptr = msg.data.data() + row * msg.row_step;
        for (std::uint64_t col = 0; col < width; ++col) {
            const std::uint8_t* p = row_ptr + col * msg.point_step;
            const double x = read_value(p + fx.offset, fx.datatype);
            const double y = read_value(p + fy.offset, fy.datatype);
            const double z = read_value(p + fz.offset, fz.datatype);
            double offset_s = 0.0;
            if (ft.present) {
                const double t = read_value(p + ft.offset, ft.datatype) * scale_s;
                offset_s = absolute ? t - stamp_s : t;
            }
            if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) ||
                !std::isfinite(offset_s)) {
                ++nonfinite;
                continue;
            }
            core::LidarPoint pt;
            pt.x_m = static_cast<float>(x);
            pt.y_m = static_cast<float>(y);
            pt.z_m = static_cast<float>(z);
            if (fi.present)
                pt.intensity = static_cast<float>(read_value(p + fi.offset, fi.datatype));
            if (fr.present) {
                const double ring = read_value(p + fr.offset, fr.datatype);
                pt.ring = static_cast<std::uint16_t>(std::clamp(ring, 0.0, 65535.0));
            }
            pt.time_s = static_cast<float>(offset_s);
            min_offset_s = std::min(min_offset_s, offset_s);
            max_offset_s = std::max(max_offset_s, offset_s);
            out->points.push_back(pt);
        }
    }
    if (!keep_finite_points(nonfinite, topic, stamp_s, out, diag, [&] {
            return "all " + std::to_string(width * height) + " points are NaN or infinite";
        })) {
        return false;
    }
    const std::string hint = ", check preprocess.timestamp_unit (" +
                             std::to_string(static_cast<int>(cfg.timestamp_unit)) +
                             ") and time_absolute for field '" + time_name + "'";
    return finish_times(min_offset_s, max_offset_s, max_scan_duration_s(cfg), topic, stamp_s, hint,
                        out, diag);
}

bool decode_livox(const LivoxCustomMsg& msg, const std::string& topic, core::Scan* out,
                  Diagnostics* diag) {
    const double stamp_s = msg.header.stamp_s();
    out->points.clear();
    out->start_stamp_s = stamp_s;
    out->duration_s = 0.0;
    out->has_point_time = true;
    if (msg.point_num != msg.points.size()) {
        // The points array carries its own length on the wire; point_num is advisory.
        diag->count(kLivoxPointNumMismatch);
    }
    out->points.reserve(msg.points.size());
    std::uint64_t nonfinite = 0;
    double max_offset_s = 0.0;
    double min_offset_s = 0.0;
    bool first = true;
    for (const auto& lp : msg.points) {
        if (!std::isfinite(lp.x_m) || !std::isfinite(lp.y_m) || !std::isfinite(lp.z_m)) {
            ++nonfinite;
            continue;
        }
        core::LidarPoint pt;
        pt.x_m = lp.x_m;
        pt.y_m = lp.y_m;
        pt.z_m = lp.z_m;
        pt.intensity = static_cast<float>(lp.reflectivity);
        pt.ring = lp.line;
        const double offset_s = static_cast<double>(lp.offset_time_ns) * 1e-9;
        pt.time_s = static_cast<float>(offset_s);
        if (first) {
            min_offset_s = max_offset_s = offset_s;
            first = false;
        }
        min_offset_s = std::min(min_offset_s, offset_s);
        max_offset_s = std::max(max_offset_s, offset_s);
        out->points.push_back(pt);
    }
    if (!keep_finite_points(nonfinite, topic, stamp_s, out, diag, [&] {
            return "Livox message has no finite points (" + std::to_string(msg.points.size()) +
                   " points)";
        })) {
        return false;
    }
    // offset_time is unsigned, so min_offset_s >= 0 and the start never moves here.
    return finish_times(min_offset_s, max_offset_s, 1.0, topic, stamp_s,
                        ", offset_time must be ns from the header stamp", out, diag);
}

bool decode_imu(const ImuMsg& msg, const std::string& topic, core::ImuSample* out,
                Diagnostics* diag) {
    const double stamp_s = msg.header.stamp_s();
    if (!msg.angular_velocity_radps.allFinite() || !msg.linear_acceleration_mps2.allFinite()) {
        diag->reject(kImuNonfinite, topic, stamp_s,
                     "angular velocity or linear acceleration is NaN or infinite");
        return false;
    }
    out->stamp_s = stamp_s;
    out->gyr_radps = msg.angular_velocity_radps;
    out->acc_mps2 = msg.linear_acceleration_mps2;
    // sensor_msgs/Imu: orientation_covariance[0] == -1 means "no orientation". Anything else
    // counts only with a finite unit quaternion (drivers without an estimate often send zeros);
    // an unusable one is not an error, the AHRS then runs its complementary filter.
    const Eigen::Quaterniond& q = msg.orientation;
    const bool provided = msg.orientation_covariance[0] != -1.0;
    const bool unit =
        q.coeffs().allFinite() && std::abs(q.norm() - 1.0) <= kUnitQuaternionTolerance;
    out->has_orientation = provided && unit;
    out->q_world_imu = out->has_orientation ? q.normalized() : Eigen::Quaterniond::Identity();
    return true;
}

}  // namespace plumb::io
