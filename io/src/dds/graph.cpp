// The ROS 2 graph: what a ROS 2 participant tells others about itself beyond plain DDS
// discovery. Each participant publishes rmw_dds_common/msg/ParticipantEntitiesInfo on
// `ros_discovery_info` (its GUID, and per node the name, namespace and the GUIDs of the node's
// readers and writers), and each endpoint carries `typehash=RIHS01_...;` in its USER_DATA.
// Both as rmw_cyclonedds_cpp does them (ROS 2 Iron and later: 16-byte gids).
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "entity.hpp"
#include "plumb/io/ros2_type_hash.hpp"
#include "rmw_dds_common.h"

namespace plumb::io {

namespace dds_detail {

void set_type_hash_user_data(dds_qos_t* qos, const char* dds_type_name) {
    const std::string ros_type = ros2_type_from_dds(dds_type_name);
    if (ros_type.empty()) return;
    const auto hash = ros2_type_hash(ros_type);
    if (!hash) return;
    const std::string user_data = "typehash=" + *hash + ";";
    dds_qset_userdata(qos, user_data.data(), user_data.size());
}

}  // namespace dds_detail

namespace {

const char* const kGraphTopic = "ros_discovery_info";

rmw_dds_common_msg_dds__Gid_ to_gid(const dds_guid_t& guid) {
    rmw_dds_common_msg_dds__Gid_ g{};
    static_assert(sizeof(g.data) == sizeof(guid.v), "a gid is a 16-byte GUID");
    std::memcpy(g.data, guid.v, sizeof(g.data));
    return g;
}

bool same_guid(const dds_guid_t& a, const dds_guid_t& b) {
    return std::memcmp(a.v, b.v, sizeof(a.v)) == 0;
}

// Bounded strings are inline char arrays in the generated C struct.
template <std::size_t N>
void copy_bounded(const std::string& s, char (&out)[N]) {
    const std::size_t n = std::min(s.size(), N - 1);
    std::memcpy(out, s.data(), n);
    out[n] = '\0';
}

}  // namespace

Status DdsParticipant::Impl::start_graph() {
    const dds_entity_t t =
        dds_create_topic(handle, &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc,
                         kGraphTopic, nullptr, nullptr);
    if (t < 0) return Error{dds_detail::dds_error("creating the ros_discovery_info topic", t)};
    graph_topic = t;
    // What rmw uses: reliable, transient-local, keep last 1, so late joiners learn the graph.
    dds_qos_t* q = dds_detail::make_qos(DdsQos{true, true, 1});
    const dds_entity_t w = dds_create_writer(handle, graph_topic, q, nullptr);
    dds_delete_qos(q);
    if (w < 0) return Error{dds_detail::dds_error("creating the ros_discovery_info writer", w)};
    graph_writer = w;
    const std::lock_guard<std::mutex> lock(graph_mutex);
    publish_graph_locked();
    return Ok{};
}

void DdsParticipant::Impl::add_endpoint(dds_entity_t endpoint, bool is_reader) {
    if (!ros2_graph || graph_writer <= 0) return;
    dds_guid_t guid;
    if (dds_get_guid(endpoint, &guid) != DDS_RETCODE_OK) return;
    const std::lock_guard<std::mutex> lock(graph_mutex);
    (is_reader ? graph_readers : graph_writers).push_back(guid);
    publish_graph_locked();
}

void DdsParticipant::Impl::remove_endpoint(dds_entity_t endpoint, bool is_reader) {
    if (!ros2_graph || graph_writer <= 0) return;
    dds_guid_t guid;
    if (dds_get_guid(endpoint, &guid) != DDS_RETCODE_OK) return;
    const std::lock_guard<std::mutex> lock(graph_mutex);
    auto& list = is_reader ? graph_readers : graph_writers;
    list.erase(std::remove_if(list.begin(), list.end(),
                              [&](const dds_guid_t& g) { return same_guid(g, guid); }),
               list.end());
    publish_graph_locked();
}

void DdsParticipant::Impl::publish_graph_locked() {
    dds_guid_t pp_guid;
    if (dds_get_guid(handle, &pp_guid) != DDS_RETCODE_OK) return;
    std::vector<rmw_dds_common_msg_dds__Gid_> readers;
    std::vector<rmw_dds_common_msg_dds__Gid_> writers;
    for (const dds_guid_t& g : graph_readers) readers.push_back(to_gid(g));
    for (const dds_guid_t& g : graph_writers) writers.push_back(to_gid(g));
    rmw_dds_common_msg_dds__NodeEntitiesInfo_ node{};
    copy_bounded(node_namespace, node.node_namespace);
    copy_bounded(node_name, node.node_name);
    node.reader_gid_seq._length = node.reader_gid_seq._maximum =
        static_cast<std::uint32_t>(readers.size());
    node.reader_gid_seq._buffer = readers.data();
    node.writer_gid_seq._length = node.writer_gid_seq._maximum =
        static_cast<std::uint32_t>(writers.size());
    node.writer_gid_seq._buffer = writers.data();
    rmw_dds_common_msg_dds__ParticipantEntitiesInfo_ info{};
    info.gid = to_gid(pp_guid);
    info.node_entities_info_seq._length = info.node_entities_info_seq._maximum = 1;
    info.node_entities_info_seq._buffer = &node;
    // Borrowed buffers (_release false): Cyclone serialises them and frees nothing. A failed
    // write leaves the previous announcement in place; nothing else depends on it.
    (void)dds_write(graph_writer, &info);
}

}  // namespace plumb::io
