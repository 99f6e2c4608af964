#include "plumb/io/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "plumb/io/sim/names.hpp"
#include "plumb/io/sim/rng.hpp"

namespace plumb::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Signed xy distance from q to the footprint of p (negative inside).
double footprint_distance(const Primitive& p, const Eigen::Vector2d& q) {
    switch (p.kind) {
        case PrimitiveKind::kBox: {
            const double c = std::cos(p.yaw_rad);
            const double s = std::sin(p.yaw_rad);
            const Eigen::Vector2d d = q - p.a.head<2>();
            const Eigen::Vector2d l(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
            const Eigen::Vector2d e(std::abs(l.x()) - p.b.x(), std::abs(l.y()) - p.b.y());
            return e.cwiseMax(0.0).norm() + std::min(e.maxCoeff(), 0.0);
        }
        case PrimitiveKind::kCylinder:
            return (q - p.a.head<2>()).norm() - p.b.x();
        case PrimitiveKind::kSphere:
            return (q - p.a.head<2>()).norm() - p.radius_m;
        case PrimitiveKind::kTriangle: {
            Eigen::Vector2d centre;
            double r = 0.0;
            footprint(p, &centre, &r);
            return (q - centre).norm() - r;
        }
    }
    return 0.0;
}

// Adds objects to a scene unless they come within a clearance of the route.
class Placer {
  public:
    Placer(Scene* scene, const std::vector<Eigen::Vector2d>& route) : scene_(scene), route_(route) {
        for (std::size_t i = 0; i < route_.size(); ++i) buckets_[key(route_[i])].push_back(i);
    }

    bool clear(const Primitive& p, double clearance_m) const {
        Eigen::Vector2d centre;
        double r = 0.0;
        footprint(p, &centre, &r);
        const double reach = r + clearance_m;
        const auto x0 = static_cast<std::int64_t>(std::floor((centre.x() - reach) / kBucket_m));
        const auto x1 = static_cast<std::int64_t>(std::floor((centre.x() + reach) / kBucket_m));
        const auto y0 = static_cast<std::int64_t>(std::floor((centre.y() - reach) / kBucket_m));
        const auto y1 = static_cast<std::int64_t>(std::floor((centre.y() + reach) / kBucket_m));
        for (std::int64_t iy = y0; iy <= y1; ++iy) {
            for (std::int64_t ix = x0; ix <= x1; ++ix) {
                const auto it = buckets_.find(pack(ix, iy));
                if (it == buckets_.end()) continue;
                for (const std::size_t i : it->second) {
                    if (footprint_distance(p, route_[i]) < clearance_m) return false;
                }
            }
        }
        return true;
    }

    bool place(const Primitive& p, double clearance_m) {
        if (!clear(p, clearance_m)) return false;
        scene_->add(p);
        return true;
    }
    void add(const Primitive& p) { scene_->add(p); }

  private:
    static constexpr double kBucket_m = 8.0;
    static std::int64_t pack(std::int64_t ix, std::int64_t iy) { return ix * 1000003 + iy; }
    static std::int64_t key(const Eigen::Vector2d& q) {
        return pack(static_cast<std::int64_t>(std::floor(q.x() / kBucket_m)),
                    static_cast<std::int64_t>(std::floor(q.y() / kBucket_m)));
    }
    Scene* scene_;
    const std::vector<Eigen::Vector2d>& route_;
    std::unordered_map<std::int64_t, std::vector<std::size_t>> buckets_;
};

struct Bounds {
    Eigen::Vector2d lo;
    Eigen::Vector2d hi;
};

Bounds route_bounds(const std::vector<Eigen::Vector2d>& pts, double margin_m) {
    Bounds b{pts.front(), pts.front()};
    for (const auto& p : pts) {
        b.lo = b.lo.cwiseMin(p);
        b.hi = b.hi.cwiseMax(p);
    }
    b.lo -= Eigen::Vector2d::Constant(margin_m);
    b.hi += Eigen::Vector2d::Constant(margin_m);
    return b;
}

double min_ground(const GroundShape& g, double cx, double cy, double r) {
    double z = g.height(cx, cy);
    for (int k = 0; k < 8; ++k) {
        const double a = kPi * k / 4.0;
        z = std::min(z, g.height(cx + r * std::cos(a), cy + r * std::sin(a)));
    }
    return z;
}

double max_ground(const GroundShape& g, double cx, double cy, double r) {
    double z = g.height(cx, cy);
    for (int k = 0; k < 8; ++k) {
        const double a = kPi * k / 4.0;
        z = std::max(z, g.height(cx + r * std::cos(a), cy + r * std::sin(a)));
    }
    return z;
}

// A building: the block, pilasters on every facade (so a facade constrains motion along it),
// a roof cornice, and sometimes an awning over the ground floor.
bool place_building(Placer* placer, Rng* rng, const GroundShape& g, double cx, double cy, double hx,
                    double hy, double yaw, double height_m, double clearance_m) {
    const double r = std::hypot(hx, hy);
    const double z0 = min_ground(g, cx, cy, r) - 1.5;
    const double zg = max_ground(g, cx, cy, r);
    const double z1 = zg + height_m;
    const float refl = static_cast<float>(rng->uniform(0.35, 0.7));
    // The widest parts (cornice and awnings) decide the clearance.
    const Primitive envelope = Primitive::box(cx, cy, hx + 1.3, hy + 1.3, z0, z1, yaw, refl);
    if (!placer->clear(envelope, clearance_m)) return false;
    placer->add(Primitive::box(cx, cy, hx, hy, z0, z1, yaw, refl));
    placer->add(Primitive::box(cx, cy, hx + 0.4, hy + 0.4, z1 - 0.7, z1, yaw, refl));
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    auto to_world = [&](double lx, double ly) {
        return Eigen::Vector2d(cx + c * lx - s * ly, cy + s * lx + c * ly);
    };
    const double spacing = rng->uniform(5.0, 9.0);
    for (int side = 0; side < 4; ++side) {
        const bool along_x = side < 2;
        const double sign = (side % 2 == 0) ? 1.0 : -1.0;
        const double half_len = along_x ? hx : hy;
        const double off = (along_x ? hy : hx) + 0.15;
        const int n = static_cast<int>(std::floor(2.0 * half_len / spacing));
        for (int k = 0; k <= n; ++k) {
            const double u = -half_len + 0.3 + k * (2.0 * half_len - 0.6) / std::max(1, n);
            const Eigen::Vector2d w = along_x ? to_world(u, sign * off) : to_world(sign * off, u);
            placer->add(Primitive::box(w.x(), w.y(), along_x ? 0.25 : 0.15, along_x ? 0.15 : 0.25,
                                       z0, z1 - 0.7, yaw, refl));
        }
        if (rng->uniform() < 0.4) {
            const double depth = 1.2;
            const Eigen::Vector2d w =
                along_x ? to_world(0.0, sign * (off + 0.45)) : to_world(sign * (off + 0.45), 0.0);
            const double zc = g.height(w.x(), w.y());
            placer->add(Primitive::box(w.x(), w.y(), along_x ? 0.6 * half_len : 0.5 * depth,
                                       along_x ? 0.5 * depth : 0.6 * half_len, zc + 3.0, zc + 3.3,
                                       yaw, 0.6F));
        }
    }
    return true;
}

void place_tree(Placer* placer, Rng* rng, const GroundShape& g, double x, double y,
                double clearance_m) {
    const double crown = rng->uniform(1.2, 2.5);
    const double trunk_h = rng->uniform(2.5, 4.0);
    const double zg = g.height(x, y);
    const Primitive crown_p =
        Primitive::sphere(Eigen::Vector3d(x, y, zg + trunk_h + 0.7 * crown), crown, 0.5F);
    if (!placer->clear(crown_p, clearance_m)) return;
    placer->add(
        Primitive::cylinder(x, y, rng->uniform(0.15, 0.35), zg - 1.0, zg + trunk_h + crown, 0.45F));
    placer->add(crown_p);
}

void place_pole(Placer* placer, Rng* rng, const GroundShape& g, double x, double y,
                double clearance_m) {
    const double zg = g.height(x, y);
    const double h = rng->uniform(4.0, 8.0);
    if (placer->place(Primitive::cylinder(x, y, 0.12, zg - 1.0, zg + h, 0.65F), clearance_m) &&
        rng->uniform() < 0.5) {
        // A sign or lamp head: a small box on top, off the pole's axis.
        placer->add(Primitive::box(x + 0.4, y, 0.4, 0.15, zg + h - 0.8, zg + h - 0.1, 0.0, 0.8F));
    }
}

io::Expected<World> finish(Scene scene, PlanarPath path) {
    scene.finalize();
    return World{std::move(scene), std::move(path)};
}

io::Expected<World> build_urban(MotionKind motion, std::uint64_t seed, double length_m) {
    constexpr double kPitch = 120.0;
    const bool vehicle = motion == MotionKind::kVehicle;
    std::vector<Eigen::Vector2d> wp;
    if (vehicle) {
        const int lattice[8][2] = {{0, 0}, {6, 0}, {6, 2}, {4, 2}, {4, 5}, {7, 5}, {7, 8}, {0, 8}};
        for (const auto& l : lattice) wp.emplace_back(l[0] * kPitch, l[1] * kPitch);
    } else {
        // The sidewalks around two blocks, crossing the street between them.
        wp = {{10.0, 10.0}, {230.0, 10.0}, {230.0, 110.0}, {10.0, 110.0}};
    }
    const MotionParams mp = motion_params(motion);
    // Start shortly before the first corner: the evaluation's alignment prefix (10 s or 30 m)
    // then holds a turn. A straight prefix leaves the fitted rotation about the street axis
    // undetermined, and over kilometres that roll shows as metres of height error.
    const double start_before_m = vehicle ? 1.2 * mp.turn_m_per_rad : 10.0;
    auto path = PlanarPath::create(wp, true, mp.turn_m_per_rad, length_m, start_before_m);
    if (!path) return io::Error{path.error()};
    const auto route = path->sample(length_m + 20.0, 0.5);
    const Bounds b = route_bounds(route, 130.0);

    GroundShape g;
    g.waves = {{11.0, 2.0 * kPi / 1500.0, 0.0, 0.3},
               {8.0, 0.0, 2.0 * kPi / 1100.0, 1.1},
               {1.0, 2.0 * kPi / 400.0, 2.0 * kPi / 400.0, 0.7}};
    Scene scene("urban", b.lo, b.hi, 4.0, g, 0.25F);
    Rng rng(seed, RngStream::kScene);
    Placer placer(&scene, route);
    const double clear_bld = vehicle ? 3.0 : 1.5;
    const double clear_obj = vehicle ? 2.0 : 0.8;

    const int i0 = static_cast<int>(std::floor(b.lo.x() / kPitch)) - 1;
    const int i1 = static_cast<int>(std::ceil(b.hi.x() / kPitch)) + 1;
    const int j0 = static_cast<int>(std::floor(b.lo.y() / kPitch)) - 1;
    const int j1 = static_cast<int>(std::ceil(b.hi.y() / kPitch)) + 1;
    constexpr double kLot = 12.0;  // street centre line to the building line
    for (int i = i0; i <= i1; ++i) {
        for (int j = j0; j <= j1; ++j) {
            const double bx0 = i * kPitch + kLot;
            const double by0 = j * kPitch + kLot;
            const double span = kPitch - 2.0 * kLot;
            const int nx = rng.uniform_int(2, 3);
            const int ny = rng.uniform_int(2, 3);
            for (int a = 0; a < nx; ++a) {
                for (int c = 0; c < ny; ++c) {
                    const double lx0 = bx0 + span * a / nx;
                    const double ly0 = by0 + span * c / ny;
                    const double lw = span / nx;
                    const double lh = span / ny;
                    const double gap = rng.uniform(1.0, 5.0);
                    const double setback = rng.uniform(0.0, 4.0);
                    const double hx = 0.5 * (lw - gap) - 0.5 * setback;
                    const double hy = 0.5 * (lh - gap) - 0.5 * setback;
                    const double yaw = rng.uniform() < 0.15 ? rng.uniform(-0.06, 0.06) : 0.0;
                    place_building(&placer, &rng, g, lx0 + 0.5 * lw, ly0 + 0.5 * lh, hx, hy, yaw,
                                   rng.uniform(8.0, 40.0), clear_bld);
                }
            }
        }
    }
    // Street furniture along every street of the grid: poles at the curb, trees on the
    // sidewalk, parked cars in the parking lanes.
    for (int i = i0; i <= i1; ++i) {
        for (int j = j0; j <= j1; ++j) {
            for (int dir = 0; dir < 2; ++dir) {
                for (const double side : {-1.0, 1.0}) {
                    auto at = [&](double along, double lateral) {
                        return dir == 0 ? Eigen::Vector2d(i * kPitch + along, j * kPitch + lateral)
                                        : Eigen::Vector2d(i * kPitch + lateral, j * kPitch + along);
                    };
                    for (double u = 15.0; u < kPitch - 15.0; u += rng.uniform(22.0, 38.0)) {
                        const Eigen::Vector2d p = at(u, side * 7.5);
                        place_pole(&placer, &rng, g, p.x(), p.y(), clear_obj);
                    }
                    for (double u = 18.0; u < kPitch - 18.0; u += rng.uniform(15.0, 30.0)) {
                        const Eigen::Vector2d p = at(u, side * 9.0);
                        place_tree(&placer, &rng, g, p.x(), p.y(), clear_obj);
                    }
                    for (double u = 16.0; u < kPitch - 16.0; u += rng.uniform(5.5, 14.0)) {
                        if (rng.uniform() < 0.4) continue;
                        const Eigen::Vector2d p = at(u, side * 5.3);
                        const double zg = g.height(p.x(), p.y());
                        const double yaw = dir == 0 ? 0.0 : 0.5 * kPi;
                        placer.place(Primitive::box(p.x(), p.y(), 2.2, 0.9, zg - 0.5, zg + 1.5,
                                                    yaw + rng.uniform(-0.05, 0.05), 0.8F),
                                     clear_obj);
                    }
                }
            }
        }
    }
    return finish(std::move(scene), std::move(*path));
}

io::Expected<World> build_hall(MotionKind motion, std::uint64_t seed, double length_m) {
    const bool vehicle = motion == MotionKind::kVehicle;
    // Walkers: a 60 x 40 m hall with a 10 m pillar grid. Vehicle: a 240 x 160 m car park.
    const double k = vehicle ? 4.0 : 1.0;
    const double hx = 30.0 * k;
    const double hy = 20.0 * k;
    const double height = vehicle ? 6.0 : 8.0;
    std::vector<Eigen::Vector2d> wp;
    if (vehicle) {
        wp = {{-96.0, -56.0}, {96.0, -56.0}, {96.0, 56.0}, {-96.0, 56.0}};
    } else {
        wp = {{-24.0, -14.0}, {24.0, -14.0}, {24.0, 14.0}, {5.0, 14.0},
              {5.0, -5.0},    {-5.0, -5.0},  {-5.0, 14.0}, {-24.0, 14.0}};
    }
    const MotionParams mp = motion_params(motion);
    auto path = PlanarPath::create(wp, true, mp.turn_m_per_rad, length_m);
    if (!path) return io::Error{path.error()};
    const auto route = path->sample(length_m + 10.0, 0.25);
    Scene scene("hall", Eigen::Vector2d(-hx - 2.0, -hy - 2.0), Eigen::Vector2d(hx + 2.0, hy + 2.0),
                2.0 * k, GroundShape{}, 0.3F);
    Rng rng(seed, RngStream::kScene);
    Placer placer(&scene, route);
    const double wall = 0.5;
    // Walls, ceiling slab.
    placer.add(Primitive::box(0.0, hy + 0.5 * wall, hx + wall, 0.5 * wall, -1.0, height + wall, 0.0,
                              0.6F));
    placer.add(Primitive::box(0.0, -hy - 0.5 * wall, hx + wall, 0.5 * wall, -1.0, height + wall,
                              0.0, 0.6F));
    placer.add(
        Primitive::box(hx + 0.5 * wall, 0.0, 0.5 * wall, hy, -1.0, height + wall, 0.0, 0.6F));
    placer.add(
        Primitive::box(-hx - 0.5 * wall, 0.0, 0.5 * wall, hy, -1.0, height + wall, 0.0, 0.6F));
    placer.add(Primitive::box(0.0, 0.0, hx + wall, hy + wall, height, height + wall, 0.0, 0.5F));
    // Pilasters along the walls and doors recessed into them give the walls texture.
    for (double x = -hx + 2.5 * k; x < hx; x += 5.0 * k) {
        for (const double sy : {-1.0, 1.0}) {
            placer.place(
                Primitive::box(x, sy * (hy - 0.15), 0.2 * k, 0.15, 0.0, height, 0.0, 0.55F), 0.5);
        }
    }
    for (double y = -hy + 2.5 * k; y < hy; y += 5.0 * k) {
        for (const double sx : {-1.0, 1.0}) {
            placer.place(
                Primitive::box(sx * (hx - 0.15), y, 0.15, 0.2 * k, 0.0, height, 0.0, 0.55F), 0.5);
        }
    }
    // Pillar grid and roof beams over the pillar rows.
    const double pitch = 10.0 * k;
    for (double x = -2.0 * pitch; x <= 2.0 * pitch + 1e-9; x += pitch) {
        for (double y = -pitch; y <= pitch + 1e-9; y += pitch) {
            placer.place(Primitive::cylinder(x, y, vehicle ? 0.5 : 0.35, -1.0, height, 0.5F), 0.8);
        }
    }
    for (double y = -pitch; y <= pitch + 1e-9; y += pitch) {
        placer.add(Primitive::box(0.0, y, hx, 0.25, height - 0.8, height, 0.0, 0.5F));
    }
    for (double x = -2.0 * pitch; x <= 2.0 * pitch + 1e-9; x += pitch) {
        placer.add(Primitive::box(x, 0.0, 0.2, hy, height - 0.6, height - 0.1, 0.0, 0.5F));
    }
    // Machines, shelves, crates.
    const int n = static_cast<int>(40 * k);
    for (int i = 0; i < n; ++i) {
        const double cx = rng.uniform(-hx + 2.0, hx - 2.0);
        const double cy = rng.uniform(-hy + 2.0, hy - 2.0);
        const double sx = rng.uniform(0.4, 2.0) * (vehicle ? 1.5 : 1.0);
        const double sy = rng.uniform(0.4, 2.0) * (vehicle ? 1.5 : 1.0);
        placer.place(
            Primitive::box(cx, cy, sx, sy, 0.0, rng.uniform(0.8, 3.5), rng.uniform(0.0, kPi),
                           static_cast<float>(rng.uniform(0.3, 0.9))),
            vehicle ? 2.5 : 1.0);
    }
    return finish(std::move(scene), std::move(*path));
}

// `featured` false: the tunnel, a shell uniform along x (exactly degenerate along its axis).
// true: the corridor, the same shell with sparse fittings (pilasters, cabinets, ceiling beams
// and lamps) 3 to 9 m apart, so the axis is weakly constrained, as in a real service corridor.
io::Expected<World> build_corridor(MotionKind motion, std::uint64_t seed, double length_m,
                                   bool featured) {
    const bool vehicle = motion == MotionKind::kVehicle;
    // Walkers: 2.4 m wide, 2.8 m high. Vehicle: an 8 m wide service tunnel. The ends are 250 m
    // beyond the route, out of every rig's range (Avia: 190 m).
    const double half_w = vehicle ? 4.0 : 1.2;
    const double height = vehicle ? 6.0 : 2.8;
    const double x0 = -250.0;
    const double x1 = length_m + 250.0;
    auto path = PlanarPath::create({{0.0, 0.0}, {1.0, 0.0}}, false, 1.0, length_m);
    if (!path) return io::Error{path.error()};
    Scene scene(featured ? "corridor" : "tunnel", Eigen::Vector2d(x0 - 2.0, -half_w - 2.0),
                Eigen::Vector2d(x1 + 2.0, half_w + 2.0), 2.0, GroundShape{}, 0.3F);
    const double cx = 0.5 * (x0 + x1);
    const double hl = 0.5 * (x1 - x0);
    const double t = 0.3;
    // The shell is uniform along x: walls, ceiling, baseboards and a cable tray.
    scene.add(Primitive::box(cx, half_w + 0.5 * t, hl, 0.5 * t, -1.0, height + t, 0.0, 0.6F));
    scene.add(Primitive::box(cx, -half_w - 0.5 * t, hl, 0.5 * t, -1.0, height + t, 0.0, 0.6F));
    scene.add(Primitive::box(cx, 0.0, hl, half_w + t, height, height + t, 0.0, 0.5F));
    scene.add(Primitive::box(cx, half_w - 0.025, hl, 0.025, 0.0, 0.12, 0.0, 0.7F));
    scene.add(Primitive::box(cx, -half_w + 0.025, hl, 0.025, 0.0, 0.12, 0.0, 0.7F));
    scene.add(Primitive::box(cx, half_w - 0.25, hl, 0.2, height - 0.35, height - 0.25, 0.0, 0.8F));
    scene.add(Primitive::box(x0 - 0.5 * t, 0.0, 0.5 * t, half_w + t, -1.0, height + t, 0.0, 0.6F));
    scene.add(Primitive::box(x1 + 0.5 * t, 0.0, 0.5 * t, half_w + t, -1.0, height + t, 0.0, 0.6F));
    if (featured) {
        Rng rng(seed, RngStream::kScene);
        const double k = vehicle ? 2.5 : 1.0;  // fittings scale with the tunnel
        // Fittings protrude at most 0.25 m (0.625 m in the tunnel) from the walls, so the walk
        // stays clear. Their faces across the axis are at least 0.25 m by 0.35 m: big enough to
        // survive the 0.5 m downsampling as planes, the only thing that constrains the axis.
        for (double x = x0 + rng.uniform(2.0, 8.0); x < x1; x += k * rng.uniform(3.0, 9.0)) {
            const double sy = rng.uniform() < 0.5 ? -1.0 : 1.0;
            const double wall_y = sy * half_w;
            const auto F = static_cast<float>(rng.uniform(0.35, 0.9));
            const double u = rng.uniform();
            if (u < 0.4) {  // pilaster, floor to ceiling
                scene.add(Primitive::box(x, wall_y - sy * 0.125 * k, 0.25 * k, 0.125 * k, 0.0,
                                         height, 0.0, F));
            } else if (u < 0.6) {  // cabinet (fire hose, electrics)
                scene.add(Primitive::box(x, wall_y - sy * 0.125 * k, 0.4 * k, 0.125 * k, 0.6 * k,
                                         1.9 * k, 0.0, F));
            } else if (u < 0.8) {  // a beam across the ceiling
                scene.add(
                    Primitive::box(x, 0.0, 0.15 * k, half_w, height - 0.35 * k, height, 0.0, 0.5F));
            } else {  // ceiling lamp with its housing
                scene.add(
                    Primitive::box(x, 0.0, 0.6 * k, 0.2 * k, height - 0.25 * k, height, 0.0, 0.9F));
            }
        }
    }
    return finish(std::move(scene), std::move(*path));
}

io::Expected<World> build_campus(MotionKind motion, std::uint64_t seed, double length_m) {
    const bool vehicle = motion == MotionKind::kVehicle;
    const double k = vehicle ? 5.0 : 1.0;
    std::vector<Eigen::Vector2d> wp;
    const double base[6][2] = {{0, 0}, {60, -10}, {110, 30}, {90, 90}, {30, 100}, {-20, 60}};
    for (const auto& p : base) wp.emplace_back(k * p[0], k * p[1]);
    const MotionParams mp = motion_params(motion);
    auto path = PlanarPath::create(wp, true, mp.turn_m_per_rad, length_m);
    if (!path) return io::Error{path.error()};
    const auto route = path->sample(length_m + 20.0, 0.5);
    const Bounds b = route_bounds(route, 130.0);
    GroundShape g;
    g.waves = {{2.0, 2.0 * kPi / 300.0, 0.0, 0.0},
               {1.5, 0.0, 2.0 * kPi / 230.0, 0.5},
               {0.4, 2.0 * kPi / 90.0, 2.0 * kPi / 120.0, 1.3}};
    Scene scene("campus", b.lo, b.hi, 4.0, g, 0.35F);
    Rng rng(seed, RngStream::kScene);
    Placer placer(&scene, route);
    const Eigen::Vector2d span = b.hi - b.lo;
    const double area = span.x() * span.y();
    const int buildings = static_cast<int>(area / 3000.0);
    for (int i = 0; i < buildings; ++i) {
        place_building(&placer, &rng, g, rng.uniform(b.lo.x(), b.hi.x()),
                       rng.uniform(b.lo.y(), b.hi.y()), rng.uniform(7.0, 22.0),
                       rng.uniform(7.0, 22.0), rng.uniform(0.0, kPi), rng.uniform(6.0, 20.0),
                       vehicle ? 8.0 : 4.0);
    }
    const int trees = static_cast<int>(area / 250.0);
    for (int i = 0; i < trees; ++i) {
        place_tree(&placer, &rng, g, rng.uniform(b.lo.x(), b.hi.x()),
                   rng.uniform(b.lo.y(), b.hi.y()), vehicle ? 3.0 : 1.0);
    }
    // Low walls, benches and hedges: knee-high structure near the paths.
    const int low = static_cast<int>(area / 800.0);
    for (int i = 0; i < low; ++i) {
        const double x = rng.uniform(b.lo.x(), b.hi.x());
        const double y = rng.uniform(b.lo.y(), b.hi.y());
        const double zg = min_ground(g, x, y, 4.0);
        placer.place(
            Primitive::box(x, y, rng.uniform(0.5, 6.0), rng.uniform(0.2, 0.6), zg - 0.5,
                           g.height(x, y) + rng.uniform(0.4, 1.2), rng.uniform(0.0, kPi), 0.55F),
            vehicle ? 2.0 : 0.7);
    }
    // Lamp posts along the route, alternating sides.
    const double offset = vehicle ? 6.0 : 2.5;
    for (double s = 5.0; s < length_m; s += 25.0) {
        const Eigen::Vector2d p = path->position(s);
        const double h = path->heading(s);
        const double side = (static_cast<int>(s / 25.0) % 2 == 0) ? 1.0 : -1.0;
        const Eigen::Vector2d q = p + side * offset * Eigen::Vector2d(-std::sin(h), std::cos(h));
        place_pole(&placer, &rng, g, q.x(), q.y(), vehicle ? 2.0 : 0.8);
    }
    return finish(std::move(scene), std::move(*path));
}

}  // namespace

constexpr NameTable<SceneKind, 5> kSceneNames = {{SceneKind::kUrban, "urban"},
                                                 {SceneKind::kHall, "hall"},
                                                 {SceneKind::kCampus, "campus"},
                                                 {SceneKind::kCorridor, "corridor"},
                                                 {SceneKind::kTunnel, "tunnel"}};

const char* to_string(SceneKind s) { return name_of(kSceneNames, s); }

io::Expected<SceneKind> parse_scene(const std::string& name) {
    return parse_name(kSceneNames, name, "scene");
}

io::Expected<World> build_world(SceneKind scene, MotionKind motion, std::uint64_t seed,
                                double path_length_m) {
    if (!(path_length_m >= 0.0) || path_length_m > 1e6) {
        return io::Error{"path length " + std::to_string(path_length_m) + " m out of range"};
    }
    switch (scene) {
        case SceneKind::kUrban:
            return build_urban(motion, seed, path_length_m);
        case SceneKind::kHall:
            return build_hall(motion, seed, path_length_m);
        case SceneKind::kCampus:
            return build_campus(motion, seed, path_length_m);
        case SceneKind::kCorridor:
            return build_corridor(motion, seed, path_length_m, true);
        case SceneKind::kTunnel:
            return build_corridor(motion, seed, path_length_m, false);
    }
    return io::Error{"unknown scene"};
}

}  // namespace plumb::sim
