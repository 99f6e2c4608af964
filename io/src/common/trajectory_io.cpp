#include "plumb/io/trajectory_io.hpp"

#include <Eigen/SVD>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>

namespace plumb::io {
namespace {

// Messages in the compiler style `file:line: what`, which editors and terminals can jump to.
Error line_error(const std::string& name, std::size_t line_no, const std::string& what) {
    return Error{name + ":" + std::to_string(line_no) + ": " + what};
}

// Splits on whitespace and commas (TUM tools accept both; EuRoC uses commas).
std::vector<std::string> split_fields(const std::string& line) {
    std::vector<std::string> fields;
    std::string current;
    for (const char c : line) {
        if (c == ' ' || c == '\t' || c == ',' || c == '\r') {
            if (!current.empty()) fields.push_back(std::move(current));
            current.clear();
        } else {
            current.push_back(c);
        }
    }
    if (!current.empty()) fields.push_back(std::move(current));
    return fields;
}

// Blank lines and lines whose first non-blank character is '#' carry no pose.
bool is_comment_or_blank(const std::string& line) {
    for (const char c : line) {
        if (c == ' ' || c == '\t' || c == '\r') continue;
        return c == '#';
    }
    return true;
}

// A field as it can be shown in a message: control and non-ASCII bytes as \xNN, so a NUL or an
// escape sequence in a damaged file neither cuts the message short nor reaches the terminal.
std::string printable(const std::string& field) {
    std::string shown;
    for (const char c : field) {
        const auto byte = static_cast<unsigned char>(c);
        if (byte >= 0x20 && byte < 0x7f) {
            shown.push_back(c);
        } else {
            char hex[5];
            std::snprintf(hex, sizeof(hex), "\\x%02x", byte);
            shown += hex;
        }
    }
    return shown;
}

// Parses a whole field as a double; an empty error means success.
std::string parse_double(const std::string& field, std::size_t column, double* value) {
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(field.c_str(), &end);
    // The whole field, not up to a NUL byte inside it: "1.5\0junk" is not a number.
    if (end == field.c_str() || end != field.c_str() + field.size()) {
        return "column " + std::to_string(column) + ": '" + printable(field) + "' is not a number";
    }
    if (!std::isfinite(v) || errno == ERANGE) {
        return "column " + std::to_string(column) + ": non-finite value '" + printable(field) + "'";
    }
    *value = v;
    return {};
}

// A line split into numbers; an empty `error` means all fields parsed.
struct ParsedLine {
    std::vector<double> values;
    std::string error;
};

ParsedLine parse_numbers(const std::vector<std::string>& fields, std::size_t first) {
    ParsedLine parsed;
    parsed.values.resize(fields.size() - first);
    for (std::size_t i = first; i < fields.size(); ++i) {
        parsed.error = parse_double(fields[i], i + 1, &parsed.values[i - first]);
        if (!parsed.error.empty()) break;
    }
    return parsed;
}

// Normalises q in place; false when it has (almost) no norm and so no direction. Finite
// coefficients whose squares overflow (|q| above 1e154) are scaled by the largest first, so
// the direction survives instead of becoming 0/inf.
bool normalise(Eigen::Quaterniond* q) {
    const double norm = q->norm();
    if (std::isfinite(norm)) {
        if (!(norm >= kMinQuaternionNorm)) return false;
        q->coeffs() /= norm;
        return true;
    }
    const double largest = q->coeffs().cwiseAbs().maxCoeff();
    if (!std::isfinite(largest)) return false;
    q->coeffs() /= largest;
    q->coeffs() /= q->norm();
    return true;
}

// Common reading loop: `parse` turns the fields of one pose line into a pose, or returns an
// error text; stamps are checked here so every format gets the same rule.
template <class ParseFn>
Expected<Trajectory> read_lines(std::istream& in, const std::string& name, ParseFn parse) {
    Trajectory trajectory;
    std::string line;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (is_comment_or_blank(line)) continue;
        StampedPose pose;
        const std::string error = parse(split_fields(line), trajectory.size(), &pose);
        if (!error.empty()) return line_error(name, line_no, error);
        if (!trajectory.empty() && pose.stamp_s < trajectory.back().stamp_s) {
            char text[128];
            std::snprintf(text, sizeof(text), "stamp %.9f s is before the previous one (%.9f s)",
                          pose.stamp_s, trajectory.back().stamp_s);
            return line_error(name, line_no, text);
        }
        trajectory.push_back(pose);
    }
    if (in.bad()) return Error{name + ": read error after line " + std::to_string(line_no)};
    return trajectory;
}

std::string parse_tum_fields(const std::vector<std::string>& fields, std::size_t /*index*/,
                             StampedPose* pose) {
    if (fields.size() != 8) {
        return "expected 8 values 't x y z qx qy qz qw', found " + std::to_string(fields.size());
    }
    const ParsedLine p = parse_numbers(fields, 0);
    if (!p.error.empty()) return p.error;
    pose->stamp_s = p.values[0];
    pose->pos_m = Eigen::Vector3d(p.values[1], p.values[2], p.values[3]);
    pose->q = Eigen::Quaterniond(p.values[7], p.values[4], p.values[5], p.values[6]);
    if (!normalise(&pose->q)) return "quaternion (qx qy qz qw) has zero norm";
    return {};
}

std::string parse_kitti_fields(const std::vector<std::string>& fields, std::size_t index,
                               StampedPose* pose) {
    if (fields.size() != 12) {
        return "expected 12 values of a 3x4 [R|t] matrix, found " + std::to_string(fields.size());
    }
    const ParsedLine p = parse_numbers(fields, 0);
    if (!p.error.empty()) return p.error;
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R(r, c) = p.values[static_cast<std::size_t>(4 * r + c)];
        pose->pos_m[r] = p.values[static_cast<std::size_t>(4 * r + 3)];
    }
    const double defect = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(defect <= kMaxRotationDefect) || R.determinant() < 0.0) {
        char text[128];
        std::snprintf(text, sizeof(text),
                      "matrix is not a rotation (max |R^T R - I| = %.3g, det = %.6g)", defect,
                      R.determinant());
        return text;
    }
    // Printed matrices are orthonormal to their precision only; the nearest rotation (polar
    // decomposition) keeps the conversion to a quaternion exact.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    pose->q = Eigen::Quaterniond(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()));
    pose->q.normalize();
    pose->stamp_s = static_cast<double>(index);
    return {};
}

std::string parse_euroc_fields(const std::vector<std::string>& fields, std::size_t /*index*/,
                               StampedPose* pose) {
    if (fields.size() < 8) {
        return "expected at least 8 values 't_ns, p_x, p_y, p_z, q_w, q_x, q_y, q_z', found " +
               std::to_string(fields.size());
    }
    errno = 0;
    char* end = nullptr;
    const long long stamp_ns = std::strtoll(fields[0].c_str(), &end, 10);
    if (end == fields[0].c_str() || end != fields[0].c_str() + fields[0].size() ||
        errno == ERANGE || stamp_ns < 0) {
        return "column 1: '" + printable(fields[0]) + "' is not a timestamp in integer nanoseconds";
    }
    const ParsedLine p = parse_numbers(fields, 1);
    if (!p.error.empty()) return p.error;
    // Seconds and nanoseconds apart keep the conversion within one rounding of the exact value.
    pose->stamp_s = static_cast<double>(stamp_ns / 1000000000LL) +
                    static_cast<double>(stamp_ns % 1000000000LL) * 1e-9;
    pose->pos_m = Eigen::Vector3d(p.values[0], p.values[1], p.values[2]);
    pose->q = Eigen::Quaterniond(p.values[3], p.values[4], p.values[5], p.values[6]);
    if (!normalise(&pose->q)) return "quaternion (q_w q_x q_y q_z) has zero norm";
    return {};
}

struct FileCloser {
    void operator()(std::FILE* f) const {
        if (f != nullptr) std::fclose(f);
    }
};

std::string format_kitti_line(const StampedPose& pose) {
    const Eigen::Matrix3d R = pose.q.normalized().toRotationMatrix();
    char text[320];
    std::snprintf(text, sizeof(text),
                  "%.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", R(0, 0), R(0, 1),
                  R(0, 2), pose.pos_m.x(), R(1, 0), R(1, 1), R(1, 2), pose.pos_m.y(), R(2, 0),
                  R(2, 1), R(2, 2), pose.pos_m.z());
    return text;
}

std::string format_euroc_line(const StampedPose& pose) {
    const auto stamp_ns = static_cast<long long>(std::llround(pose.stamp_s * 1e9));
    char text[256];
    std::snprintf(text, sizeof(text), "%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", stamp_ns,
                  pose.pos_m.x(), pose.pos_m.y(), pose.pos_m.z(), pose.q.w(), pose.q.x(),
                  pose.q.y(), pose.q.z());
    return text;
}

}  // namespace

Expected<TrajectoryFormat> parse_trajectory_format(const std::string& name) {
    if (name == "tum") return TrajectoryFormat::kTum;
    if (name == "kitti") return TrajectoryFormat::kKitti;
    if (name == "euroc") return TrajectoryFormat::kEuroc;
    return Error{"unknown trajectory format '" + name + "' (expected tum, kitti or euroc)"};
}

const char* to_string(TrajectoryFormat format) {
    switch (format) {
        case TrajectoryFormat::kTum:
            return "tum";
        case TrajectoryFormat::kKitti:
            return "kitti";
        case TrajectoryFormat::kEuroc:
            return "euroc";
    }
    return "unknown";
}

Expected<Trajectory> read_tum(std::istream& in, const std::string& name) {
    return read_lines(in, name, parse_tum_fields);
}

Expected<Trajectory> read_kitti(std::istream& in, const std::string& name) {
    return read_lines(in, name, parse_kitti_fields);
}

Expected<Trajectory> read_euroc(std::istream& in, const std::string& name) {
    return read_lines(in, name, parse_euroc_fields);
}

Expected<Trajectory> read_trajectory(std::istream& in, const std::string& name,
                                     TrajectoryFormat format) {
    switch (format) {
        case TrajectoryFormat::kTum:
            return read_tum(in, name);
        case TrajectoryFormat::kKitti:
            return read_kitti(in, name);
        case TrajectoryFormat::kEuroc:
            return read_euroc(in, name);
    }
    return Error{name + ": unknown trajectory format"};
}

Expected<Trajectory> read_trajectory(const std::string& path, TrajectoryFormat format) {
    std::ifstream in(path);
    if (!in) return Error{path + ": cannot open for reading"};
    return read_trajectory(in, path, format);
}

std::string tum_line(const StampedPose& pose) {
    char text[256];
    std::snprintf(text, sizeof(text), "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", pose.stamp_s,
                  pose.pos_m.x(), pose.pos_m.y(), pose.pos_m.z(), pose.q.x(), pose.q.y(),
                  pose.q.z(), pose.q.w());
    return text;
}

bool write_tum_line(std::FILE* out, const StampedPose& pose) {
    const std::string line = tum_line(pose);
    return std::fwrite(line.data(), 1, line.size(), out) == line.size();
}

Status write_trajectory(const std::string& path, const Trajectory& trajectory,
                        TrajectoryFormat format) {
    std::unique_ptr<std::FILE, FileCloser> out(std::fopen(path.c_str(), "w"));
    if (!out) return Error{path + ": cannot open for writing"};
    if (format == TrajectoryFormat::kTum) {
        std::fputs("# t x y z qx qy qz qw\n", out.get());
    } else if (format == TrajectoryFormat::kEuroc) {
        std::fputs("#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []\n",
                   out.get());
    }
    for (const StampedPose& pose : trajectory) {
        std::string line;
        switch (format) {
            case TrajectoryFormat::kTum:
                line = tum_line(pose);
                break;
            case TrajectoryFormat::kKitti:
                line = format_kitti_line(pose);
                break;
            case TrajectoryFormat::kEuroc:
                line = format_euroc_line(pose);
                break;
        }
        if (std::fwrite(line.data(), 1, line.size(), out.get()) != line.size()) {
            return Error{path + ": write failed"};
        }
    }
    if (std::fclose(out.release()) != 0) return Error{path + ": write failed on close"};
    return Ok{};
}

Status write_tum(const std::string& path, const Trajectory& trajectory) {
    return write_trajectory(path, trajectory, TrajectoryFormat::kTum);
}

}  // namespace plumb::io
