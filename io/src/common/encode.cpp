#include "plumb/io/encode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>

namespace plumb::io {
namespace {

PointField make_field(const char* name, std::uint32_t offset, PointFieldType type) {
    PointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = static_cast<std::uint8_t>(type);
    f.count = 1;
    return f;
}

// Every layout starts with float32 x, y, z at bytes 0, 4, 8 and has a float32 intensity at
// `intensity_at`; `rest` are the layout's other fields.
PointCloud2Msg make_cloud(const core::Scan& scan, const Header& header, std::uint32_t intensity_at,
                          std::initializer_list<PointField> rest, std::uint32_t point_step) {
    PointCloud2Msg msg;
    msg.header = header;
    msg.height = 1;
    msg.width = static_cast<std::uint32_t>(scan.points.size());
    msg.fields = {make_field("x", 0, PointFieldType::kFloat32),
                  make_field("y", 4, PointFieldType::kFloat32),
                  make_field("z", 8, PointFieldType::kFloat32),
                  make_field("intensity", intensity_at, PointFieldType::kFloat32)};
    msg.fields.insert(msg.fields.end(), rest.begin(), rest.end());
    msg.is_bigendian = false;
    msg.point_step = point_step;
    msg.row_step = point_step * msg.width;
    // Padding bytes are zero so the same scan always gives the same bytes.
    msg.data.assign(static_cast<std::size_t>(msg.row_step), 0);
    msg.is_dense = std::all_of(scan.points.begin(), scan.points.end(), [](const auto& p) {
        return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m);
    });
    return msg;
}

template <class T>
void store(std::uint8_t* p, T v) {
    std::memcpy(p, &v, sizeof(T));
}

// The fields every layout has (make_cloud's first four).
void store_xyzi(std::uint8_t* p, const core::LidarPoint& pt, std::uint32_t intensity_at) {
    store(p + 0, pt.x_m);
    store(p + 4, pt.y_m);
    store(p + 8, pt.z_m);
    store(p + intensity_at, pt.intensity);
}

std::uint32_t seconds_to_ns_u32(double t_s) {
    const double ns = std::round(t_s * 1e9);
    return static_cast<std::uint32_t>(std::clamp(ns, 0.0, 4294967295.0));
}

}  // namespace

PointCloud2Msg encode_velodyne(const core::Scan& scan, const Header& header) {
    PointCloud2Msg msg = make_cloud(scan, header, 12,
                                    {make_field("ring", 16, PointFieldType::kUint16),
                                     make_field("time", 18, PointFieldType::kFloat32)},
                                    22);
    std::uint8_t* p = msg.data.data();
    for (const auto& pt : scan.points) {
        store_xyzi(p, pt, 12);
        store(p + 16, pt.ring);
        store(p + 18, pt.time_s);
        p += msg.point_step;
    }
    return msg;
}

PointCloud2Msg encode_ouster(const core::Scan& scan, const Header& header) {
    PointCloud2Msg msg = make_cloud(scan, header, 16,
                                    {make_field("t", 20, PointFieldType::kUint32),
                                     make_field("reflectivity", 24, PointFieldType::kUint16),
                                     make_field("ring", 26, PointFieldType::kUint16),
                                     make_field("ambient", 28, PointFieldType::kUint16),
                                     make_field("range", 32, PointFieldType::kUint32)},
                                    48);
    std::uint8_t* p = msg.data.data();
    for (const auto& pt : scan.points) {
        store_xyzi(p, pt, 16);
        store(p + 20, seconds_to_ns_u32(pt.time_s));
        const double reflectivity = std::isfinite(pt.intensity) ? pt.intensity : 0.0;
        store(p + 24, static_cast<std::uint16_t>(std::clamp(reflectivity, 0.0, 65535.0)));
        store(p + 26, pt.ring);
        store(p + 28, std::uint16_t{0});
        const double range_mm =
            std::sqrt(static_cast<double>(pt.x_m) * pt.x_m + static_cast<double>(pt.y_m) * pt.y_m +
                      static_cast<double>(pt.z_m) * pt.z_m) *
            1000.0;
        const double range_clamped = std::isfinite(range_mm) ? range_mm : 0.0;
        store(p + 32,
              static_cast<std::uint32_t>(std::clamp(std::round(range_clamped), 0.0, 4294967295.0)));
        p += msg.point_step;
    }
    return msg;
}

PointCloud2Msg encode_hesai(const core::Scan& scan, const Header& header) {
    PointCloud2Msg msg = make_cloud(scan, header, 16,
                                    {make_field("timestamp", 24, PointFieldType::kFloat64),
                                     make_field("ring", 32, PointFieldType::kUint16)},
                                    48);
    const double start_s = header.stamp_s();
    std::uint8_t* p = msg.data.data();
    for (const auto& pt : scan.points) {
        store_xyzi(p, pt, 16);
        store(p + 24, start_s + static_cast<double>(pt.time_s));
        store(p + 32, pt.ring);
        p += msg.point_step;
    }
    return msg;
}

PointCloud2Msg encode_luminar(const core::Scan& scan, const Header& header) {
    PointCloud2Msg msg = make_cloud(scan, header, 16,
                                    {make_field("time_sec", 20, PointFieldType::kUint32),
                                     make_field("time_nsec", 24, PointFieldType::kUint32),
                                     make_field("laser_id", 28, PointFieldType::kUint16)},
                                    32);
    // Absolute point times in integer ns, split; the header is stamped at the latest point.
    std::int64_t last_ns = header.stamp_ns;
    std::uint8_t* p = msg.data.data();
    for (const auto& pt : scan.points) {
        const std::int64_t t_ns =
            header.stamp_ns + static_cast<std::int64_t>(std::llround(pt.time_s * 1e9));
        last_ns = std::max(last_ns, t_ns);
        store_xyzi(p, pt, 16);
        store(p + 20, static_cast<std::uint32_t>(t_ns / 1000000000LL));
        store(p + 24, static_cast<std::uint32_t>(t_ns % 1000000000LL));
        store(p + 28, pt.ring);
        p += msg.point_step;
    }
    msg.header.stamp_ns = last_ns;
    return msg;
}

LivoxCustomMsg encode_livox(const core::Scan& scan, const Header& header) {
    LivoxCustomMsg msg;
    msg.header = header;
    msg.timebase_ns = static_cast<std::uint64_t>(std::max<std::int64_t>(0, header.stamp_ns));
    msg.point_num = static_cast<std::uint32_t>(scan.points.size());
    msg.lidar_id = 0;
    msg.points.resize(scan.points.size());
    for (std::size_t i = 0; i < scan.points.size(); ++i) {
        const auto& pt = scan.points[i];
        LivoxPoint& lp = msg.points[i];
        lp.offset_time_ns = seconds_to_ns_u32(pt.time_s);
        lp.x_m = pt.x_m;
        lp.y_m = pt.y_m;
        lp.z_m = pt.z_m;
        const double refl = std::isfinite(pt.intensity) ? std::round(pt.intensity) : 0.0;
        lp.reflectivity = static_cast<std::uint8_t>(std::clamp(refl, 0.0, 255.0));
        lp.tag = 0x10;
        lp.line = static_cast<std::uint8_t>(std::min<std::uint16_t>(pt.ring, 255));
    }
    return msg;
}

ImuMsg encode_imu(const core::ImuSample& s, const Header& header) {
    ImuMsg msg;
    msg.header = header;
    msg.orientation = Eigen::Quaterniond::Identity();
    msg.orientation_covariance.fill(0.0);
    msg.orientation_covariance[0] = -1.0;
    msg.angular_velocity_radps = s.gyr_radps;
    msg.linear_acceleration_mps2 = s.acc_mps2;
    return msg;
}

}  // namespace plumb::io
