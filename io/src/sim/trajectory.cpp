#include "plumb/io/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "plumb/io/sim/names.hpp"
#include "plumb/io/sim/rng.hpp"

namespace plumb::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// 8-point Gauss-Legendre on [-1, 1]: exact to degree 15, so sub-metre (or sub-second) pieces of
// the smooth integrands here come out at round-off level.
constexpr double kGlX[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                            0.9602898564975363};
constexpr double kGlW[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                            0.1012285362903763};

template <class F>
auto gauss_legendre(double a, double b, const F& f) -> decltype(f(a)) {
    const double half = 0.5 * (b - a);
    const double mid = 0.5 * (a + b);
    auto sum = decltype(f(a))(kGlW[0] * (f(mid - half * kGlX[0]) + f(mid + half * kGlX[0])));
    for (int i = 1; i < 4; ++i)
        sum += kGlW[i] * (f(mid - half * kGlX[i]) + f(mid + half * kGlX[i]));
    return half * sum;
}

double wrap_pi(double a) {
    while (a > kPi) a -= 2.0 * kPi;
    while (a <= -kPi) a += 2.0 * kPi;
    return a;
}

Eigen::Vector2d unit(double h) { return Eigen::Vector2d(std::cos(h), std::sin(h)); }

// Displacement of a turn of dh over arc w, starting at the origin with heading 0.
Eigen::Vector2d turn_displacement(double dh, double w) {
    Eigen::Vector2d e = Eigen::Vector2d::Zero();
    const int n = std::max(1, static_cast<int>(std::ceil(w / 0.5)));
    for (int i = 0; i < n; ++i) {
        const double a = w * i / n;
        const double b = w * (i + 1) / n;
        e += gauss_legendre(
            a, b, [&](double u) -> Eigen::Vector2d { return unit(dh * smooth_step(u / w)); });
    }
    return e;
}

Eigen::Matrix3d rot_zyx(double yaw, double pitch, double roll) {
    return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

// log of a rotation near identity, via the quaternion (accurate for tiny angles).
Eigen::Vector3d log_small(const Eigen::Matrix3d& r) {
    Eigen::Quaterniond q(r);
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();
    const double n = q.vec().norm();
    if (n < 1e-300) return Eigen::Vector3d::Zero();
    return (2.0 * std::atan2(n, q.w()) / n) * q.vec();
}

}  // namespace

constexpr NameTable<MotionKind, 3> kMotionNames = {{MotionKind::kVehicle, "vehicle"},
                                                   {MotionKind::kHandheld, "handheld"},
                                                   {MotionKind::kQuadruped, "quadruped"}};
constexpr NameTable<StartKind, 2> kStartNames = {{StartKind::kStatic, "static"},
                                                 {StartKind::kDynamic, "dynamic"}};

const char* to_string(MotionKind m) { return name_of(kMotionNames, m); }

const char* to_string(StartKind s) { return name_of(kStartNames, s); }

io::Expected<MotionKind> parse_motion(const std::string& name) {
    return parse_name(kMotionNames, name, "motion");
}

io::Expected<StartKind> parse_start(const std::string& name) {
    return parse_name(kStartNames, name, "start");
}

double smooth_step(double u) {
    if (u <= 0.0) return 0.0;
    if (u >= 1.0) return 1.0;
    return u * u * u * (u * (u * 6.0 - 15.0) + 10.0);
}

io::Expected<PlanarPath> PlanarPath::create(const std::vector<Eigen::Vector2d>& waypoints,
                                            bool closed, double turn_m_per_rad, double min_length_m,
                                            double start_before_corner_m) {
    PlanarPath path;
    if (!closed) {
        if (waypoints.size() != 2 || (waypoints[1] - waypoints[0]).norm() < 1e-9) {
            return io::Error{"an open path needs exactly 2 distinct waypoints"};
        }
        const Eigen::Vector2d d = waypoints[1] - waypoints[0];
        Piece pc;
        pc.s0 = 0.0;
        pc.s1 = kInf;
        pc.h0 = std::atan2(d.y(), d.x());
        pc.p0 = waypoints[0];
        path.pieces_.push_back(pc);
        path.length_m_ = std::max(min_length_m, d.norm());
        return path;
    }
    const std::size_t n = waypoints.size();
    if (n < 3) return io::Error{"a closed path needs at least 3 waypoints"};
    if (!(turn_m_per_rad > 0.0)) return io::Error{"turn_m_per_rad must be positive"};
    auto leg_heading = [&](std::size_t k) {
        const Eigen::Vector2d d = waypoints[(k + 1) % n] - waypoints[k % n];
        return std::atan2(d.y(), d.x());
    };
    const Eigen::Vector2d leg0 = waypoints[1] - waypoints[0];
    Eigen::Vector2d cursor = 0.5 * (waypoints[0] + waypoints[1]);
    if (start_before_corner_m > 0.0 && start_before_corner_m <= leg0.norm()) {
        cursor = waypoints[1] - start_before_corner_m * leg0.normalized();
    }
    double s = 0.0;
    double h_in = leg_heading(0);
    std::size_t corner = 1;
    while (s < min_length_m) {
        const Eigen::Vector2d c = waypoints[corner % n];
        const double dh = wrap_pi(leg_heading(corner) - h_in);
        const double to_corner = (c - cursor).norm();
        if (std::abs(dh) < 1e-9) {  // straight through
            Piece st;
            st.s0 = s;
            st.s1 = s + to_corner;
            st.h0 = h_in;
            st.p0 = cursor;
            path.pieces_.push_back(st);
            s = st.s1;
            cursor = c;
            ++corner;
            continue;
        }
        if (std::abs(std::sin(dh)) < 1e-3) {
            return io::Error{"waypoint " + std::to_string(corner % n) + " is a U-turn"};
        }
        const double w = turn_m_per_rad * std::abs(dh);
        const Eigen::Vector2d e = turn_displacement(dh, w);
        const double a = e.x() - e.y() * std::cos(dh) / std::sin(dh);
        const double straight = to_corner - a;
        if (straight < -1e-6) {
            return io::Error{"the turn at waypoint " + std::to_string(corner % n) + " needs " +
                             std::to_string(a) + " m before the corner but the leg " + "leaves " +
                             std::to_string(to_corner) + " m"};
        }
        Piece st;
        st.s0 = s;
        st.s1 = s + std::max(0.0, straight);
        st.h0 = h_in;
        st.p0 = cursor;
        path.pieces_.push_back(st);
        Piece tn;
        tn.s0 = st.s1;
        tn.s1 = st.s1 + w;
        tn.h0 = h_in;
        tn.dh = dh;
        tn.p0 = st.p0 + (st.s1 - st.s0) * unit(h_in);
        tn.node0 = path.nodes_.size();
        // Integration nodes every kNodeStep_m, so a position is never integrated over more.
        Eigen::Vector2d p = tn.p0;
        path.nodes_.push_back(p);
        const int steps = static_cast<int>(std::ceil(w / kNodeStep_m));
        for (int j = 0; j < steps; ++j) {
            const double sa = tn.s0 + j * kNodeStep_m;
            const double sb = std::min(tn.s1, sa + kNodeStep_m);
            p = path.integrate(tn, sa, p, sb);
            path.nodes_.push_back(p);
        }
        path.pieces_.push_back(tn);
        s = tn.s1;
        cursor = p;
        h_in += dh;
        ++corner;
    }
    Piece tail;
    tail.s0 = s;
    tail.s1 = kInf;
    tail.h0 = h_in;
    tail.p0 = cursor;
    path.pieces_.push_back(tail);
    path.length_m_ = s;
    return path;
}

std::size_t PlanarPath::find_piece(double s_m) const {
    // First piece whose end lies beyond s (pieces are contiguous and sorted).
    const auto it = std::upper_bound(pieces_.begin(), pieces_.end(), s_m,
                                     [](double v, const Piece& pc) { return v < pc.s1; });
    if (it == pieces_.end()) return pieces_.size() - 1;
    return static_cast<std::size_t>(it - pieces_.begin());
}

double PlanarPath::piece_heading(const Piece& pc, double s_m) const {
    if (pc.dh == 0.0) return pc.h0;
    return pc.h0 + pc.dh * smooth_step((s_m - pc.s0) / (pc.s1 - pc.s0));
}

Eigen::Vector2d PlanarPath::integrate(const Piece& pc, double s_from, const Eigen::Vector2d& p_from,
                                      double s_to) const {
    if (s_to == s_from) return p_from;
    return p_from + gauss_legendre(s_from, s_to, [&](double s) -> Eigen::Vector2d {
               return unit(piece_heading(pc, s));
           });
}

double PlanarPath::heading(double s_m) const {
    return piece_heading(pieces_[find_piece(s_m)], s_m);
}

Eigen::Vector2d PlanarPath::position(double s_m) const {
    const Piece& pc = pieces_[find_piece(s_m)];
    if (pc.dh == 0.0) return pc.p0 + (s_m - pc.s0) * unit(pc.h0);
    const double w = pc.s1 - pc.s0;
    const int steps = static_cast<int>(std::ceil(w / kNodeStep_m));
    const int j =
        std::clamp(static_cast<int>(std::floor((s_m - pc.s0) / kNodeStep_m)), 0, steps - 1);
    return integrate(pc, pc.s0 + j * kNodeStep_m, nodes_[pc.node0 + static_cast<std::size_t>(j)],
                     s_m);
}

std::vector<Eigen::Vector2d> PlanarPath::sample(double length_m, double step_m) const {
    std::vector<Eigen::Vector2d> out;
    for (double s = 0.0; s <= length_m; s += step_m) out.push_back(position(s));
    return out;
}

namespace {

// The walking platforms: a slow speed with two small waves, a 1.5 s ramp and 2 m per radian of
// turn; they differ in pace and mount height.
MotionParams walking(double mean_mps, const double (&wave_mps)[2], const double (&period_s)[2],
                     double mount_height_m) {
    MotionParams p;
    p.speed_mean_mps = mean_mps;
    for (int i = 0; i < 2; ++i) {
        p.speed_wave_mps[i] = wave_mps[i];
        p.speed_period_s[i] = period_s[i];
    }
    p.ramp_s = 1.5;
    p.mount_height_m = mount_height_m;
    p.turn_m_per_rad = 2.0;
    return p;
}

}  // namespace

MotionParams motion_params(MotionKind m) {
    switch (m) {
        case MotionKind::kVehicle:
            break;  // the defaults: 5.5-14.5 m/s
        case MotionKind::kHandheld:
            return walking(1.25, {0.12, 0.06}, {23.0, 7.0}, 1.3);
        case MotionKind::kQuadruped:
            return walking(1.0, {0.10, 0.05}, {19.0, 5.3}, 0.45);
    }
    return MotionParams{};
}

Trajectory::Trajectory(MotionKind motion, StartKind start, std::uint64_t seed, double duration_s)
    : motion_(motion), start_(start), params_(motion_params(motion)), duration_s_(duration_s) {
    Rng rng(seed, RngStream::kMotion);
    for (double& ph : phase_) ph = rng.uniform(0.0, 2.0 * kPi);
    // s(t) nodes; t = 0 is node (0 - kSNodeT0_s) / kSNodeStep_s exactly, and so are the ends of
    // the static start's ramp, so no node interval straddles a kink of the speed law.
    const int count =
        static_cast<int>(std::ceil((duration_s_ + 5.0 - kSNodeT0_s) / kSNodeStep_s)) + 1;
    s_nodes_.resize(static_cast<std::size_t>(count));
    s_nodes_[0] = 0.0;
    for (int i = 1; i < count; ++i) {
        const double a = kSNodeT0_s + (i - 1) * kSNodeStep_s;
        s_nodes_[static_cast<std::size_t>(i)] =
            s_nodes_[static_cast<std::size_t>(i - 1)] +
            gauss_legendre(a, a + kSNodeStep_s, [&](double t) { return speed(t); });
    }
    const auto zero = static_cast<std::size_t>(std::lround(-kSNodeT0_s / kSNodeStep_s));
    const double s0 = s_nodes_[zero];
    for (double& v : s_nodes_) v -= s0;
}

void Trajectory::set_path(PlanarPath path, GroundShape ground) {
    path_ = std::move(path);
    ground_ = std::move(ground);
    has_path_ = true;
}

double Trajectory::envelope(double t_s) const {
    if (start_ == StartKind::kDynamic) return 1.0;
    return smooth_step((t_s - kStillPeriod_s) / params_.ramp_s);
}

double Trajectory::speed(double t_s) const {
    double v = params_.speed_mean_mps;
    for (int i = 0; i < 2; ++i) {
        v += params_.speed_wave_mps[i] *
             std::sin(2.0 * kPi * t_s / params_.speed_period_s[i] + phase_[i]);
    }
    return envelope(t_s) * v;
}

double Trajectory::arc_length(double t_s) const {
    const double x = (t_s - kSNodeT0_s) / kSNodeStep_s;
    const int last = static_cast<int>(s_nodes_.size()) - 1;
    const int j = std::clamp(static_cast<int>(std::floor(x)), 0, last);
    const double tj = kSNodeT0_s + j * kSNodeStep_s;
    return s_nodes_[static_cast<std::size_t>(j)] +
           gauss_legendre(tj, t_s, [&](double t) { return speed(t); });
}

void Trajectory::pose(double t_s, Eigen::Vector3d* p_world_m, Eigen::Matrix3d* R_world_body) const {
    const double s = arc_length(t_s);
    const Eigen::Vector2d xy = path_.position(s);
    const double h = path_.heading(s);
    const double e = envelope(t_s);
    const Eigen::Vector2d fwd = unit(h);
    const Eigen::Vector2d left(-fwd.y(), fwd.x());
    const Eigen::Vector2d grad = ground_.gradient(xy.x(), xy.y());
    const double slope_fwd = grad.dot(fwd);
    const double slope_left = grad.dot(left);
    const double ground_z = ground_.height(xy.x(), xy.y());
    const double w = 2.0 * kPi;
    const double* ph = phase_ + 2;
    double dz = 0.0;
    double d_fwd = 0.0;
    double d_left = 0.0;
    double yaw = h;
    double pitch = 0.0;
    double roll = 0.0;
    switch (motion_) {
        case MotionKind::kVehicle:
            // Body heave and pitch/roll of the sprung mass (~1-1.6 Hz) and wheel hop (11-13 Hz).
            dz = e * (0.008 * std::sin(w * 1.6 * t_s + ph[0]) +
                      0.0006 * std::sin(w * 12.5 * t_s + ph[1]));
            pitch = -std::atan(slope_fwd) + e * (0.004 * std::sin(w * 1.3 * t_s + ph[2]) +
                                                 0.0005 * std::sin(w * 11.0 * t_s + ph[3]));
            roll = std::atan(slope_left) + e * (0.005 * std::sin(w * 1.1 * t_s + ph[4]) +
                                                0.0006 * std::sin(w * 13.0 * t_s + ph[5]));
            break;
        case MotionKind::kHandheld: {
            // Gait phase follows distance walked: a step every 0.65 m (~1.9 Hz at 1.25 m/s)
            // bobs the hand; the stride (two steps) sways it sideways.
            const double step = w * s / 0.65;
            const double stride = 0.5 * step;
            dz = e * 0.025 * std::cos(step);
            d_fwd = e * 0.01 * std::sin(step + 0.4);
            d_left = e * 0.02 * std::sin(stride);
            yaw = h + e * (0.04 * std::sin(stride + 0.3) + 0.10 * std::sin(w * t_s / 8.3 + ph[6]));
            // Held tilted slightly down (positive pitch is nose down), wandering while walking.
            pitch =
                0.05 + e * (0.03 * std::sin(step + 1.0) + 0.05 * std::sin(w * t_s / 6.1 + ph[7]));
            roll = e * (0.04 * std::sin(stride + 0.8) + 0.03 * std::sin(w * t_s / 7.3 + ph[8]));
            break;
        }
        case MotionKind::kQuadruped: {
            // Trot: diagonal leg pairs every 0.29 m (~3.5 Hz at 1 m/s) bounce the body; foot
            // strikes add a fourth harmonic; roll and yaw rock at the stride rate.
            const double step = w * s / 0.29;
            // Peak vertical acceleration ~0.75 g at the fastest trot (3.7 + 2.0 + 1.5 m/s^2 at
            // 4 Hz), so the body never falls faster than gravity, which a trot cannot do.
            dz = e * (0.006 * std::cos(step) + 0.0008 * std::cos(2.0 * step + 0.5) +
                      0.00015 * std::cos(4.0 * step + 0.2));
            d_left = e * 0.004 * std::sin(0.5 * step);
            yaw = h + e * 0.01 * std::sin(0.5 * step + 0.2);
            pitch = -std::atan(slope_fwd) + e * 0.012 * std::sin(step + 0.9);
            roll = std::atan(slope_left) + e * 0.02 * std::sin(0.5 * step + 0.4);
            break;
        }
    }
    const Eigen::Vector2d off = d_fwd * fwd + d_left * left;
    *p_world_m =
        Eigen::Vector3d(xy.x() + off.x(), xy.y() + off.y(), ground_z + params_.mount_height_m + dz);
    *R_world_body = rot_zyx(yaw, pitch, roll);
}

Kinematics Trajectory::kinematics(double t_s) const {
    Kinematics k;
    Eigen::Matrix3d r0;
    pose(t_s, &k.p_world_m, &r0);
    k.q_world_body = Eigen::Quaterniond(r0);
    // Fourth-order stencils. Acceleration: step 2 ms balances truncation (sixth derivative of
    // 14 Hz vibration, ~1e-4 m/s^2) against round-off of km-scale coordinates (~1e-7 m/s^2).
    const double da = 2e-3;
    Eigen::Vector3d pa[4];
    Eigen::Matrix3d unused;
    const double offs[4] = {-2.0, -1.0, 1.0, 2.0};
    for (int i = 0; i < 4; ++i) pose(t_s + offs[i] * da, &pa[i], &unused);
    k.a_world_mps2 = (-(pa[0] - k.p_world_m) + 16.0 * (pa[1] - k.p_world_m) +
                      16.0 * (pa[2] - k.p_world_m) - (pa[3] - k.p_world_m)) /
                     (12.0 * da * da);
    const double dv = 1e-3;
    Eigen::Vector3d pv[4];
    Eigen::Vector3d phi[4];
    for (int i = 0; i < 4; ++i) {
        Eigen::Matrix3d ri;
        pose(t_s + offs[i] * dv, &pv[i], &ri);
        phi[i] = log_small(r0.transpose() * ri);
    }
    k.v_world_mps = (pv[0] - 8.0 * pv[1] + 8.0 * pv[2] - pv[3]) / (12.0 * dv);
    k.w_body_radps = (phi[0] - 8.0 * phi[1] + 8.0 * phi[2] - phi[3]) / (12.0 * dv);
    return k;
}

}  // namespace plumb::sim
