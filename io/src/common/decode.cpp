#include "plumb/io/decode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <limits>
#include <string>
#include <type_traits>

namespace plumb::io {
namespace {

// A LidarPoint holds float32: a finite double beyond float's range is as unusable as a NaN
// (and converting it is undefined behaviour; found by tests/fuzz/pointcloud2_fuzz).
bool fits_float(double v) {
    return std::isfinite(v) && std::abs(v) <= std::numeric_limits<float>::max();
}
// Intensity as float: NaN stays NaN (preprocessing counts it), the rest saturates.
float saturate_float(double v) {
    if (std::isnan(v)) return std::numeric_limits<float>::quiet_NaN();
    constexpr double kMax = std::numeric_limits<float>::max();
    return static_cast<float>(std::clamp(v, -kMax, kMax));
}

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

// The scan's start and the points' times for the non-auto stamp conventions: every time is
// moved so that the earliest point is at 0, and the start is `start_s`.
bool finish_times_shifted(double min_rel_s, double max_rel_s, double limit_s, double start_s,
                          const std::string& topic, double stamp_s, const std::string& unit_hint,
                          core::Scan* out, Diagnostics* diag) {
    if (max_rel_s - min_rel_s > limit_s) {
        diag->reject(kCloudTimeOutOfRange, topic, stamp_s,
                     "per-point times span " + std::to_string(max_rel_s - min_rel_s) +
                         " s, more than " + std::to_string(limit_s) + " s for one sweep" +
                         unit_hint);
        return false;
    }
    const float shift = static_cast<float>(min_rel_s);
    for (auto& p : out->points) p.time_s = std::max(0.0F, p.time_s - shift);
    out->start_stamp_s = start_s;
    out->duration_s = std::max(0.0, max_rel_s - min_rel_s);
    return true;
}

const PointField* find_field(const PointCloud2Msg& msg, const std::string& name) {
    const auto it = std::find_if(msg.fields.begin(), msg.fields.end(),
                                 [&](const PointField& f) { return f.name == name; });
    return it == msg.fields.end() ? nullptr : &*it;
}

bool is_integer_32(std::uint8_t datatype) {
    return datatype == static_cast<std::uint8_t>(PointFieldType::kInt32) ||
           datatype == static_cast<std::uint8_t>(PointFieldType::kUint32);
}

bool is_integer_type(std::uint8_t datatype) {
    return datatype >= static_cast<std::uint8_t>(PointFieldType::kInt8) &&
           datatype <= static_cast<std::uint8_t>(PointFieldType::kUint32);
}

bool ends_with(const std::string& s, const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

// The value of `f` in the first point, when the message holds one (detection runs before the
// size checks); NaN otherwise.
double first_point_value(const PointCloud2Msg& msg, const PointField& f) {
    const std::uint32_t size = field_type_size(f.datatype);
    if (size == 0 || static_cast<std::uint64_t>(f.offset) + size > msg.point_step ||
        msg.data.size() < static_cast<std::size_t>(f.offset) + size) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    return read_value(msg.data.data() + f.offset, f.datatype);
}

// Absolute float seconds are epoch-like; no sweep's offset comes near this.
constexpr double kAbsoluteTimeThresholdS = 1e6;

// The unit of an absolute float time by its magnitude: epoch time (after 1973) is above 1e8 s,
// 1e11 ms, 1e14 us, 1e17 ns, and each is below the next unit's floor for centuries.
TimeUnit absolute_unit(double value) {
    const double v = std::abs(value);
    if (v > 1e17) return TimeUnit::kNanosecond;
    if (v > 1e14) return TimeUnit::kMicrosecond;
    if (v > 1e11) return TimeUnit::kMillisecond;
    return TimeUnit::kSecond;
}

const char* unit_name(TimeUnit unit) {
    switch (unit) {
        case TimeUnit::kSecond:
            return "s";
        case TimeUnit::kMillisecond:
            return "ms";
        case TimeUnit::kMicrosecond:
            return "us";
        case TimeUnit::kNanosecond:
            return "ns";
    }
    return "s";
}

const char* scan_stamp_name(ScanStamp s) {
    switch (s) {
        case ScanStamp::kAuto:
            return "auto";
        case ScanStamp::kFirstPoint:
            return "first_point";
        case ScanStamp::kLastPoint:
            return "last_point";
        case ScanStamp::kAbsolute:
            return "absolute";
    }
    return "auto";
}

// ---- The point loop for the common layouts, with every field's type fixed at compile time ----
// It evaluates the generic loop's expressions (each value read as double, then the same
// arithmetic and the same checks), so its points, counts and offsets have the same bits; only
// the per-field type dispatch is gone. Layouts it does not cover take the generic loop.

struct Absent {};  // a field the cloud does not have

template <class T>
T load(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

// saturate_float(double(v)) for a float32 v: NaN becomes the quiet NaN, +-inf the largest float.
float saturate_float(float v) {
    if (std::isfinite(v)) return v;
    if (std::isnan(v)) return std::numeric_limits<float>::quiet_NaN();
    return v > 0.0F ? std::numeric_limits<float>::max() : -std::numeric_limits<float>::max();
}

// The cloud-wide facts the point loop needs.
struct PointLoop {
    std::uint32_t x = 0, y = 0, z = 0, intensity = 0, ring = 0, time = 0;  // field offsets
    double scale_s = 1.0;
    double ref_s = 0.0;  // subtracted from absolute times
};

// Appends the finite points of `msg` to out->points (reserved for every point by the caller);
// returns the non-finite count and widens [*min_offset_s, *max_offset_s] as the generic loop
// does. Offsets and strides live in locals: through the message the compiler would reload them
// for every point.
template <class TimeT, bool kAbsolute, class IntensityT, class RingT>
std::uint64_t decode_points(const PointCloud2Msg& msg, const PointLoop& f, core::Scan* out,
                            double* min_offset_s, double* max_offset_s) {
    const std::uint32_t ox = f.x;
    const std::uint32_t oy = f.y;
    const std::uint32_t oz = f.z;
    const std::uint32_t oi = f.intensity;
    const std::uint32_t oring = f.ring;
    const std::uint32_t ot = f.time;
    const double scale_s = f.scale_s;
    const double ref_s = f.ref_s;
    const std::size_t point_step = msg.point_step;
    const std::size_t row_step = msg.row_step;
    const std::uint64_t width = msg.width;
    const std::uint64_t height = msg.height;
    const std::uint8_t* const data = msg.data.data();
    std::vector<core::LidarPoint>& points = out->points;
    std::uint64_t nonfinite = 0;
    double lo = *min_offset_s;
    double hi = *max_offset_s;
    for (std::uint64_t row = 0; row < height; ++row) {
        const std::uint8_t* p = data + row * row_step;
        for (std::uint64_t col = 0; col < width; ++col, p += point_step) {
            // float32 to double and back is exact, so x, y, z stay float.
            const float x = load<float>(p + ox);
            const float y = load<float>(p + oy);
            const float z = load<float>(p + oz);
            double offset_s = 0.0;
            if constexpr (!std::is_same_v<TimeT, Absent>) {
                offset_s = static_cast<double>(load<TimeT>(p + ot)) * scale_s;
                if constexpr (kAbsolute) offset_s -= ref_s;
            }
            // v - v is +0 for a finite v and NaN for an infinite or NaN one: one compare for
            // the three fits_float(x), fits_float(y), fits_float(z).
            if (!((x - x) + (y - y) + (z - z) == 0.0F) || !fits_float(offset_s)) {
                ++nonfinite;
                continue;
            }
            core::LidarPoint& pt = points.emplace_back();  // reserved: never reallocates
            pt.x_m = x;
            pt.y_m = y;
            pt.z_m = z;
            if constexpr (std::is_same_v<IntensityT, float>) {
                pt.intensity = saturate_float(load<float>(p + oi));
            } else if constexpr (!std::is_same_v<IntensityT, Absent>) {
                // uint8 and uint16 are exact floats.
                pt.intensity = static_cast<float>(load<IntensityT>(p + oi));
            }
            if constexpr (!std::is_same_v<RingT, Absent>) {
                // uint8 or uint16: the generic rule (NaN is 0, clamp to [0, 65535]) keeps it.
                pt.ring = load<RingT>(p + oring);
            }
            pt.time_s = static_cast<float>(offset_s);
            lo = std::min(lo, offset_s);
            hi = std::max(hi, offset_s);
        }
    }
    *min_offset_s = lo;
    *max_offset_s = hi;
    return nonfinite;
}

using DecodePoints = std::uint64_t (*)(const PointCloud2Msg&, const PointLoop&, core::Scan*,
                                       double*, double*);

template <class TimeT, bool kAbsolute, class IntensityT>
DecodePoints pick_ring(const FieldAccess& ring) {
    if (!ring.present) return &decode_points<TimeT, kAbsolute, IntensityT, Absent>;
    switch (static_cast<PointFieldType>(ring.datatype)) {
        case PointFieldType::kUint16:
            return &decode_points<TimeT, kAbsolute, IntensityT, std::uint16_t>;
        case PointFieldType::kUint8:
            return &decode_points<TimeT, kAbsolute, IntensityT, std::uint8_t>;
        default:
            return nullptr;
    }
}

template <class TimeT, bool kAbsolute>
DecodePoints pick_intensity(const FieldAccess& intensity, const FieldAccess& ring) {
    if (!intensity.present) return pick_ring<TimeT, kAbsolute, Absent>(ring);
    switch (static_cast<PointFieldType>(intensity.datatype)) {
        case PointFieldType::kFloat32:
            return pick_ring<TimeT, kAbsolute, float>(ring);
        case PointFieldType::kUint16:
            return pick_ring<TimeT, kAbsolute, std::uint16_t>(ring);
        case PointFieldType::kUint8:
            return pick_ring<TimeT, kAbsolute, std::uint8_t>(ring);
        default:
            return nullptr;
    }
}

// The specialised loop for this layout, or nullptr for the generic one: x, y, z float32; time
// absent, an offset (float32, float64, uint32) or absolute (float32, float64); intensity
// float32, uint16, uint8 or absent; ring uint16, uint8 or absent.
DecodePoints pick_point_loop(const FieldAccess& fx, const FieldAccess& fy, const FieldAccess& fz,
                             PointTimeEncoding encoding, const FieldAccess& ft,
                             const FieldAccess& fi, const FieldAccess& fr) {
    constexpr auto kF32 = static_cast<std::uint8_t>(PointFieldType::kFloat32);
    if (fx.datatype != kF32 || fy.datatype != kF32 || fz.datatype != kF32) return nullptr;
    const auto time_type = static_cast<PointFieldType>(ft.datatype);
    switch (encoding) {
        case PointTimeEncoding::kNone:
            return pick_intensity<Absent, false>(fi, fr);
        case PointTimeEncoding::kOffset:
            if (time_type == PointFieldType::kFloat32) return pick_intensity<float, false>(fi, fr);
            if (time_type == PointFieldType::kFloat64) return pick_intensity<double, false>(fi, fr);
            if (time_type == PointFieldType::kUint32) {
                return pick_intensity<std::uint32_t, false>(fi, fr);
            }
            return nullptr;
        case PointTimeEncoding::kAbsolute:
            if (time_type == PointFieldType::kFloat32) return pick_intensity<float, true>(fi, fr);
            if (time_type == PointFieldType::kFloat64) return pick_intensity<double, true>(fi, fr);
            return nullptr;
        case PointTimeEncoding::kSplit:
            return nullptr;
    }
    return nullptr;
}

}  // namespace

PointTimeLayout detect_point_time(const PointCloud2Msg& msg, const PreprocessConfig& cfg) {
    PointTimeLayout l;
    l.scan_stamp = cfg.scan_stamp_convention();
    const std::string name =
        cfg.time_field.empty() ? default_time_field(cfg.lidar_type) : cfg.time_field;
    if (const PointField* f = find_field(msg, name)) {
        l.field = name;
        l.datatype = f->datatype;
        l.unit = cfg.timestamp_unit;
        std::string nsec = cfg.time_field_nsec;
        if (nsec.empty() && ends_with(name, "_sec")) {
            const std::string candidate = name.substr(0, name.size() - 4) + "_nsec";
            if (find_field(msg, candidate) != nullptr) nsec = candidate;
        }
        if (!nsec.empty()) {
            l.nsec_field = nsec;
            l.encoding = find_field(msg, nsec) != nullptr ? PointTimeEncoding::kSplit
                                                          : PointTimeEncoding::kNone;
            return l;
        }
        l.encoding = cfg.time_absolute || cfg.lidar_type == LidarType::kHesai
                         ? PointTimeEncoding::kAbsolute
                         : PointTimeEncoding::kOffset;
        return l;
    }
    if (cfg.time_field.empty()) {
        // The type's default field is absent: the names drivers use, unit from the type.
        for (const char* candidate : {"time", "t", "offset_time", "timestamp"}) {
            const PointField* f = find_field(msg, candidate);
            if (f == nullptr) continue;
            if (is_float_type(f->datatype)) {
                const double v0 = first_point_value(msg, *f);
                const bool absolute = std::abs(v0) > kAbsoluteTimeThresholdS;
                l.unit = absolute ? absolute_unit(v0) : TimeUnit::kSecond;
                l.encoding = absolute ? PointTimeEncoding::kAbsolute : PointTimeEncoding::kOffset;
            } else if (is_integer_32(f->datatype)) {
                l.unit = TimeUnit::kNanosecond;
                l.encoding = PointTimeEncoding::kOffset;
            } else {
                continue;  // 8/16-bit integers cannot hold a sweep's time in any unit we know
            }
            l.field = candidate;
            l.datatype = f->datatype;
            l.detected = true;
            return l;
        }
        const PointField* sec = find_field(msg, "time_sec");
        const PointField* nsec = find_field(msg, "time_nsec");
        if (sec != nullptr && nsec != nullptr && is_integer_type(sec->datatype) &&
            is_integer_type(nsec->datatype)) {
            l.encoding = PointTimeEncoding::kSplit;
            l.field = "time_sec";
            l.nsec_field = "time_nsec";
            l.datatype = sec->datatype;
            l.detected = true;
            return l;
        }
    }
    l.field = name;  // for the message: the field that was looked for
    return l;
}

std::string describe_point_time(const PointTimeLayout& l, const PreprocessConfig& cfg) {
    const std::string looked_for =
        cfg.time_field.empty() ? default_time_field(cfg.lidar_type) : cfg.time_field;
    std::string text = "per-point time: ";
    switch (l.encoding) {
        case PointTimeEncoding::kNone:
            text += "none (no field '" + l.field + "'" +
                    (l.nsec_field.empty() ? std::string() : " + '" + l.nsec_field + "'") + ")";
            break;
        case PointTimeEncoding::kOffset:
        case PointTimeEncoding::kAbsolute:
            text += l.field + " (" + field_type_name(l.datatype) + ", " + unit_name(l.unit) +
                    (l.encoding == PointTimeEncoding::kOffset ? ", offset from the header stamp)"
                                                              : ", absolute)");
            break;
        case PointTimeEncoding::kSplit:
            text += l.field + " (" + field_type_name(l.datatype) + ", s) + " + l.nsec_field +
                    " (ns), absolute";
            break;
    }
    if (l.detected) text += ", detected (the cloud has no field '" + looked_for + "')";
    text += "; scan stamp: ";
    text += scan_stamp_name(l.scan_stamp);
    return text;
}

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
                        bool allow_missing_time, PointTimeLayout* layout) {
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

    PointTimeLayout local_layout;
    PointTimeLayout& lay = layout != nullptr ? *layout : local_layout;
    lay = detect_point_time(msg, cfg);
    const bool has_time = lay.encoding != PointTimeEncoding::kNone;
    FieldAccess fx, fy, fz, fi, fr, ft, fn;
    if (!locate(msg, "x", topic, diag, &fx) || !locate(msg, "y", topic, diag, &fy) ||
        !locate(msg, "z", topic, diag, &fz) || !locate(msg, "intensity", topic, diag, &fi) ||
        !locate(msg, "ring", topic, diag, &fr) ||
        (has_time && !locate(msg, lay.field, topic, diag, &ft)) ||
        (lay.encoding == PointTimeEncoding::kSplit &&
         !locate(msg, lay.nsec_field, topic, diag, &fn))) {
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
    const ScanStamp convention = lay.scan_stamp;
    if (!has_time) {
        if (!allow_missing_time) {
            const std::string wanted = lay.nsec_field.empty()
                                           ? "'" + lay.field + "'"
                                           : "'" + lay.field + "' + '" + lay.nsec_field + "'";
            diag->reject(kCloudMissingTimeField, topic, stamp_s,
                         "no per-point time field " + wanted + " (fields: " + list_fields(msg) +
                             "); set preprocess.time_field, or estimator.deskew_yaw_fallback "
                             "to accept scans without deskew");
            return false;
        }
        diag->count(kCloudNoPointTime);
        out->has_point_time = false;
    } else if (convention == ScanStamp::kAbsolute && lay.encoding == PointTimeEncoding::kOffset) {
        diag->reject(kCloudTimeLayoutMismatch, topic, stamp_s,
                     "preprocess.scan_stamp is absolute but the per-point time '" + lay.field +
                         "' is an offset; use auto, first_point or last_point, or set "
                         "preprocess.time_absolute if it is an absolute time");
        return false;
    }

    // Point times are taken relative to a reference: the header stamp, or for the absolute
    // convention the first point's own time (the header may be zero), so that float offsets
    // keep their precision. Split pairs are subtracted in integers first.
    const double scale_s = unit_scale_s(lay.unit);
    std::int64_t ref_ns = msg.header.stamp_ns;
    double ref_s = stamp_s;
    if (has_time && convention == ScanStamp::kAbsolute) {
        const std::uint8_t* p0 = msg.data.data();
        if (lay.encoding == PointTimeEncoding::kSplit) {
            const double sec = read_value(p0 + ft.offset, ft.datatype);
            const double nsec = read_value(p0 + fn.offset, fn.datatype);
            if (std::isfinite(sec) && std::isfinite(nsec)) {
                ref_ns =
                    static_cast<std::int64_t>(sec) * 1000000000LL + static_cast<std::int64_t>(nsec);
            }
            ref_s = static_cast<double>(ref_ns) * 1e-9;
        } else {
            const double t0 = read_value(p0 + ft.offset, ft.datatype) * scale_s;
            if (std::isfinite(t0)) ref_s = t0;
        }
    }
    // The reference split like the fields, in integers (floor division): sec * 1e9 + nsec is
    // exactly ref_ns, so a point's split time minus it loses nothing to epoch magnitudes.
    std::int64_t ref_sec_i = ref_ns / 1000000000LL;
    if (ref_ns % 1000000000LL < 0) --ref_sec_i;
    const double ref_sec = static_cast<double>(ref_sec_i);
    const double ref_nsec = static_cast<double>(ref_ns - ref_sec_i * 1000000000LL);
    double min_offset_s = std::numeric_limits<double>::infinity();
    double max_offset_s = -std::numeric_limits<double>::infinity();
    std::uint64_t nonfinite = 0;
    out->points.reserve(static_cast<std::size_t>(width * height));
    const DecodePoints fast = pick_point_loop(fx, fy, fz, lay.encoding, ft, fi, fr);
    if (fast != nullptr) {
        PointLoop f;
        f.x = fx.offset;
        f.y = fy.offset;
        f.z = fz.offset;
        f.intensity = fi.offset;
        f.ring = fr.offset;
        f.time = ft.offset;
        f.scale_s = scale_s;
        f.ref_s = ref_s;
        nonfinite = fast(msg, f, out, &min_offset_s, &max_offset_s);
    }
    for (std::uint64_t row = 0; fast == nullptr && row < height; ++row) {
        const std::uint8_t* row_ptr = msg.data.data() + row * msg.row_step;
        for (std::uint64_t col = 0; col < width; ++col) {
            const std::uint8_t* p = row_ptr + col * msg.point_step;
            const double x = read_value(p + fx.offset, fx.datatype);
            const double y = read_value(p + fy.offset, fy.datatype);
            const double z = read_value(p + fz.offset, fz.datatype);
            double offset_s = 0.0;
            switch (lay.encoding) {
                case PointTimeEncoding::kNone:
                    break;
                case PointTimeEncoding::kOffset:
                    offset_s = read_value(p + ft.offset, ft.datatype) * scale_s;
                    break;
                case PointTimeEncoding::kAbsolute:
                    offset_s = read_value(p + ft.offset, ft.datatype) * scale_s - ref_s;
                    break;
                case PointTimeEncoding::kSplit:
                    offset_s = (read_value(p + ft.offset, ft.datatype) - ref_sec) +
                               (read_value(p + fn.offset, fn.datatype) - ref_nsec) * 1e-9;
                    break;
            }
            if (!fits_float(x) || !fits_float(y) || !fits_float(z) || !fits_float(offset_s)) {
                ++nonfinite;
                continue;
            }
            core::LidarPoint pt;
            pt.x_m = static_cast<float>(x);
            pt.y_m = static_cast<float>(y);
            pt.z_m = static_cast<float>(z);
            if (fi.present) pt.intensity = saturate_float(read_value(p + fi.offset, fi.datatype));
            if (fr.present) {
                const double ring = read_value(p + fr.offset, fr.datatype);
                // A NaN ring is ring 0 (clamp passes NaN through, and NaN has no uint16 value).
                pt.ring = static_cast<std::uint16_t>(
                    std::isnan(ring) ? 0.0 : std::clamp(ring, 0.0, 65535.0));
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
    const std::string hint = ", check " + describe_point_time(lay, cfg) +
                             " (preprocess.timestamp_unit, time_absolute, scan_stamp)";
    const double limit_s = max_scan_duration_s(cfg);
    const bool absolute_times =
        lay.encoding == PointTimeEncoding::kAbsolute || lay.encoding == PointTimeEncoding::kSplit;
    if (absolute_times && convention == ScanStamp::kAuto &&
        std::max(std::abs(min_offset_s), std::abs(max_offset_s)) > limit_s) {
        // Absolute point times far from the header: a zero or foreign-clock header stamp.
        diag->reject(kCloudTimeOutOfRange, topic, stamp_s,
                     "absolute per-point times are " + std::to_string(min_offset_s) +
                         " s from the header stamp, more than " + std::to_string(limit_s) +
                         " s for one sweep; set preprocess.scan_stamp: absolute to start the "
                         "scan at its earliest point and not use the header stamp");
        return false;
    }
    switch (has_time ? convention : ScanStamp::kAuto) {
        case ScanStamp::kAuto:
            break;
        case ScanStamp::kFirstPoint:
            return finish_times_shifted(min_offset_s, max_offset_s, limit_s, stamp_s, topic,
                                        stamp_s, hint, out, diag);
        case ScanStamp::kLastPoint:
            return finish_times_shifted(min_offset_s, max_offset_s, limit_s,
                                        stamp_s - (max_offset_s - min_offset_s), topic, stamp_s,
                                        hint, out, diag);
        case ScanStamp::kAbsolute:
            return finish_times_shifted(min_offset_s, max_offset_s, limit_s, ref_s + min_offset_s,
                                        topic, stamp_s, hint, out, diag);
    }
    return finish_times(min_offset_s, max_offset_s, limit_s, topic, stamp_s, hint, out, diag);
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
