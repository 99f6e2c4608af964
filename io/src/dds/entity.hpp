// Internal to plumb_io_dds: the participant's state and the Cyclone entity helpers that the
// participant, the readers, the writers and dds_serialize share. Not an installed header.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/io/dds.hpp"

namespace plumb::io {
namespace dds_detail {

std::string dds_error(const char* what, dds_return_t rc);

// Each participant holds its domain once (domain.cpp): the last one out deletes it.
Status acquire_domain(int domain_id, const std::string& config_xml);
// The same for a domain created from Cyclone XML text (not a file); `name` stands for it in
// the registry and in errors.
Status acquire_domain_from_text(int domain_id, const std::string& name, const std::string& xml);
void release_domain(int domain_id);
// Keeps the remote participants `participant` discovers (names, GUIDs) for the log sink's
// TypeInformation warning (domain.cpp).
void watch_remote_participants(dds_entity_t participant);

// Cyclone QoS for `q` (qos.cpp); the caller deletes it with dds_delete_qos.
dds_qos_t* make_qos(const DdsQos& q);

// Participant QoS with the DDS Security properties of cfg.security_enclave (security.cpp);
// nullptr when security is off. The caller deletes it with dds_delete_qos.
dds_qos_t* make_participant_qos(const DdsConfig& cfg);
// A Cyclone warning or error line for the DDS Security refusal record (security.cpp); plumb's
// log sink (domain.cpp) calls it for every one.
void note_security_log_line(const char* text, std::size_t size);
// `typehash=RIHS01_<hex>;` in the USER_DATA of `qos`, for the ROS 2 type behind a DDS type name
// like "sensor_msgs::msg::dds_::Imu_" (graph.cpp); nothing for a type without a description.
void set_type_hash_user_data(dds_qos_t* qos, const char* dds_type_name);

Expected<dds_entity_t> make_topic(dds_entity_t participant, const dds_topic_descriptor_t* desc,
                                  const std::string& topic);
std::string topic_type_name(dds_entity_t topic);

template <class Pred>
bool poll_until(double timeout_s, Pred pred) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!pred()) {
        if (std::chrono::steady_clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

}  // namespace dds_detail

struct DdsParticipant::Impl {
    int domain_id = 0;
    dds_entity_t handle = 0;

    // The ROS 2 graph (graph.cpp): with ros2_graph, the participant announces one node with
    // these readers and writers on ros_discovery_info, republished on every change.
    bool ros2_graph = false;
    std::string node_name;
    std::string node_namespace;
    dds_entity_t graph_topic = 0;
    dds_entity_t graph_writer = 0;
    std::mutex graph_mutex;
    std::vector<dds_guid_t> graph_readers;
    std::vector<dds_guid_t> graph_writers;

    // Creates the ros_discovery_info writer and announces the (so far empty) node.
    Status start_graph();
    // Endpoints joining and leaving the node; no-ops without ros2_graph.
    void add_endpoint(dds_entity_t endpoint, bool is_reader);
    void remove_endpoint(dds_entity_t endpoint, bool is_reader);

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (handle > 0) dds_delete(handle);
        dds_detail::release_domain(domain_id);
    }

  private:
    void publish_graph_locked();
};

}  // namespace plumb::io
