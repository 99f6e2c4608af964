// Internal to plumb_io_dds: the participant's state and the Cyclone entity helpers that the
// participant, the readers, the writers and dds_serialize share. Not an installed header.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "plumb/io/dds.hpp"

namespace plumb::io {
namespace dds_detail {

std::string dds_error(const char* what, dds_return_t rc);

// Each participant holds its domain once (domain.cpp): the last one out deletes it.
Status acquire_domain(int domain_id, const std::string& config_xml);
void release_domain(int domain_id);

// Cyclone QoS for `q` (qos.cpp); the caller deletes it with dds_delete_qos.
dds_qos_t* make_qos(const DdsQos& q, bool for_writer);

// Participant QoS with the DDS Security properties of cfg.security_enclave (security.cpp);
// nullptr when security is off. The caller deletes it with dds_delete_qos.
dds_qos_t* make_participant_qos(const DdsConfig& cfg);
// Routes Cyclone's log through plumb's sink (stderr, plus the refusal record); once per process.
void install_security_log_sink();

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
    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (handle > 0) dds_delete(handle);
        dds_detail::release_domain(domain_id);
    }
};

}  // namespace plumb::io
