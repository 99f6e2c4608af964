#include "plumb/io/modifiers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace plumb::io {

namespace {

std::string format_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", v);
    return buf;
}

bool parse_double(std::string_view s, double* out) {
    const std::string text(s);
    if (text.empty()) return false;
    char* end = nullptr;
    *out = std::strtod(text.c_str(), &end);
    return end == text.c_str() + text.size() && std::isfinite(*out);
}

// Removes, in place, the points of `scan` that fail `keep`; counts them in `report`.
template <class Keep>
void filter_points(core::Scan* scan, ModifierReport* report, Keep keep) {
    const std::size_t before = scan->points.size();
    scan->points.erase(std::remove_if(scan->points.begin(), scan->points.end(),
                                      [&](const core::LidarPoint& p) { return !keep(p); }),
                       scan->points.end());
    ++report->scans_seen;
    report->points_seen += before;
    report->points_removed += before - scan->points.size();
}

}  // namespace

std::string StreamModifier::describe() const {
    return inner_.describe() + " + " + report_.name + " " + report_.params;
}

Expected<DropoutSpec> parse_dropout(std::string_view text) {
    DropoutSpec spec;
    const std::size_t slash = text.find('/');
    const std::size_t at = text.find('@');
    if (slash == std::string_view::npos) {
        return Error{"dropout '" + std::string(text) + "': expected G/P or G/P@OFFSET (seconds)"};
    }
    const std::string_view g = text.substr(0, slash);
    const std::string_view p = text.substr(
        slash + 1, at == std::string_view::npos ? std::string_view::npos : at - slash - 1);
    if (!parse_double(g, &spec.gap_s) || !parse_double(p, &spec.period_s) ||
        (at != std::string_view::npos && !parse_double(text.substr(at + 1), &spec.offset_s))) {
        return Error{"dropout '" + std::string(text) + "': expected G/P or G/P@OFFSET (seconds)"};
    }
    if (!(spec.gap_s > 0.0 && spec.gap_s < spec.period_s) || spec.offset_s < 0.0) {
        return Error{"dropout '" + std::string(text) +
                     "': needs 0 < G < P and OFFSET >= 0 (gap, period, offset in seconds)"};
    }
    return spec;
}

std::string to_string(const DropoutSpec& spec) {
    return format_number(spec.gap_s) + "/" + format_number(spec.period_s) + "@" +
           format_number(spec.offset_s) + (spec.legacy_last ? " (last G s of each period)" : "");
}

double event_stamp_s(const SourceEvent& event) {
    switch (event.kind) {
        case EventKind::kImu:
            return event.imu.stamp_s;
        case EventKind::kScan:
            return event.scan.start_stamp_s;
        case EventKind::kGroundTruth:
            return event.ground_truth.stamp_s;
    }
    return 0.0;
}

StartOffsetSource::StartOffsetSource(Source& inner, double offset_s)
    : StreamModifier(inner), offset_s_(offset_s) {
    report_.name = "start_offset";
    report_.params = format_number(offset_s) + " s";
}

bool StartOffsetSource::next(SourceEvent* event) {
    while (inner_.next(event)) {
        if (event->kind == EventKind::kGroundTruth) return true;  // scored, never input
        const double stamp = event_stamp_s(*event);
        if (!have_t0_) {
            have_t0_ = true;
            t0_s_ = stamp;
        }
        const bool early = stamp < t0_s_ + offset_s_;
        if (event->kind == EventKind::kScan) {
            ++report_.scans_seen;
            report_.points_seen += event->scan.points.size();
            if (!early) return true;
            ++report_.scans_removed;
            report_.points_removed += event->scan.points.size();
        } else {
            ++report_.imu_seen;
            if (!early) return true;
            ++report_.imu_removed;
        }
    }
    return false;
}

DropoutSource::DropoutSource(Source& inner, const DropoutSpec& spec)
    : StreamModifier(inner), spec_(spec) {
    report_.name = "dropout";
    report_.params = to_string(spec);
}

bool DropoutSource::dropped(const DropoutSpec& spec, double t0_s, double stamp_s) {
    const double since = stamp_s - t0_s - spec.offset_s;
    if (since < 0.0) return false;
    const double phase = std::fmod(since, spec.period_s);
    return spec.legacy_last ? phase >= spec.period_s - spec.gap_s : phase < spec.gap_s;
}

bool DropoutSource::next(SourceEvent* event) {
    while (inner_.next(event)) {
        // Ground truth is scored, not sensed: the stream starts with the first IMU or scan.
        if (event->kind == EventKind::kGroundTruth) return true;
        const double stamp = event_stamp_s(*event);
        if (!have_t0_) {
            have_t0_ = true;
            t0_s_ = stamp;
        }
        if (event->kind != EventKind::kScan) return true;
        ++report_.scans_seen;
        report_.points_seen += event->scan.points.size();
        if (!dropped(spec_, t0_s_, stamp)) return true;
        ++report_.scans_removed;
        report_.points_removed += event->scan.points.size();
    }
    return false;
}

RangeCapSource::RangeCapSource(Source& inner, double range_m)
    : StreamModifier(inner), range_m_(range_m) {
    report_.name = "range_cap";
    report_.params = format_number(range_m) + " m";
}

bool RangeCapSource::next(SourceEvent* event) {
    if (!inner_.next(event)) return false;
    if (event->kind == EventKind::kScan) {
        const double r2 = range_m_ * range_m_;
        filter_points(&event->scan, &report_, [r2](const core::LidarPoint& p) {
            const double d2 = static_cast<double>(p.x_m) * p.x_m +
                              static_cast<double>(p.y_m) * p.y_m +
                              static_cast<double>(p.z_m) * p.z_m;
            return d2 < r2;
        });
    }
    return true;
}

FovSource::FovSource(Source& inner, double half_angle_deg)
    : StreamModifier(inner), half_angle_rad_(half_angle_deg * M_PI / 180.0) {
    report_.name = "fov";
    report_.params = "+-" + format_number(half_angle_deg) + " deg";
}

bool FovSource::next(SourceEvent* event) {
    if (!inner_.next(event)) return false;
    if (event->kind == EventKind::kScan) {
        const double half = half_angle_rad_;
        filter_points(&event->scan, &report_, [half](const core::LidarPoint& p) {
            return std::abs(std::atan2(static_cast<double>(p.y_m), static_cast<double>(p.x_m))) <
                   half;
        });
    }
    return true;
}

ModifierChain::ModifierChain(Source& inner, const ModifierSpec& spec) : outer_(&inner) {
    if (spec.start_offset_s > 0.0) {
        modifiers_.push_back(std::make_unique<StartOffsetSource>(*outer_, spec.start_offset_s));
        outer_ = modifiers_.back().get();
    }
    if (spec.dropout_enabled) {
        modifiers_.push_back(std::make_unique<DropoutSource>(*outer_, spec.dropout));
        outer_ = modifiers_.back().get();
    }
    if (spec.range_cap_m > 0.0) {
        modifiers_.push_back(std::make_unique<RangeCapSource>(*outer_, spec.range_cap_m));
        outer_ = modifiers_.back().get();
    }
    if (spec.fov_half_deg > 0.0) {
        modifiers_.push_back(std::make_unique<FovSource>(*outer_, spec.fov_half_deg));
        outer_ = modifiers_.back().get();
    }
}

std::vector<ModifierReport> ModifierChain::reports() const {
    std::vector<ModifierReport> out;
    for (const auto& m : modifiers_) out.push_back(m->report());
    return out;
}

}  // namespace plumb::io
