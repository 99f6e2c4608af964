// Health monitor types (DESIGN.md §3): correction accounting, divergence checks, the matched
// switch and reset events, and the published status (level + bitfield). The Estimator owns one
// HealthMonitor and drives it; everything here is fixed-capacity and allocation-free, and the
// checks are pure functions (value, limit) -> verdict so they can be tested alone.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>

#include "plumb/core/conditioning.hpp"
#include "plumb/core/health_config.hpp"
#include "plumb/core/layout.hpp"
#include "plumb/core/state.hpp"

namespace plumb::core {

enum class HealthLevel : std::uint8_t { kOk = 0, kWarn, kError };
const char* to_string(HealthLevel level) noexcept;

// Status bits. Warnings give level WARN; a divergence bit gives ERROR for the scan that found it.
enum HealthBits : std::uint32_t {
    kHealthNotInitialized = 1U << 0,  // WARN: IMU initialisation not finished
    kHealthCorrectionGap = 1U << 1,   // WARN: no accepted correction for longer than warn_gap_s
    kHealthRejected = 1U << 2,        // WARN: the last scan was not an accepted correction
    kHealthNotConverged = 1U << 3,    // WARN: the last correction did not converge
    kHealthSwitchRefused = 1U << 4,   // WARN (sticky): the conditioning refused the switch
    kHealthSwitched = 1U << 5,        // info: running in the reduced layout after a switch
    kHealthReset = 1U << 6,           // ERROR: the last scan reset the filter
    kHealthDivergenceShift = 8,       // bit 8 + DivergenceReason: the reason of that reset
};

enum class DivergenceReason : std::uint8_t {
    kNonFinite = 0,  // state or covariance not finite
    kCovNotPd,       // covariance not positive definite
    kSpeed,          // |v| above max_speed_mps
    kBiasAcc,        // |b_a| above max_bias_acc_mps2
    kBiasGyr,        // |b_g| above max_bias_gyr_radps
    kLowPoints,      // effective points below the floor for max_low_point_scans scans in a row
    kInnovation,     // correction far beyond the prior covariance
    kCorrectionGap,  // no correction for longer than max_correction_gap_s
};
inline constexpr int kNumDivergenceReasons = 8;
const char* to_string(DivergenceReason reason) noexcept;
constexpr std::uint32_t divergence_bit(DivergenceReason r) {
    return 1U << (kHealthDivergenceShift + static_cast<int>(r));
}

// Why a processed scan was not an accepted correction.
enum class RejectReason : std::uint8_t {
    kTooFewPoints = 0,  // fewer effective points than update.min_effective_points
    kNonFinite,         // the solve went non-finite; prior kept
    kNoPoints,          // nothing finite left after deskew
    kNoMap,             // the map was empty: this scan built it (no correction)
};
inline constexpr int kNumRejectReasons = 4;
const char* to_string(RejectReason reason) noexcept;

enum class SwitchCause : std::uint8_t { kRequest = 0, kAtTime, kCorrectionGap, kGravityConverged };
const char* to_string(SwitchCause cause) noexcept;

enum class SwitchTrigger : std::uint8_t {
    kNever = 0,
    kAtTime,
    kFirstCorrectionGap,
    kGravityConverged
};
// "never" | "at_time_s" | "first_correction_gap_s" | "gravity_converged"; false when unknown.
bool parse_switch_trigger(std::string_view name, SwitchTrigger* out) noexcept;
const char* to_string(SwitchTrigger trigger) noexcept;

// Fixed-capacity log: keeps the first kCapacity events (the first divergence is the telling
// one) and counts all of them.
template <class T, std::size_t kCapacity>
class EventLog {
  public:
    void push(const T& e) noexcept {
        if (kept_ < kCapacity) events_[kept_++] = e;
        ++total_;
    }
    std::size_t size() const noexcept { return kept_; }
    std::uint64_t total() const noexcept { return total_; }
    const T& operator[](std::size_t i) const noexcept { return events_[i]; }
    const T* begin() const noexcept { return events_.data(); }
    const T* end() const noexcept { return events_.data() + kept_; }

  private:
    std::array<T, kCapacity> events_{};
    std::size_t kept_ = 0;
    std::uint64_t total_ = 0;
};

struct SwitchEvent {
    double stamp_s = 0.0;        // start of the frame before whose propagation it happened
    double since_start_s = 0.0;  // stamp_s minus the first IMU stamp
    SwitchCause cause = SwitchCause::kRequest;
    bool accepted = false;
    const char* refusal = nullptr;  // static text, nullptr when accepted
    ConditioningMode mode = ConditioningMode::kConditioned;
    Eigen::Vector3d gravity_mps2 = Eigen::Vector3d::Zero();  // the value g is fixed at
    Eigen::Matrix2d p_gg = Eigen::Matrix2d::Zero();          // tangent covariance of g, rad^2
    double cross_norm_f = 0.0;                               // ||P_xg||_F
    double min_eigenvalue = 0.0;                             // of the 21D (or 15D...) result
    double gap_s = 0.0;                                      // current correction gap
    LayoutId layout_before = LayoutId::kOnline;
    LayoutId layout_after = LayoutId::kOnline;  // == before when refused
};

struct ResetEvent {
    double stamp_s = 0.0;  // state time when the filter was re-initialised
    DivergenceReason reason = DivergenceReason::kNonFinite;
    double value = 0.0;  // the offending quantity (speed, norm, NIS, gap, scans ...)
    double limit = 0.0;  // its configured limit
    bool map_cleared = false;
    double healthy_stamp_s = 0.0;  // time of the pose it restarted from
    Eigen::Vector3d pos_world_m = Eigen::Vector3d::Zero();
    LayoutId layout = LayoutId::kOnline;
};

// Fixed bins of the correction interval T_k = t_k - t_(k-1), seconds: [0, 0.15), [0.15, 0.25),
// ... [30, inf). A 10 Hz LiDAR with every scan corrected fills the first bin.
inline constexpr std::array<double, 8> kGapBinEdges = {0.15, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0};
inline constexpr int kNumGapBins = static_cast<int>(kGapBinEdges.size()) + 1;

struct CorrectionStats {
    std::uint64_t corrections = 0;                // accepted (ScanStatus::kCorrected)
    std::uint64_t corrections_not_converged = 0;  // of those, applied without converging
    std::uint64_t rejections_total = 0;
    std::array<std::uint64_t, kNumRejectReasons> rejections{};
    // Last anchor: the last accepted correction, or the map's (re)initialisation, the moment
    // the state was last tied to the map. NaN before the first.
    double last_anchor_s = std::numeric_limits<double>::quiet_NaN();
    double last_interval_s = 0.0;  // T_k of the latest correction
    double longest_gap_s = 0.0;    // over intervals and gaps seen at rejected scans
    std::array<std::uint64_t, kNumGapBins> gap_histogram{};  // of T_k, one per correction
};

// The bookkeeping of accepted corrections (DESIGN.md §3 "Correction accounting").
class CorrectionAccounting {
  public:
    // Book one processed scan ending at stamp_s. Each returns the gap of that scan: T_k for a
    // correction or map initialisation, the current gap for a rejection (0 before the first
    // anchor), which is what scans.csv writes as gap_s.
    double on_correction(double stamp_s, bool converged) noexcept;
    double on_map_initialized(double stamp_s) noexcept;
    double on_rejection(double stamp_s, RejectReason reason) noexcept;
    // Time since the last anchor (0 before the first).
    double current_gap_s(double now_s) const noexcept;
    const CorrectionStats& stats() const noexcept { return stats_; }
    static int bin_of(double interval_s) noexcept;

  private:
    double close_interval(double stamp_s) noexcept;
    CorrectionStats stats_;
};

// Result of one divergence check: the first limit exceeded, in DivergenceReason order.
struct DivergenceVerdict {
    bool diverged = false;
    DivergenceReason reason = DivergenceReason::kNonFinite;
    double value = 0.0;
    double limit = 0.0;
};

// What the checks look at after a scan.
struct HealthSample {
    const NavState* state = nullptr;
    bool covariance_finite = true;
    bool covariance_pd = true;
    int low_point_scans = 0;      // consecutive scans below min_effective_points
    double innovation_nis = 0.0;  // 0 when the scan was no correction
};

DivergenceVerdict check_divergence(const HealthSample& s, const HealthConfig& c) noexcept;

// The snapshot a daemon publishes (DESIGN.md §4 health message) and replay writes.
struct HealthStatus {
    HealthLevel level = HealthLevel::kOk;
    std::uint32_t bits = 0;
    LayoutId layout = LayoutId::kOnline;
    int dim = 23;
    bool switched = false;
    std::uint64_t resets = 0;
    std::uint64_t switch_events = 0;
    double current_gap_s = 0.0;
    double longest_gap_s = 0.0;
    std::uint64_t corrections = 0;
    std::uint64_t rejections = 0;
};

// Level of a bitfield: ERROR for a reset or divergence bit, WARN for any warning, else OK.
HealthLevel level_of(std::uint32_t bits) noexcept;

// Largest standard deviation of a 2x2 tangent covariance, in degrees.
double sigma_deg_of(const Eigen::Matrix2d& p_gg) noexcept;

}  // namespace plumb::core
