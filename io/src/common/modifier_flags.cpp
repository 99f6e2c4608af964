#include "plumb/io/modifier_flags.hpp"

#include <cstdlib>
#include <string>

namespace plumb::io {

const char* const kModifierFlagsHelp =
    "  --start-offset-s T start T s into the stream (IMU and scans before are removed; a\n"
    "                     dynamic start)\n"
    "  --dropout G/P[@O]  remove whole scans G s every P s from O s after the stream start\n"
    "  --dropout-legacy   the dropout window is the last G s of each period\n"
    "  --range-cap R      keep points with |p| < R m (sensor frame)\n"
    "  --fov-deg D        keep points with |atan2(y, x)| < D deg\n";

ModifierFlag modifier_flag(std::string_view flag) {
    if (flag == "--dropout-legacy") return ModifierFlag::kSwitch;
    if (flag == "--dropout" || flag == "--range-cap" || flag == "--fov-deg" ||
        flag == "--start-offset-s") {
        return ModifierFlag::kTakesValue;
    }
    return ModifierFlag::kNone;
}

Status apply_modifier_flag(std::string_view flag, std::string_view value, ModifierSpec* spec) {
    const std::string name(flag);
    if (flag == "--dropout-legacy") {
        spec->dropout.legacy_last = true;
        return Ok{};
    }
    if (flag == "--dropout") {
        auto d = parse_dropout(value);
        if (!d) return Error{name + " " + d.error()};
        const bool legacy = spec->dropout.legacy_last;  // the switch may come first
        spec->dropout = *d;
        spec->dropout.legacy_last = legacy;
        spec->dropout_enabled = true;
        return Ok{};
    }
    const std::string text(value);
    char* end = nullptr;
    const double x = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !(x > 0.0)) {
        return Error{name + " needs a number > 0, got '" + text + "'"};
    }
    if (flag == "--range-cap") {
        spec->range_cap_m = x;
    } else if (flag == "--fov-deg") {
        spec->fov_half_deg = x;
    } else if (flag == "--start-offset-s") {
        spec->start_offset_s = x;
    } else {
        return Error{"unknown stream modifier option " + name};
    }
    return Ok{};
}

}  // namespace plumb::io
