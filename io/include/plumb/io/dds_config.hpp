// Configuration of the DDS adapters (DESIGN.md §4): domain, topic names, frames, QoS depths.
// Loaded from the config's `dds` section. Topic and type names follow ROS 2's rmw_cyclonedds
// mapping (io/src/dds/README.md), so ROS 2 nodes interoperate without ROS.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include "plumb/io/expected.hpp"

namespace plumb::io {

struct DdsConfig {
    int domain_id = 0;       // DDS domain (ROS_DOMAIN_ID), 0..232
    std::string config_xml;  // Cyclone DDS XML file; "": CYCLONEDDS_URI or Cyclone's defaults

    // Input topics; "": "rt" + common.lid_topic / common.imu_topic, ROS 2's name for the topic
    // the bag records (/velodyne_points -> rt/velodyne_points).
    std::string lidar_topic;
    std::string imu_topic;
    // Output topics.
    std::string odom_topic = "rt/plumb/odom";
    std::string health_topic = "rt/plumb/health";
    std::string tf_topic = "rt/tf";
    std::string cloud_topic = "rt/plumb/cloud_registered";

    // Frames: the odometry's header.frame_id and tf parent, and its child_frame_id (the IMU body
    // whose pose the estimator tracks).
    std::string world_frame = "odom";
    std::string body_frame = "imu_link";

    // QoS (io/src/dds/README.md). Input readers are best effort by default, so stock ROS 2
    // drivers (SensorDataQoS, best effort) match as well as reliable writers; false makes them
    // reliable: nothing lost that a repair could bring back, but best-effort writers no longer
    // match (the tests that compare trajectories with replay use that over loopback).
    bool input_best_effort = true;
    std::size_t imu_depth = 1000;  // keep-last samples: 1 s at 1 kHz, so bursts lose nothing
    std::size_t cloud_depth = 4;   // keep-last clouds; a stale scan is worth less than a new one
    std::size_t odom_depth = 100;  // keep-last poses
    std::size_t tf_depth = 100;    // keep-last transforms
    std::size_t health_depth = 1;  // transient-local: a late subscriber gets the last state

    // DDS Security: an SROS2 enclave directory (identity_ca.cert.pem, cert.pem, key.pem,
    // permissions_ca.cert.pem, governance.p7s, permissions.p7s); "": security off.
    std::string security_enclave;

    // Liveliness: peers drop this participant this long after its last message (a crash, a
    // cable pulled); a clean exit says goodbye at once. Cyclone's own default is 10 s.
    double lease_duration_s = 3.0;

    // The ROS 2 graph (io/src/dds/README.md): announce the participant as ROS 2 node
    // node_namespace/node_name on ros_discovery_info and put `typehash=RIHS01_...;` in each
    // endpoint's USER_DATA, so ROS 2 tools list the node and check its types.
    bool ros2_graph = true;
    std::string node_name = "plumbd";
    std::string node_namespace = "/";

    // Outputs the daemon publishes (the registered cloud's rate is service.cloud_every_n).
    bool publish_odom = true;
    bool publish_health = true;
    bool publish_tf = true;
};

// The files of an SROS2 enclave directory, as `dds.security.enclave` / `--enclave` name it.
extern const std::array<const char*, 6> kDdsEnclaveFiles;
// Ok when `dir` is a directory holding every enclave file, each readable and not empty;
// otherwise "PATH: error: what is wrong".
Status check_dds_enclave(const std::string& dir);

}  // namespace plumb::io
