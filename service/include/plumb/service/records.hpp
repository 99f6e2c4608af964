// The fixed-capacity plain records that travel through the daemon's rings (DESIGN.md §5):
// reader threads fill ImuRecord / ScanRecord, the estimator thread fills OutputRecord, the
// publisher turns it into Odometry, Health and tf. Counters are atomics any thread may read.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "plumb/core/estimator.hpp"
#include "plumb/core/types.hpp"
#include "plumb/io/source.hpp"
#include "plumb/service/driver.hpp"

namespace plumb::service {

struct ImuRecord {
    core::ImuSample imu;
    std::int64_t arrival_ns = 0;  // steady clock when the reader received it
};

// A preprocessed scan (the reader thread runs io::Preprocessor, the allocating PCL step, so the
// estimator thread does not) with the facts replay records about it, and its stage times.
using ScanFacts = io::ScanPrepFacts;

struct ScanRecord {
    core::Scan scan;  // downsampled points, capacity reserved once (estimator.max_scan_points)
    ScanFacts facts;
};

// One processed scan's result: what Odometry, Health and tf need, copied out of the estimator
// on its thread so the publisher never touches the estimator. A heartbeat record carries no scan:
// it is the estimator's state and health between scans (a LiDAR or IMU outage), so Health keeps
// going out with the correction gap growing; sinks publish only health for it.
struct OutputRecord {
    bool heartbeat = false;
    bool has_cloud = false;  // a CloudRecord with this scan_index waits in the cloud ring
    core::UpdateResult result;
    double stamp_s = 0.0;  // scan end == state time
    Eigen::Vector3d pos_world_m = Eigen::Vector3d::Zero();
    Eigen::Quaterniond q_world_imu = Eigen::Quaterniond::Identity();
    Eigen::Vector3d vel_imu_mps = Eigen::Vector3d::Zero();    // body-frame linear velocity
    Eigen::Vector3d gyr_imu_radps = Eigen::Vector3d::Zero();  // bias-corrected angular rate
    Eigen::Vector3d vel_world_mps = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_gyr_radps = Eigen::Vector3d::Zero();
    Eigen::Vector3d bias_acc_mps2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d gravity_world_mps2 = Eigen::Vector3d::Zero();
    // Row-major 6x6, ROS order (x y z rot_x rot_y rot_z): P's p and theta blocks for the pose;
    // the body-frame velocity block and the gyro noise plus b_g block for the twist.
    std::array<double, 36> pose_cov{};
    std::array<double, 36> twist_cov{};
    core::LayoutId layout = core::LayoutId::kOnline;
    int dim = 0;
    double correction_gap_s = 0.0;  // since the last accepted correction
    double core_ms = 0.0;           // add_scan .. poll of this scan on the estimator thread
    double pre_ms = 0.0;
    std::size_t points_raw = 0;
    // Stage times on the steady clock (the latency breakdown): reader receipt of the raw cloud,
    // cloud decoded, preprocessed scan in its ring, scan handed to the estimator, IMU covering
    // the scan end handed in (the last event before the result), estimator finished.
    std::int64_t scan_arrival_ns = 0;
    std::int64_t scan_decoded_ns = 0;
    std::int64_t scan_queued_ns = 0;
    std::int64_t scan_popped_ns = 0;
    std::int64_t trigger_ns = 0;
    std::int64_t trigger_arrival_ns = 0;  // reader receipt of that last event
    std::int64_t done_ns = 0;
    std::uint64_t scan_index = 0;  // processed scans so far, from 1
    core::HealthStatus health;     // the monitor's status after this scan
};

// A registered scan for the cloud output (service.cloud_every_n): the estimator's last scan,
// deskewed to its end, placed in the world frame with the state after the scan. The points
// vector is reserved once (estimator.max_scan_points) so filling a slot allocates nothing.
struct CloudRecord {
    double stamp_s = 0.0;  // scan end
    std::uint64_t scan_index = 0;
    std::vector<Eigen::Vector3f> points_world_m;
};

// Counted drops and rejections, by stage. Every IMU sample the readers handed in ends up in
// exactly one of: imu_ring_full, or processed (then accepted / used for init / a rejection).
// The estimator side's counts are the driver's (DriverCounters).
struct PipelineCounters : DriverCounters {
    // Reader side.
    std::atomic<std::uint64_t> imu_in{0};
    std::atomic<std::uint64_t> imu_ring_full{0};  // an error: published and logged
    std::atomic<std::uint64_t> scan_in{0};
    std::atomic<std::uint64_t> scan_ring_full{0};  // dropped whole
    std::atomic<std::uint64_t> scan_oversized{0};  // more raw points than the buffers hold
    // Bad input the inputs refused before the rings (decoders, ordering checks, malformed wire
    // samples, bad CAN frames), counted forward by each input as it refuses it.
    std::atomic<std::uint64_t> input_imu_rejected{0};
    std::atomic<std::uint64_t> input_scans_rejected{0};
    std::atomic<std::uint64_t> input_points_nonfinite{0};  // removed from delivered clouds
    // DDS Security: remote participants refused (authentication or permissions), counted by
    // the DDS edge from Cyclone's reports and its discovery watch.
    std::atomic<std::uint64_t> peers_refused{0};
    // Estimator side, beyond the driver's.
    std::atomic<std::uint64_t> scan_late{0};  // ended long before the processed IMU; dropped whole
    std::atomic<std::uint64_t> output_ring_full{0};  // a result the publisher never saw
    std::atomic<std::uint64_t> log_ring_full{0};
    std::atomic<std::uint64_t> cloud_ring_full{0};  // a registered cloud skipped (not an error)
    // Publisher side.
    std::atomic<std::uint64_t> published{0};
    std::atomic<std::uint64_t> clouds_published{0};
};

}  // namespace plumb::service
