// Stream modifiers (DESIGN.md §6): decorators of a Source that stress the estimator the way the
// study did, on replay and on live input alike. Dropout removes whole scans; range cap and FoV
// sector remove points from each scan in place (no allocation). IMU and ground truth pass
// untouched. Each counts what it removed, for the manifest.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/source.hpp"

namespace plumb::io {

// What one modifier did, for the run manifest.
struct ModifierReport {
    std::string name;    // "dropout", "range_cap", "fov"
    std::string params;  // e.g. "3/20@5", "20 m", "60 deg"
    std::uint64_t scans_seen = 0;
    std::uint64_t scans_removed = 0;
    std::uint64_t points_seen = 0;
    std::uint64_t points_removed = 0;
    std::uint64_t imu_seen = 0;  // start_offset only: the other modifiers pass IMU untouched
    std::uint64_t imu_removed = 0;
};

class StreamModifier : public Source {
  public:
    explicit StreamModifier(Source& inner) : inner_(inner) {}
    const Diagnostics& diagnostics() const override { return inner_.diagnostics(); }
    std::string describe() const override;
    const ModifierReport& report() const { return report_; }

  protected:
    Source& inner_;
    ModifierReport report_;
};

// Dropout of gap_s every period_s, from offset_s after the stream's first IMU or scan event. A scan
// is removed when its start falls in [offset + n P, offset + n P + G) for some n >= 0; with
// `legacy_last` (the study's rule) the window is the last G s of each period instead,
// [offset + (n + 1) P - G, offset + (n + 1) P).
struct DropoutSpec {
    double gap_s = 0.0;
    double period_s = 0.0;
    double offset_s = 0.0;
    bool legacy_last = false;
};

// The stamp an event carries (scan: its start).
double event_stamp_s(const SourceEvent& event);

// Starts the stream offset_s after its first IMU or scan event: every IMU sample and scan
// before that is removed, so initialisation happens wherever the recording is then (a dynamic
// start when the platform is moving). Ground truth passes untouched.
class StartOffsetSource final : public StreamModifier {
  public:
    StartOffsetSource(Source& inner, double offset_s);
    bool next(SourceEvent* event) override;

  private:
    double offset_s_;
    bool have_t0_ = false;
    double t0_s_ = 0.0;
};

// Parses "G/P" or "G/P@OFFSET" (seconds), 0 < G < P, OFFSET >= 0.
Expected<DropoutSpec> parse_dropout(std::string_view text);
std::string to_string(const DropoutSpec& spec);

class DropoutSource final : public StreamModifier {
  public:
    DropoutSource(Source& inner, const DropoutSpec& spec);
    bool next(SourceEvent* event) override;
    // True when a scan starting at `stamp_s` falls in a dropout window (t0: stream start).
    static bool dropped(const DropoutSpec& spec, double t0_s, double stamp_s);

  private:
    DropoutSpec spec_;
    bool have_t0_ = false;
    double t0_s_ = 0.0;
};

// Keeps points with |p| < range_m (sensor frame).
class RangeCapSource final : public StreamModifier {
  public:
    RangeCapSource(Source& inner, double range_m);
    bool next(SourceEvent* event) override;

  private:
    double range_m_;
};

// Keeps points with |atan2(y, x)| < half_angle_deg (sensor frame, x forward).
class FovSource final : public StreamModifier {
  public:
    FovSource(Source& inner, double half_angle_deg);
    bool next(SourceEvent* event) override;

  private:
    double half_angle_rad_;
};

// The modifiers a run asked for, chained in a fixed order (start offset, dropout, range cap,
// FoV) around one source; with none it passes events straight through. The dropout's stream
// start is then the offset start.
struct ModifierSpec {
    double start_offset_s = 0.0;  // 0: off
    bool dropout_enabled = false;
    DropoutSpec dropout;
    double range_cap_m = 0.0;   // 0: off
    double fov_half_deg = 0.0;  // 0: off
    bool empty() const {
        return start_offset_s <= 0.0 && !dropout_enabled && range_cap_m <= 0.0 &&
               fov_half_deg <= 0.0;
    }
};

class ModifierChain final : public Source {
  public:
    ModifierChain(Source& inner, const ModifierSpec& spec);
    bool next(SourceEvent* event) override { return outer_->next(event); }
    const Diagnostics& diagnostics() const override { return outer_->diagnostics(); }
    std::string describe() const override { return outer_->describe(); }
    std::vector<ModifierReport> reports() const;

  private:
    std::vector<std::unique_ptr<StreamModifier>> modifiers_;
    Source* outer_;
};

}  // namespace plumb::io
