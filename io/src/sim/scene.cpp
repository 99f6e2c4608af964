#include "plumb/io/sim/scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace plumb::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Hits closer than this to the ray origin are self-intersections of the surface just left.
constexpr double kMinHitT = 1e-6;

Eigen::Vector3d face_ray(const Eigen::Vector3d& n, const Eigen::Vector3d& dir) {
    return n.dot(dir) > 0.0 ? Eigen::Vector3d(-n) : n;
}

// Möller-Trumbore, two-sided.
bool intersect_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& c, const Eigen::Vector3d& o,
                        const Eigen::Vector3d& d, double t_max, double* t_hit,
                        Eigen::Vector3d* normal) {
    const Eigen::Vector3d e1 = b - a;
    const Eigen::Vector3d e2 = c - a;
    const Eigen::Vector3d pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-14) return false;
    const double inv = 1.0 / det;
    const Eigen::Vector3d tv = o - a;
    const double u = tv.dot(pv) * inv;
    if (u < 0.0 || u > 1.0) return false;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = d.dot(qv) * inv;
    if (v < 0.0 || u + v > 1.0) return false;
    const double t = e2.dot(qv) * inv;
    if (t <= kMinHitT || t > t_max) return false;
    *t_hit = t;
    *normal = face_ray(e1.cross(e2).normalized(), d);
    return true;
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a;
    const Eigen::Vector3d ac = c - a;
    const Eigen::Vector3d ap = p - a;
    const double d1 = ab.dot(ap);
    const double d2 = ac.dot(ap);
    if (d1 <= 0.0 && d2 <= 0.0) return a;
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp);
    const double d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp);
    const double d6 = ac.dot(cp);
    if (d6 >= 0.0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    const double denom = 1.0 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

// Ray in the box's own frame (centre at the origin of x, y; yaw removed).
void to_box_frame(const Primitive& p, const Eigen::Vector3d& v, bool is_point,
                  Eigen::Vector3d* out) {
    const double c = p.cos_yaw;
    const double s = p.sin_yaw;
    const double x = is_point ? v.x() - p.a.x() : v.x();
    const double y = is_point ? v.y() - p.a.y() : v.y();
    *out = Eigen::Vector3d(c * x + s * y, -s * x + c * y, v.z());
}

// One axis of a ray-slab test: the ray o + t d (on this axis) against lo <= x <= hi. False when
// the ray runs parallel outside the slab; else [*t_in, *t_out] is where it is inside (all t when
// it runs parallel inside).
bool slab_span(double o, double d, double lo, double hi, double* t_in, double* t_out) {
    if (std::abs(d) < 1e-15) {
        *t_in = -kInf;
        *t_out = kInf;
        return !(o < lo || o > hi);
    }
    *t_in = (lo - o) / d;
    *t_out = (hi - o) / d;
    if (*t_in > *t_out) std::swap(*t_in, *t_out);
    return true;
}

bool intersect_box(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                   double t_max, double* t_hit, Eigen::Vector3d* normal) {
    Eigen::Vector3d ol;
    Eigen::Vector3d dl;
    to_box_frame(p, o, true, &ol);
    to_box_frame(p, d, false, &dl);
    const double lo[3] = {-p.b.x(), -p.b.y(), p.a.z()};
    const double hi[3] = {p.b.x(), p.b.y(), p.b.z()};
    double t_near = -kInf;
    double t_far = kInf;
    int axis_near = 0;
    int axis_far = 0;
    for (int i = 0; i < 3; ++i) {
        double ta = 0.0;
        double tb = 0.0;
        if (!slab_span(ol[i], dl[i], lo[i], hi[i], &ta, &tb)) return false;
        if (ta > t_near) {
            t_near = ta;
            axis_near = i;
        }
        if (tb < t_far) {
            t_far = tb;
            axis_far = i;
        }
        if (t_near > t_far) return false;
    }
    // From inside (never on a planned route, but possible for a bad spec) the exit face counts.
    double t = t_near;
    int axis = axis_near;
    if (t <= kMinHitT) {
        t = t_far;
        axis = axis_far;
    }
    if (t <= kMinHitT || t > t_max) return false;
    Eigen::Vector3d nl = Eigen::Vector3d::Zero();
    nl[axis] = 1.0;
    const double c = p.cos_yaw;
    const double s = p.sin_yaw;
    const Eigen::Vector3d nw(c * nl.x() - s * nl.y(), s * nl.x() + c * nl.y(), nl.z());
    *t_hit = t;
    *normal = face_ray(nw, d);
    return true;
}

bool intersect_cylinder(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        double t_max, double* t_hit, Eigen::Vector3d* normal) {
    const double r = p.b.x();
    const double z0 = p.a.z();
    const double z1 = p.b.z();
    const double ox = o.x() - p.a.x();
    const double oy = o.y() - p.a.y();
    double best = t_max;
    bool found = false;
    Eigen::Vector3d n_best = Eigen::Vector3d::UnitZ();
    const double qa = d.x() * d.x() + d.y() * d.y();
    if (qa > 1e-15) {
        const double qb = 2.0 * (ox * d.x() + oy * d.y());
        const double qc = ox * ox + oy * oy - r * r;
        const double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            const double sq = std::sqrt(disc);
            for (const double t : {(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)}) {
                if (t <= kMinHitT || t > best) continue;
                const double z = o.z() + t * d.z();
                if (z < z0 || z > z1) continue;
                best = t;
                found = true;
                n_best = Eigen::Vector3d(ox + t * d.x(), oy + t * d.y(), 0.0) / r;
                break;
            }
        }
    }
    if (std::abs(d.z()) > 1e-15) {
        for (const double zc : {z0, z1}) {
            const double t = (zc - o.z()) / d.z();
            if (t <= kMinHitT || t > best) continue;
            const double x = ox + t * d.x();
            const double y = oy + t * d.y();
            if (x * x + y * y > r * r) continue;
            best = t;
            found = true;
            n_best = Eigen::Vector3d::UnitZ();
        }
    }
    if (!found) return false;
    *t_hit = best;
    *normal = face_ray(n_best, d);
    return true;
}

bool intersect_sphere(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      double t_max, double* t_hit, Eigen::Vector3d* normal) {
    const Eigen::Vector3d oc = o - p.a;
    const double b = oc.dot(d);
    const double c = oc.squaredNorm() - p.radius_m * p.radius_m;
    const double disc = b * b - c;
    if (disc < 0.0) return false;
    const double sq = std::sqrt(disc);
    double t = -b - sq;
    if (t <= kMinHitT) t = -b + sq;
    if (t <= kMinHitT || t > t_max) return false;
    *t_hit = t;
    *normal = face_ray((oc + t * d) / p.radius_m, d);
    return true;
}

void aabb_xy(const Primitive& p, Eigen::Vector2d* lo, Eigen::Vector2d* hi) {
    switch (p.kind) {
        case PrimitiveKind::kBox: {
            const double c = std::abs(std::cos(p.yaw_rad));
            const double s = std::abs(std::sin(p.yaw_rad));
            const Eigen::Vector2d e(c * p.b.x() + s * p.b.y(), s * p.b.x() + c * p.b.y());
            *lo = p.a.head<2>() - e;
            *hi = p.a.head<2>() + e;
            return;
        }
        case PrimitiveKind::kCylinder:
            *lo = p.a.head<2>() - Eigen::Vector2d::Constant(p.b.x());
            *hi = p.a.head<2>() + Eigen::Vector2d::Constant(p.b.x());
            return;
        case PrimitiveKind::kSphere:
            *lo = p.a.head<2>() - Eigen::Vector2d::Constant(p.radius_m);
            *hi = p.a.head<2>() + Eigen::Vector2d::Constant(p.radius_m);
            return;
        case PrimitiveKind::kTriangle:
            *lo = p.a.head<2>().cwiseMin(p.b.head<2>()).cwiseMin(p.c.head<2>());
            *hi = p.a.head<2>().cwiseMax(p.b.head<2>()).cwiseMax(p.c.head<2>());
            return;
    }
}

double top_z(const Primitive& p) {
    switch (p.kind) {
        case PrimitiveKind::kBox:
        case PrimitiveKind::kCylinder:
            return p.b.z();
        case PrimitiveKind::kSphere:
            return p.a.z() + p.radius_m;
        case PrimitiveKind::kTriangle:
            return std::max({p.a.z(), p.b.z(), p.c.z()});
    }
    return 0.0;
}

}  // namespace

Primitive Primitive::box(double cx, double cy, double hx, double hy, double z0, double z1,
                         double yaw_rad, float reflectivity) {
    Primitive p;
    p.kind = PrimitiveKind::kBox;
    p.a = Eigen::Vector3d(cx, cy, z0);
    p.b = Eigen::Vector3d(hx, hy, z1);
    p.yaw_rad = yaw_rad;
    p.cos_yaw = std::cos(yaw_rad);
    p.sin_yaw = std::sin(yaw_rad);
    p.reflectivity = reflectivity;
    return p;
}

Primitive Primitive::cylinder(double cx, double cy, double r, double z0, double z1,
                              float reflectivity) {
    Primitive p;
    p.kind = PrimitiveKind::kCylinder;
    p.a = Eigen::Vector3d(cx, cy, z0);
    p.b = Eigen::Vector3d(r, 0.0, z1);
    p.reflectivity = reflectivity;
    return p;
}

Primitive Primitive::sphere(const Eigen::Vector3d& centre, double r, float reflectivity) {
    Primitive p;
    p.kind = PrimitiveKind::kSphere;
    p.a = centre;
    p.radius_m = r;
    p.reflectivity = reflectivity;
    return p;
}

Primitive Primitive::triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c, float reflectivity) {
    Primitive p;
    p.kind = PrimitiveKind::kTriangle;
    p.a = a;
    p.b = b;
    p.c = c;
    p.reflectivity = reflectivity;
    return p;
}

double GroundShape::height(double x_m, double y_m) const {
    double h = 0.0;
    for (const auto& w : waves)
        h += w.amplitude_m * std::sin(w.kx_radpm * x_m + w.ky_radpm * y_m + w.phase_rad);
    return h;
}

Eigen::Vector2d GroundShape::gradient(double x_m, double y_m) const {
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (const auto& w : waves) {
        const double c =
            w.amplitude_m * std::cos(w.kx_radpm * x_m + w.ky_radpm * y_m + w.phase_rad);
        g += c * Eigen::Vector2d(w.kx_radpm, w.ky_radpm);
    }
    return g;
}

bool intersect(const Primitive& p, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
               double t_max, double* t_hit, Eigen::Vector3d* normal) {
    switch (p.kind) {
        case PrimitiveKind::kBox:
            return intersect_box(p, origin, dir, t_max, t_hit, normal);
        case PrimitiveKind::kCylinder:
            return intersect_cylinder(p, origin, dir, t_max, t_hit, normal);
        case PrimitiveKind::kSphere:
            return intersect_sphere(p, origin, dir, t_max, t_hit, normal);
        case PrimitiveKind::kTriangle:
            return intersect_triangle(p.a, p.b, p.c, origin, dir, t_max, t_hit, normal);
    }
    return false;
}

double distance_to(const Primitive& p, const Eigen::Vector3d& q) {
    switch (p.kind) {
        case PrimitiveKind::kBox: {
            Eigen::Vector3d ql;
            to_box_frame(p, q, true, &ql);
            const double zc = 0.5 * (p.a.z() + p.b.z());
            const double hz = 0.5 * (p.b.z() - p.a.z());
            const Eigen::Vector3d e(std::abs(ql.x()) - p.b.x(), std::abs(ql.y()) - p.b.y(),
                                    std::abs(ql.z() - zc) - hz);
            const double outside = e.cwiseMax(0.0).norm();
            const double inside = std::min(e.maxCoeff(), 0.0);
            return std::abs(outside + inside);
        }
        case PrimitiveKind::kCylinder: {
            const double zc = 0.5 * (p.a.z() + p.b.z());
            const double hz = 0.5 * (p.b.z() - p.a.z());
            const double dr = (q.head<2>() - p.a.head<2>()).norm() - p.b.x();
            const double dz = std::abs(q.z() - zc) - hz;
            const double outside = Eigen::Vector2d(std::max(dr, 0.0), std::max(dz, 0.0)).norm();
            const double inside = std::min(std::max(dr, dz), 0.0);
            return std::abs(outside + inside);
        }
        case PrimitiveKind::kSphere:
            return std::abs((q - p.a).norm() - p.radius_m);
        case PrimitiveKind::kTriangle:
            return (q - closest_on_triangle(q, p.a, p.b, p.c)).norm();
    }
    return kInf;
}

void footprint(const Primitive& p, Eigen::Vector2d* centre, double* radius_m) {
    Eigen::Vector2d lo = Eigen::Vector2d::Zero();
    Eigen::Vector2d hi = Eigen::Vector2d::Zero();
    aabb_xy(p, &lo, &hi);
    switch (p.kind) {
        case PrimitiveKind::kBox:
            *centre = p.a.head<2>();
            *radius_m = p.b.head<2>().norm();
            return;
        case PrimitiveKind::kCylinder:
            *centre = p.a.head<2>();
            *radius_m = p.b.x();
            return;
        default:
            *centre = 0.5 * (lo + hi);
            *radius_m = 0.5 * (hi - lo).norm();
            return;
    }
}

Scene::Scene(std::string name, const Eigen::Vector2d& min_xy_m, const Eigen::Vector2d& max_xy_m,
             double cell_m, GroundShape ground, float ground_reflectivity)
    : name_(std::move(name)),
      min_xy_(min_xy_m),
      cell_m_(cell_m),
      ground_(std::move(ground)),
      ground_reflectivity_(ground_reflectivity) {
    nx_ = std::max(1, static_cast<int>(std::ceil((max_xy_m.x() - min_xy_m.x()) / cell_m)));
    ny_ = std::max(1, static_cast<int>(std::ceil((max_xy_m.y() - min_xy_m.y()) / cell_m)));
    max_xy_ = min_xy_ + Eigen::Vector2d(nx_ * cell_m, ny_ * cell_m);
    corner_z_.resize(static_cast<std::size_t>(nx_ + 1) * static_cast<std::size_t>(ny_ + 1));
    double zmax = -kInf;
    for (int iy = 0; iy <= ny_; ++iy) {
        for (int ix = 0; ix <= nx_; ++ix) {
            const double z = ground_.height(min_xy_.x() + ix * cell_m, min_xy_.y() + iy * cell_m);
            corner_z_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_ + 1) +
                      static_cast<std::size_t>(ix)] = z;
            zmax = std::max(zmax, z);
        }
    }
    max_z_ = zmax + 1.0;
}

void Scene::add(const Primitive& p) {
    primitives_.push_back(p);
    max_z_ = std::max(max_z_, top_z(p) + 1.0);
}

void Scene::finalize() {
    const auto cells = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
    std::vector<std::uint32_t> counts(cells + 1, 0);
    auto cell_range = [&](const Primitive& p, int* x0, int* x1, int* y0, int* y1) {
        Eigen::Vector2d lo = Eigen::Vector2d::Zero();
        Eigen::Vector2d hi = Eigen::Vector2d::Zero();
        aabb_xy(p, &lo, &hi);
        *x0 =
            std::clamp(static_cast<int>(std::floor((lo.x() - min_xy_.x()) / cell_m_)), 0, nx_ - 1);
        *x1 =
            std::clamp(static_cast<int>(std::floor((hi.x() - min_xy_.x()) / cell_m_)), 0, nx_ - 1);
        *y0 =
            std::clamp(static_cast<int>(std::floor((lo.y() - min_xy_.y()) / cell_m_)), 0, ny_ - 1);
        *y1 =
            std::clamp(static_cast<int>(std::floor((hi.y() - min_xy_.y()) / cell_m_)), 0, ny_ - 1);
    };
    for (const auto& p : primitives_) {
        int x0, x1, y0, y1;
        cell_range(p, &x0, &x1, &y0, &y1);
        for (int iy = y0; iy <= y1; ++iy) {
            for (int ix = x0; ix <= x1; ++ix) ++counts[static_cast<std::size_t>(iy * nx_ + ix) + 1];
        }
    }
    for (std::size_t i = 1; i < counts.size(); ++i) counts[i] += counts[i - 1];
    cell_start_ = counts;
    cell_items_.assign(counts.back(), 0);
    std::vector<std::uint32_t> fill(counts.begin(), counts.end() - 1);
    for (std::size_t k = 0; k < primitives_.size(); ++k) {
        int x0, x1, y0, y1;
        cell_range(primitives_[k], &x0, &x1, &y0, &y1);
        for (int iy = y0; iy <= y1; ++iy) {
            for (int ix = x0; ix <= x1; ++ix) {
                cell_items_[fill[static_cast<std::size_t>(iy * nx_ + ix)]++] =
                    static_cast<std::uint32_t>(k);
            }
        }
    }
    mailbox_.assign(primitives_.size(), 0);
    ray_id_ = 0;
}

void Scene::cell_triangles(int ix, int iy, Eigen::Vector3d tri[2][3]) const {
    const double x0 = min_xy_.x() + ix * cell_m_;
    const double y0 = min_xy_.y() + iy * cell_m_;
    const Eigen::Vector3d p00(x0, y0, corner_height(ix, iy));
    const Eigen::Vector3d p10(x0 + cell_m_, y0, corner_height(ix + 1, iy));
    const Eigen::Vector3d p11(x0 + cell_m_, y0 + cell_m_, corner_height(ix + 1, iy + 1));
    const Eigen::Vector3d p01(x0, y0 + cell_m_, corner_height(ix, iy + 1));
    tri[0][0] = p00;
    tri[0][1] = p10;
    tri[0][2] = p11;
    tri[1][0] = p00;
    tri[1][1] = p11;
    tri[1][2] = p01;
}

double Scene::tile_height(double x_m, double y_m) const {
    const double gx = (x_m - min_xy_.x()) / cell_m_;
    const double gy = (y_m - min_xy_.y()) / cell_m_;
    const int ix = static_cast<int>(std::floor(gx));
    const int iy = static_cast<int>(std::floor(gy));
    if (!inside_cell(ix, iy)) return std::numeric_limits<double>::quiet_NaN();
    const double u = gx - ix;
    const double v = gy - iy;
    const double z00 = corner_height(ix, iy);
    const double z10 = corner_height(ix + 1, iy);
    const double z11 = corner_height(ix + 1, iy + 1);
    const double z01 = corner_height(ix, iy + 1);
    if (u >= v) return z00 + u * (z10 - z00) + v * (z11 - z10);
    return z00 + v * (z01 - z00) + u * (z11 - z01);
}

bool Scene::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range_m,
                 RayHit* hit) const {
    if (++ray_id_ == 0) {
        std::fill(mailbox_.begin(), mailbox_.end(), 0);
        ray_id_ = 1;
    }
    // Clip the ray to the grid's xy rectangle.
    double t0 = 0.0;
    double t1 = max_range_m;
    for (int a = 0; a < 2; ++a) {
        double ta = 0.0;
        double tb = 0.0;
        if (!slab_span(origin[a], dir[a], min_xy_[a], max_xy_[a], &ta, &tb)) return false;
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        if (t0 > t1) return false;
    }
    const Eigen::Vector3d start = origin + t0 * dir;
    int ix =
        std::clamp(static_cast<int>(std::floor((start.x() - min_xy_.x()) / cell_m_)), 0, nx_ - 1);
    int iy =
        std::clamp(static_cast<int>(std::floor((start.y() - min_xy_.y()) / cell_m_)), 0, ny_ - 1);
    const int step_x = dir.x() > 0.0 ? 1 : -1;
    const int step_y = dir.y() > 0.0 ? 1 : -1;
    double t_max_x = kInf;
    double t_max_y = kInf;
    double t_delta_x = kInf;
    double t_delta_y = kInf;
    if (std::abs(dir.x()) >= 1e-15) {
        const double edge = min_xy_.x() + (ix + (step_x > 0 ? 1 : 0)) * cell_m_;
        t_max_x = (edge - origin.x()) / dir.x();
        t_delta_x = cell_m_ / std::abs(dir.x());
    }
    if (std::abs(dir.y()) >= 1e-15) {
        const double edge = min_xy_.y() + (iy + (step_y > 0 ? 1 : 0)) * cell_m_;
        t_max_y = (edge - origin.y()) / dir.y();
        t_delta_y = cell_m_ / std::abs(dir.y());
    }

    double best = t1;
    bool found = false;
    Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ();
    float best_refl = 0.0F;
    Eigen::Vector3d tri[2][3];
    double t_enter = t0;
    while (true) {
        const double t_exit = std::min({t_max_x, t_max_y, t1});
        // The ground tiles of this cell can only be hit if the ray dips to their highest corner.
        const double ray_z_low = origin.z() + std::min(t_enter * dir.z(), t_exit * dir.z());
        const double cell_z_high =
            std::max({corner_height(ix, iy), corner_height(ix + 1, iy), corner_height(ix, iy + 1),
                      corner_height(ix + 1, iy + 1)});
        if (ray_z_low <= cell_z_high + 1e-9) cell_triangles(ix, iy, tri);
        for (auto& tr : tri) {
            if (ray_z_low > cell_z_high + 1e-9) break;
            double t = 0.0;
            Eigen::Vector3d n;
            if (intersect_triangle(tr[0], tr[1], tr[2], origin, dir, best, &t, &n)) {
                best = t;
                found = true;
                best_normal = n;
                best_refl = ground_reflectivity_;
            }
        }
        const auto cell = static_cast<std::size_t>(iy * nx_ + ix);
        for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
            const std::uint32_t idx = cell_items_[k];
            if (mailbox_[idx] == ray_id_) continue;
            mailbox_[idx] = ray_id_;
            double t = 0.0;
            Eigen::Vector3d n;
            if (intersect(primitives_[idx], origin, dir, best, &t, &n)) {
                best = t;
                found = true;
                best_normal = n;
                best_refl = primitives_[idx].reflectivity;
            }
        }
        if (found && best <= t_exit) break;
        if (t_exit >= t1) break;
        // Going up above everything: nothing left to hit.
        if (dir.z() > 0.0 && origin.z() + t_exit * dir.z() > max_z_) break;
        t_enter = t_exit;
        if (t_max_x < t_max_y) {
            ix += step_x;
            t_max_x += t_delta_x;
        } else {
            iy += step_y;
            t_max_y += t_delta_y;
        }
        if (!inside_cell(ix, iy)) break;
    }
    if (!found) return false;
    hit->range_m = best;
    hit->normal = best_normal;
    hit->reflectivity = best_refl;
    return true;
}

double Scene::distance_to_surface(const Eigen::Vector3d& p, double search_m) const {
    double best = search_m;
    const int x0 =
        std::max(0, static_cast<int>(std::floor((p.x() - search_m - min_xy_.x()) / cell_m_)));
    const int x1 =
        std::min(nx_ - 1, static_cast<int>(std::floor((p.x() + search_m - min_xy_.x()) / cell_m_)));
    const int y0 =
        std::max(0, static_cast<int>(std::floor((p.y() - search_m - min_xy_.y()) / cell_m_)));
    const int y1 =
        std::min(ny_ - 1, static_cast<int>(std::floor((p.y() + search_m - min_xy_.y()) / cell_m_)));
    Eigen::Vector3d tri[2][3];
    for (int iy = y0; iy <= y1; ++iy) {
        for (int ix = x0; ix <= x1; ++ix) {
            cell_triangles(ix, iy, tri);
            for (auto& tr : tri) {
                best = std::min(best, (p - closest_on_triangle(p, tr[0], tr[1], tr[2])).norm());
            }
            const auto cell = static_cast<std::size_t>(iy * nx_ + ix);
            for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
                best = std::min(best, distance_to(primitives_[cell_items_[k]], p));
            }
        }
    }
    return best;
}

}  // namespace plumb::sim
