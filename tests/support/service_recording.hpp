// The synthetic rig's recording for the daemon's pipeline tests: a rig config, IMU and scans
// in bag order, and a feeder that pushes them into a Pipeline as fast as its rings take them.
#pragma once

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "core/synthetic_rig.hpp"
#include "plumb/io/config.hpp"
#include "plumb/service/pipeline.hpp"

namespace plumb::test_support {

using core::testing::SyntheticRig;

inline constexpr double kEpoch = 1.7e9;

inline io::PlumbConfig rig_config() {
    const SyntheticRig rig(42);
    io::PlumbConfig c;
    c.estimator.R_imu_lidar = rig.R_imu_lidar;
    c.estimator.t_imu_lidar_m = rig.t_imu_lidar;
    c.estimator.max_scan_points = 8000;
    c.estimator.map.capacity_voxels = 40000;
    c.estimator.init.window_s = 1.0;
    c.preprocess.point_filter_num = 1;
    c.preprocess.filter_size_surf_m = 0.3;
    c.service.imu_ring_capacity = 4096;
    c.service.scan_ring_capacity = 4;
    c.service.output_ring_capacity = 64;
    c.service.max_scan_points = 8000;
    return c;
}

// One recording in bag order: every IMU sample stamped at or before a scan's end precedes it.
struct Recording {
    struct Event {
        bool is_scan;
        std::size_t index;
    };
    std::vector<core::ImuSample> imu;
    std::vector<core::Scan> scans;
    std::vector<Event> order;
};

inline Recording make_recording(double duration_s) {
    SyntheticRig imu_rig(42);
    SyntheticRig scan_rig(43);
    Recording r;
    const int n_scans = static_cast<int>(duration_s * 10.0);
    for (int k = 0; k < n_scans; ++k) {
        r.scans.push_back(scan_rig.scan(0.1 * k));
        r.scans.back().start_stamp_s += kEpoch;
    }
    for (int i = 0; i <= static_cast<int>(duration_s * 200.0) + 40; ++i) {
        r.imu.push_back(imu_rig.imu(0.005 * i));
        r.imu.back().stamp_s += kEpoch;
    }
    std::size_t next_imu = 0;
    for (std::size_t k = 0; k < r.scans.size(); ++k) {
        while (next_imu < r.imu.size() && r.imu[next_imu].stamp_s <= r.scans[k].end_stamp_s()) {
            r.order.push_back({false, next_imu++});
        }
        r.order.push_back({true, k});
    }
    while (next_imu < r.imu.size()) r.order.push_back({false, next_imu++});
    return r;
}

struct Pose {
    double stamp_s;
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    core::ScanStatus status;
};

// Feeds the recording as fast as the rings take it, waiting (not dropping) when they are full.
inline void feed(service::Pipeline& p, const Recording& rec) {
    for (const auto& e : rec.order) {
        if (e.is_scan) {
            while (p.scan_queued() >= p.scan_capacity()) std::this_thread::yield();
            ASSERT_TRUE(p.push_scan(rec.scans[e.index]));
        } else {
            while (p.imu_queued() >= 4000) std::this_thread::yield();
            ASSERT_TRUE(p.push_imu(rec.imu[e.index]));
        }
    }
}

// Starts `p`, feeds the whole recording, lets the pipeline drain and stops it.
inline void run_through(service::Pipeline& p, const Recording& rec) {
    EXPECT_TRUE(p.start().empty());
    feed(p, rec);
    p.close_input();
    EXPECT_TRUE(p.wait_finished(60.0));
    p.stop();
}

}  // namespace plumb::test_support
