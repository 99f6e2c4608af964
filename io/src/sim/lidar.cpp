#include "plumb/io/sim/lidar.hpp"

#include <cmath>

#include "plumb/io/sim/names.hpp"

namespace plumb::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Eigen::Matrix3d row_major(std::initializer_list<double> v) {
    Eigen::Matrix3d m;
    auto it = v.begin();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m(r, c) = *it++;
    }
    return m;
}

LidarRig make_vlp16() {
    LidarRig r;
    r.kind = LidarKind::kVlp16;
    r.name = "vlp16";
    r.lidar_topic = "/velodyne_points";
    r.imu_topic = "/imu/data";
    r.lidar_frame = "velodyne";
    r.config_file = "config/vlp16.yaml";
    // Rz(2 deg) Ry(-1.5 deg) Rx(1 deg), the rounded matrix config/rigs/vlp16.yaml carries.
    r.R_imu_lidar =
        row_major({0.999048360743, -0.035350753780, -0.025547937370, 0.034887537517, 0.999222671095,
                   -0.018355198084, 0.026176948308, 0.017446425933, 0.999505072323});
    r.t_imu_lidar_m = Eigen::Vector3d(0.25, -0.05, 0.18);
    r.min_range_m = 0.5;
    r.max_range_m = 100.0;
    r.range_sigma_m = 0.02;
    r.rings = 16;
    r.columns = 1800;
    return r;
}

LidarRig make_os1() {
    LidarRig r;
    r.kind = LidarKind::kOs1_64;
    r.name = "os1-64";
    r.lidar_topic = "/os_cloud_node/points";
    r.imu_topic = "/imu/data";
    r.lidar_frame = "os_sensor";
    r.config_file = "config/os1-64.yaml";
    r.R_imu_lidar = row_major({-1, 0, 0, 0, -1, 0, 0, 0, 1});
    r.t_imu_lidar_m = Eigen::Vector3d(0.02, 0.01, 0.25);
    r.min_range_m = 0.8;
    r.max_range_m = 120.0;
    r.range_sigma_m = 0.015;
    r.rings = 64;
    r.columns = 1024;
    return r;
}

LidarRig make_avia() {
    LidarRig r;
    r.kind = LidarKind::kAvia;
    r.name = "avia";
    r.lidar_topic = "/livox/lidar";
    r.imu_topic = "/livox/imu";
    r.lidar_frame = "livox_frame";
    r.config_file = "config/avia.yaml";
    r.R_imu_lidar =
        row_major({0.998477438639, -0.017452406437, -0.052327985223, 0.017428488521, 0.999847695156,
                   -0.000913388380, 0.052335956243, 0.0, 0.998629534755});
    r.t_imu_lidar_m = Eigen::Vector3d(0.04165, 0.02326, -0.0284);
    r.min_range_m = 1.0;
    r.max_range_m = 190.0;
    r.range_sigma_m = 0.02;
    r.rings = 6;
    r.columns = 4000;  // 6 x 4000 = 24,000 points per 0.1 s frame (240 kHz)
    return r;
}

}  // namespace

constexpr NameTable<LidarKind, 3> kLidarNames = {
    {LidarKind::kVlp16, "vlp16"}, {LidarKind::kOs1_64, "os1-64"}, {LidarKind::kAvia, "avia"}};

const char* to_string(LidarKind l) { return name_of(kLidarNames, l); }

io::Expected<LidarKind> parse_lidar(const std::string& name) {
    return parse_name(kLidarNames, name, "lidar");
}

const LidarRig& lidar_rig(LidarKind kind) {
    static const LidarRig kVlp = make_vlp16();
    static const LidarRig kOs1 = make_os1();
    static const LidarRig kAvia = make_avia();
    switch (kind) {
        case LidarKind::kVlp16:
            return kVlp;
        case LidarKind::kOs1_64:
            return kOs1;
        case LidarKind::kAvia:
            return kAvia;
    }
    return kVlp;
}

double ring_elevation_rad(const LidarRig& rig, int ring) {
    switch (rig.kind) {
        case LidarKind::kVlp16:
            return (-15.0 + 2.0 * ring) * kDeg;  // ring 0 lowest, as the Velodyne driver numbers
        case LidarKind::kOs1_64:
            // Ouster numbers channels from the top beam down.
            return (16.6 - 33.2 * ring / 63.0) * kDeg;
        case LidarKind::kAvia:
            return 0.0;
    }
    return 0.0;
}

void sweep_rays(const LidarRig& rig, std::int64_t index, std::vector<LidarRay>* rays) {
    rays->clear();
    const int n = rig.rings * rig.columns;
    rays->reserve(static_cast<std::size_t>(n));
    if (rig.kind != LidarKind::kAvia) {
        // Spinning clockwise seen from above (azimuth decreasing), starting behind the sensor.
        // All rings of a column fire together.
        double ce[64];
        double se[64];
        for (int r = 0; r < rig.rings; ++r) {
            const double el = ring_elevation_rad(rig, r);
            ce[r] = std::cos(el);
            se[r] = std::sin(el);
        }
        for (int c = 0; c < rig.columns; ++c) {
            const double az = kPi - 2.0 * kPi * c / rig.columns;
            const double ca = std::cos(az);
            const double sa = std::sin(az);
            const auto t = static_cast<float>(rig.scan_period_s * c / rig.columns);
            for (int r = 0; r < rig.rings; ++r) {
                LidarRay ray;
                ray.dir = Eigen::Vector3d(ce[r] * ca, ce[r] * sa, se[r]);
                ray.time_s = t;
                ray.ring = static_cast<std::uint16_t>(r);
                rays->push_back(ray);
            }
        }
        return;
    }
    // Livox-like rosette of a Risley prism pair: the direction is the mean of two unit phasors
    // turning at incommensurate rates, so the pattern fills the disc without repeating. Six
    // emitters share the prisms with small phase offsets. Scaled to the 70.4 x 77.2 deg FoV.
    const double f1_hz = 87.3;
    const double f2_hz = -61.9 * std::sqrt(2.0) / 1.4;
    const double half_h = 0.5 * 70.4 * kDeg;
    const double half_v = 0.5 * 77.2 * kDeg;
    const double rate_hz = rig.columns / rig.scan_period_s;  // per line
    for (int k = 0; k < rig.columns; ++k) {
        const double dt = k / rate_hz;
        // Sequence time at double precision from integers, so late frames are as exact.
        const double t = static_cast<double>(index) * rig.scan_period_s + dt;
        for (int line = 0; line < rig.rings; ++line) {
            const double off = 0.35 * line;
            const double a1 = 2.0 * kPi * std::fmod(f1_hz * t, 1.0) + off;
            const double a2 = 2.0 * kPi * std::fmod(f2_hz * t, 1.0) - 0.6 * off;
            const double u = 0.5 * (std::cos(a1) + std::cos(a2));
            const double v = 0.5 * (std::sin(a1) + std::sin(a2));
            const double az = half_h * u;
            const double el = half_v * v;
            LidarRay ray;
            ray.dir = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                      std::sin(el));
            ray.time_s = static_cast<float>(dt);
            ray.ring = static_cast<std::uint16_t>(line);
            rays->push_back(ray);
        }
    }
}

}  // namespace plumb::sim
