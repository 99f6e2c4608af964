// Simulated scenes: geometric primitives over a ground height field, with a ray caster that
// walks a uniform 2D grid (Amanatides-Woo traversal) and a point-to-surface distance used by the
// tests to check every simulated return. World frame: z up.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace plumb::sim {

enum class PrimitiveKind : std::uint8_t { kBox, kCylinder, kSphere, kTriangle };

// One solid. Boxes are yawed about z (footprint centre, half extents, yaw) between z0 and z1;
// cylinders are vertical (axis through centre, radius, z0..z1, capped); spheres use centre and
// radius; triangles use a, b, c. Reflectivity in [0, 1] feeds the intensity channel.
struct Primitive {
    PrimitiveKind kind = PrimitiveKind::kBox;
    Eigen::Vector3d a = Eigen::Vector3d::Zero();  // box/cylinder: (cx, cy, z0); sphere: centre
    Eigen::Vector3d b = Eigen::Vector3d::Zero();  // box: (hx, hy, z1); cylinder: (r, -, z1)
    Eigen::Vector3d c = Eigen::Vector3d::Zero();  // triangle third vertex
    double yaw_rad = 0.0;                         // box only
    double cos_yaw = 1.0;                         // cached for the ray caster
    double sin_yaw = 0.0;
    double radius_m = 0.0;  // sphere only
    float reflectivity = 0.5F;

    static Primitive box(double cx, double cy, double hx, double hy, double z0, double z1,
                         double yaw_rad, float reflectivity);
    static Primitive cylinder(double cx, double cy, double r, double z0, double z1,
                              float reflectivity);
    static Primitive sphere(const Eigen::Vector3d& centre, double r, float reflectivity);
    static Primitive triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c, float reflectivity);
};

struct RayHit {
    double range_m = 0.0;
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, facing the ray
    float reflectivity = 0.0F;
};

// A smooth ground height H(x, y) with its gradient: the vehicle and walkers ride on it, and the
// scene tiles it into the grid's cells as two planar triangles per cell.
struct GroundShape {
    struct Wave {
        double amplitude_m;
        double kx_radpm;
        double ky_radpm;
        double phase_rad;
    };
    std::vector<Wave> waves;  // H = sum a sin(kx x + ky y + phase); empty: flat at z = 0

    double height(double x_m, double y_m) const;
    Eigen::Vector2d gradient(double x_m, double y_m) const;
};

class Scene {
  public:
    // min/max: the xy extent covered by ground and grid. cell_m: grid cell edge (also the ground
    // tile). ground_reflectivity: of the height-field tiles.
    Scene(std::string name, const Eigen::Vector2d& min_xy_m, const Eigen::Vector2d& max_xy_m,
          double cell_m, GroundShape ground, float ground_reflectivity);

    void add(const Primitive& p);
    // Builds the cell lists; call once after the last add() and before cast().
    void finalize();

    // First surface along origin + t dir (dir unit) with t in (0, max_range_m]. Not
    // thread-safe: it stamps a per-primitive mailbox so a primitive spanning many cells is
    // intersected once per ray.
    bool cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range_m,
              RayHit* hit) const;

    // Unsigned distance from p to the nearest surface (ground tiles and primitives) within
    // search_m; search_m itself when nothing is that close.
    double distance_to_surface(const Eigen::Vector3d& p, double search_m) const;

    const std::string& name() const { return name_; }
    const GroundShape& ground() const { return ground_; }
    const std::vector<Primitive>& primitives() const { return primitives_; }
    Eigen::Vector2d min_xy() const { return min_xy_; }
    Eigen::Vector2d max_xy() const { return max_xy_; }
    double max_z() const { return max_z_; }
    // Height of the tiled ground (what rays hit) at (x, y); NaN outside the grid.
    double tile_height(double x_m, double y_m) const;

  private:
    bool inside_cell(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_; }
    double corner_height(int ix, int iy) const {
        return corner_z_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_ + 1) +
                         static_cast<std::size_t>(ix)];
    }
    void cell_triangles(int ix, int iy, Eigen::Vector3d tri[2][3]) const;

    std::string name_;
    Eigen::Vector2d min_xy_;
    Eigen::Vector2d max_xy_;
    double cell_m_;
    int nx_ = 0;
    int ny_ = 0;
    GroundShape ground_;
    float ground_reflectivity_;
    double max_z_ = 0.0;
    std::vector<double> corner_z_;  // (nx+1) x (ny+1) tile corner heights
    std::vector<Primitive> primitives_;
    std::vector<std::uint32_t> cell_start_;  // CSR over cells: primitive indices
    std::vector<std::uint32_t> cell_items_;
    mutable std::vector<std::uint32_t> mailbox_;  // last ray id that tested each primitive
    mutable std::uint32_t ray_id_ = 0;
};

// Intersections and distances of single primitives (exposed for the tests).
bool intersect(const Primitive& p, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
               double t_max, double* t_hit, Eigen::Vector3d* normal);
double distance_to(const Primitive& p, const Eigen::Vector3d& q);
// Footprint of a primitive in xy: centre and a conservative radius.
void footprint(const Primitive& p, Eigen::Vector2d* centre, double* radius_m);

}  // namespace plumb::sim
