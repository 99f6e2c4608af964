// The QoS of each plumb topic (DESIGN.md §8: inputs match ROS 2 sensor-data publishers) and
// their translation into Cyclone QoS objects. Input readers are best effort unless the config
// asks for reliable ones; writers of input topics (plumb play, the demo rig) are always reliable,
// which matches readers of both kinds.
#include <algorithm>
#include <cstdint>

#include "entity.hpp"

namespace plumb::io {

DdsQos dds_imu_qos(const DdsConfig& cfg) { return {!cfg.input_best_effort, false, cfg.imu_depth}; }
DdsQos dds_cloud_qos(const DdsConfig& cfg) {
    return {!cfg.input_best_effort, false, cfg.cloud_depth};
}
DdsQos dds_imu_writer_qos(const DdsConfig& cfg) { return {true, false, cfg.imu_depth}; }
DdsQos dds_cloud_writer_qos(const DdsConfig& cfg) { return {true, false, cfg.cloud_depth}; }
DdsQos dds_odom_qos(const DdsConfig& cfg) { return {true, false, cfg.odom_depth}; }
DdsQos dds_tf_qos(const DdsConfig& cfg) { return {true, false, cfg.tf_depth}; }
DdsQos dds_health_qos(const DdsConfig& cfg) { return {true, true, cfg.health_depth}; }
DdsQos dds_registered_cloud_qos(const DdsConfig& cfg) { return {true, false, cfg.cloud_depth}; }

namespace dds_detail {

dds_qos_t* make_qos(const DdsQos& q) {
    dds_qos_t* qos = dds_create_qos();
    // max_blocking_time bounds how long a reliable write waits for acknowledgements.
    dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         DDS_SECS(1));
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST,
                     static_cast<int32_t>(std::min<std::size_t>(q.depth, INT32_MAX)));
    dds_qset_durability(
        qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    // Plain CDR, what ROS 2 (rmw_cyclonedds, rmw_fastrtps) writes and reads. Readers accept
    // nothing else: a writer offering only XCDR2 does not match (Cyclone 0.10.2's XCDR2 path
    // reads past a sample given crafted bytes: tests/fuzz/regressions/dds/).
    const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(qos, 1, &xcdr1);
    return qos;
}

}  // namespace dds_detail
}  // namespace plumb::io
