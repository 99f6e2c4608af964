// The one interface for sensor input, live or recorded (DESIGN.md §0). Replay reads a bag
// through it; the daemon feeds DDS or CAN input through it; stream modifiers wrap it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <string>

#include "plumb/core/types.hpp"
#include "plumb/io/diagnostics.hpp"

namespace plumb::io {

enum class EventKind { kImu, kScan, kGroundTruth };

struct GroundTruthPose {
    double stamp_s = 0.0;
    Eigen::Vector3d pos_world_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
};

// What a preprocessing stage upstream of the consumer did to one scan (PreprocessSource, so
// that replay preprocesses on its reading thread, not on the estimator's; the daemon's readers),
// and, for live input, when the scan passed each stage (steady clock ns; 0 for recordings).
struct ScanPrepFacts {
    std::size_t points_raw = 0;        // points of the decoded scan
    std::size_t points_nonfinite = 0;  // removed as not finite
    double pre_ms = 0.0;               // wall time of the preprocessing
    std::int64_t arrival_ns = 0;       // the reader received the raw cloud (before decoding)
    std::int64_t decoded_ns = 0;       // the reader had decoded it into points
    std::int64_t queued_ns = 0;        // the preprocessed scan entered its ring
    std::int64_t popped_ns = 0;        // the estimator thread took it
};

// One input event. `scan` is a buffer the source refills in place (its capacity is reused),
// so a consumer that copies what it needs before the next call allocates nothing per scan.
struct SourceEvent {
    EventKind kind = EventKind::kImu;
    core::ImuSample imu;  // kImu (acc in the unit the sensor sent; see the core)
    Eigen::Quaterniond imu_orientation = Eigen::Quaterniond::Identity();
    bool imu_orientation_valid = false;
    core::Scan scan;  // kScan: decoded points with per-point time offsets
    // kScan: true when `scan` was already preprocessed (downsampled, time-ordered) upstream;
    // `scan_prep` then says what that did. Only PreprocessSource sets it (on every scan it
    // passes); sources that decode leave it as it is.
    bool scan_preprocessed = false;
    ScanPrepFacts scan_prep;
    GroundTruthPose ground_truth;  // kGroundTruth
    // Live input: steady clock ns at which the reader received this event (0 for recordings).
    std::int64_t arrival_ns = 0;
};

class Source {
  public:
    virtual ~Source() = default;
    // Fills the next event in arrival (recorded) order; false at the end of the stream.
    // Bad messages are skipped, counted in diagnostics() and never reach the caller.
    virtual bool next(SourceEvent* event) = 0;
    virtual const Diagnostics& diagnostics() const = 0;
    // A short description for logs and the manifest (file name, topics).
    virtual std::string describe() const = 0;
};

}  // namespace plumb::io
