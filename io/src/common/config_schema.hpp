// The config loader's schema types, shared by config.cpp (the walker, the base sections) and the
// per-section row files config_<section>.cpp. Internal to plumb_io: not an installed header.
// A section is added by writing its rows and, where keys depend on each other, a cross check.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "plumb/io/config.hpp"

namespace plumb::io::config_detail {

constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Kind {
    kDouble,
    kInt,
    kSize,
    kBool,
    kFalseOnly,  // a FAST-LIO2 switch plumb accepts only when off
    kString,
    kChoice,  // a string out of KeySpec::choices ("a|b|c")
    kVec3,
    kRotation,   // 9 numbers, row-major, checked orthonormal with det +1
    kLayout,     // core::parse_layout names
    kLidarType,  // 1..5
    kTimeUnit,   // 0..3
    kNearby,     // 1, 7, 19 or 27 cells
};

struct Limits {
    double lo = -kInf;
    double hi = kInf;
    bool lo_open = false;  // lo itself excluded
};
constexpr Limits kAnyValue{};
constexpr Limits kNonNegative{0.0, kInf, false};
constexpr Limits kPositive{0.0, kInf, true};
constexpr Limits closed(double lo, double hi) { return Limits{lo, hi, false}; }
constexpr Limits left_open(double lo, double hi) { return Limits{lo, hi, true}; }

template <class T>
using Field = T& (*)(PlumbConfig&);
using Dest =
    std::variant<std::monostate, Field<double>, Field<int>, Field<std::size_t>, Field<bool>,
                 Field<std::string>, Field<Eigen::Vector3d>, Field<Eigen::Matrix3d>,
                 Field<core::LayoutId>, Field<LidarType>, Field<TimeUnit>>;

// `+` turns the capture-less lambda into the plain function pointer the variant holds.
#define PLUMB_FIELD(member)         \
    +[](PlumbConfig & c) -> auto& { \
        return c.member;            \
    }

enum class Role {
    kCanonical,  // plumb's own key for the field; written by dump_config
    kAlias,      // FAST-LIO2 spelling of a field set elsewhere; a later row wins
    kUnused,     // accepted and type-checked so FAST-LIO2 files load, but plumb ignores it
};

struct KeySpec {
    std::string_view path;
    Kind kind;
    Limits limits;
    Dest dest;
    Role role;
    std::string_view note;
    std::string_view choices = {};  // kChoice only: the accepted values, '|'-separated
};

// A located failure; converted to the user's message at the top.
struct ConfigError {
    ConfigError() = default;
    ConfigError(int line_in, std::string key_in, std::string message_in, std::string origin_in = {})
        : line(line_in),
          key(std::move(key_in)),
          message(std::move(message_in)),
          origin(std::move(origin_in)) {}

    int line = -1;  // 1-based, -1 when unknown
    std::string key;
    std::string message;
    std::string origin;  // the file that holds `line`; empty: the file being loaded
};

// Where an applied key was written: the file (empty: the file being loaded, or a --set override)
// and the 1-based line (-1 for an override).
struct KeyLocation {
    int line = -1;
    std::string origin;
};

// What a cross check needs to blame the right line: where each applied key came from.
class CrossCheck {
  public:
    explicit CrossCheck(const std::map<std::string, KeyLocation>& lines) : lines_(lines) {}
    // 1-based line of `path`, -1 when the file did not set it.
    int line(std::string_view path) const;
    // Fills `err` blaming the key of `paths` written last in its file (or the first one named
    // when none was written) and returns false, so a check reads `return cc.fail(...)`.
    bool fail(std::initializer_list<const char*> paths, std::string message,
              ConfigError* err) const;

  private:
    const std::map<std::string, KeyLocation>& lines_;
};

// Per-section rows and checks, each in its own config_<section>.cpp.
void append_health_rows(std::vector<KeySpec>* rows);
void append_dds_rows(std::vector<KeySpec>* rows);
void append_service_rows(std::vector<KeySpec>* rows);
void append_can_rows(std::vector<KeySpec>* rows);
void append_smoother_rows(std::vector<KeySpec>* rows);
bool check_health(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err);
bool check_dds(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err);
bool check_service(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err);
bool check_can(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err);
bool check_smoother(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err);

}  // namespace plumb::io::config_detail
