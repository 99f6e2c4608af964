// DdsParticipant and the Cyclone entity helpers every endpoint uses.
#include <string>
#include <utility>

#include "entity.hpp"

namespace plumb::io {

const char* const kDdsPointCloud2TypeName = "sensor_msgs::msg::dds_::PointCloud2_";
const char* const kDdsImuTypeName = "sensor_msgs::msg::dds_::Imu_";
const char* const kDdsLivoxCustomTypeName = "livox_ros_driver2::msg::dds_::CustomMsg_";
const char* const kDdsOdometryTypeName = "nav_msgs::msg::dds_::Odometry_";
const char* const kDdsTfMessageTypeName = "tf2_msgs::msg::dds_::TFMessage_";
const char* const kDdsHealthTypeName = "plumb_msgs::msg::dds_::Health_";

namespace dds_detail {

std::string dds_error(const char* what, dds_return_t rc) {
    return std::string(what) + ": " + dds_strretcode(rc);
}

Expected<dds_entity_t> make_topic(dds_entity_t participant, const dds_topic_descriptor_t* desc,
                                  const std::string& topic) {
    if (topic.empty()) return Error{"DDS topic name is empty"};
    const dds_entity_t t = dds_create_topic(participant, desc, topic.c_str(), nullptr, nullptr);
    if (t < 0) {
        return Error{dds_error(
            ("creating DDS topic \"" + topic + "\" of type " + desc->m_typename).c_str(), t)};
    }
    return t;
}

std::string topic_type_name(dds_entity_t topic) {
    char name[256] = {};
    if (dds_get_type_name(topic, name, sizeof(name)) < 0) return {};
    return name;
}

}  // namespace dds_detail

using dds_detail::acquire_domain;
using dds_detail::dds_error;
using dds_detail::release_domain;

Expected<DdsParticipant> DdsParticipant::create(const DdsConfig& cfg) {
    const bool secured = !cfg.security_enclave.empty();
    if (secured) {
        const Status files = check_dds_enclave(cfg.security_enclave);
        if (!files) return Error{files.error()};
    }
    const Status domain = acquire_domain(cfg.domain_id, cfg.config_xml);
    if (!domain) return Error{domain.error()};
    // The participant's lease (SPDP): how long peers keep it after its last message; with an
    // enclave, also the DDS Security properties.
    dds_qos_t* qos = dds_detail::make_participant_qos(cfg);
    if (qos == nullptr) qos = dds_create_qos();
    dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC,
                        static_cast<dds_duration_t>(cfg.lease_duration_s * 1e9));
    const dds_entity_t pp =
        dds_create_participant(static_cast<dds_domainid_t>(cfg.domain_id), qos, nullptr);
    dds_delete_qos(qos);
    if (pp < 0) {
        release_domain(cfg.domain_id);
        std::string what = "creating a DDS participant in domain " + std::to_string(cfg.domain_id);
        if (secured) {
            what += " with the DDS Security enclave " + cfg.security_enclave +
                    " (Cyclone refused its credentials: its log above says why)";
        }
        return Error{dds_error(what.c_str(), pp)};
    }
    auto impl = std::make_shared<Impl>();
    impl->domain_id = cfg.domain_id;
    impl->handle = pp;
    dds_detail::watch_remote_participants(pp);
    if (cfg.ros2_graph) {
        impl->ros2_graph = true;
        impl->node_name = cfg.node_name;
        impl->node_namespace = cfg.node_namespace;
        const Status graph = impl->start_graph();
        if (!graph) return Error{graph.error()};
    }
    return DdsParticipant(std::move(impl));
}

namespace {

// The private domain's Cyclone config. Only the loopback interface; no multicast and no peers,
// so SPDP has no destination and nothing is announced; no participant index, so no well-known
// port is bound. Cyclone's log: warnings and errors, through the sink set in acquire_domain.
constexpr const char* kPrivateDomainXml =
    "<CycloneDDS><Domain Id=\"any\">"
    "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>none</ParticipantIndex><Peers/></Discovery>"
    "<Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>"
    "</Domain></CycloneDDS>";
constexpr const char* kPrivateDomainName = "the built-in loopback-only codec config";

}  // namespace

Expected<DdsParticipant> DdsParticipant::create_private() {
    const int id = kPrivateDdsDomainId;
    const Status domain =
        dds_detail::acquire_domain_from_text(id, kPrivateDomainName, kPrivateDomainXml);
    if (!domain) return Error{domain.error()};
    const dds_entity_t pp =
        dds_create_participant(static_cast<dds_domainid_t>(id), nullptr, nullptr);
    if (pp < 0) {
        release_domain(id);
        return Error{dds_error(
            ("creating the private DDS participant (domain " + std::to_string(id) + ")").c_str(),
            pp)};
    }
    auto impl = std::make_shared<Impl>();
    impl->domain_id = id;
    impl->handle = pp;
    return DdsParticipant(std::move(impl));
}

DdsParticipant::DdsParticipant(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsParticipant::DdsParticipant(DdsParticipant&&) noexcept = default;
DdsParticipant& DdsParticipant::operator=(DdsParticipant&&) noexcept = default;
DdsParticipant::~DdsParticipant() = default;
int DdsParticipant::domain_id() const { return impl_ ? impl_->domain_id : -1; }

}  // namespace plumb::io
