// Point clouds on the wire: PointCloud2 both ways, the registered cloud out (as a PointCloud2) and
// Livox CustomMsg both ways.
#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include "plumb/io/decode.hpp"
#include "wire.hpp"

namespace plumb::io::dds_detail {

void pointfields_to_wire(const std::vector<PointField>& fields,
                         std::vector<sensor_msgs_msg_dds__PointField_>* out) {
    out->resize(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
        (*out)[i].name = wire_str(fields[i].name);
        (*out)[i].offset = fields[i].offset;
        (*out)[i].datatype = fields[i].datatype;
        (*out)[i].count = fields[i].count;
    }
}

Status Wire<PointCloud2Msg>::to_wire(const PointCloud2Msg& m, Type* w, Scratch* s) {
    const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
    if (!h) return h;
    w->height = m.height;
    w->width = m.width;
    pointfields_to_wire(m.fields, &s->fields);
    if (!borrow_seq(&w->fields, s->fields.data(), s->fields.size())) {
        return too_long("PointCloud2 fields", m.fields.size());
    }
    w->is_bigendian = m.is_bigendian;
    w->point_step = m.point_step;
    w->row_step = m.row_step;
    if (!borrow_seq(&w->data, const_cast<std::uint8_t*>(m.data.data()), m.data.size())) {
        return too_long("PointCloud2 data", m.data.size());
    }
    w->is_dense = m.is_dense;
    return Ok{};
}

bool Wire<PointCloud2Msg>::from_wire(const Type& w, const DdsReaderLimits& limits,
                                     PointCloud2Msg* out, Rejection* r) {
    const std::uint64_t points = static_cast<std::uint64_t>(w.width) * w.height;
    if (limits.max_points > 0 && points > limits.max_points) {
        r->reason = kCloudOverCapacity;
        r->detail = std::to_string(w.width) + " x " + std::to_string(w.height) +
                    " points, capacity " + std::to_string(limits.max_points);
        return false;
    }
    if (points > 0 && w.point_step == 0) {
        r->reason = kCloudBadPointStep;
        r->detail = std::to_string(points) + " points with point_step 0";
        return false;
    }
    // data must hold width * height * point_step bytes; divide rather than multiply, which
    // could overflow 64 bits on a hostile header.
    if (points > 0 && w.data._length / w.point_step < points) {
        r->reason = kCloudBadDataSize;
        r->detail = std::to_string(w.data._length) + " data bytes for " + std::to_string(w.width) +
                    " x " + std::to_string(w.height) + " points of " +
                    std::to_string(w.point_step) + " bytes";
        return false;
    }
    header_from_wire(w.header, &out->header);
    out->height = w.height;
    out->width = w.width;
    out->fields.resize(w.fields._length);
    for (std::uint32_t i = 0; i < w.fields._length; ++i) {
        const sensor_msgs_msg_dds__PointField_& f = w.fields._buffer[i];
        PointField& o = out->fields[i];
        o.name.assign(c_str(f.name));
        o.offset = f.offset;
        o.datatype = f.datatype;
        o.count = f.count;
    }
    out->is_bigendian = w.is_bigendian;
    out->point_step = w.point_step;
    out->row_step = w.row_step;
    if (w.data._length > 0) {
        out->data.assign(w.data._buffer, w.data._buffer + w.data._length);
    } else {
        out->data.clear();
    }
    out->is_dense = w.is_dense;
    return true;
}

Status Wire<RegisteredCloudSample>::to_wire(const RegisteredCloudSample& m, Type* w, Scratch* s) {
    const std::size_t n = m.points_m.size();
    if (!m.intensity.empty() && m.intensity.size() != n) {
        return Error{"registered cloud has " + std::to_string(n) + " points but " +
                     std::to_string(m.intensity.size()) + " intensities"};
    }
    const std::uint32_t n_fields = m.intensity.empty() ? 3 : 4;
    const std::uint32_t step = 4 * n_fields;
    if (n > std::numeric_limits<std::uint32_t>::max() / kMaxPointStep) {
        return too_long("registered cloud", n);
    }
    const Status h = header_to_wire(m.stamp_ns, m.frame_id, &w->header);
    if (!h) return h;
    for (std::uint32_t i = 0; i < n_fields; ++i) {
        s->fields[i].name = wire_str(s->names[i]);
        s->fields[i].offset = 4 * i;
        s->fields[i].datatype = static_cast<std::uint8_t>(PointFieldType::kFloat32);
        s->fields[i].count = 1;
    }
    s->data.resize(n * step);
    bool dense = true;
    for (std::size_t i = 0; i < n; ++i) {
        const float v[4] = {m.points_m[i].x(), m.points_m[i].y(), m.points_m[i].z(),
                            m.intensity.empty() ? 0.0F : m.intensity[i]};
        dense = dense && m.points_m[i].allFinite();
        std::memcpy(s->data.data() + i * step, v, step);
    }
    w->height = 1;
    w->width = static_cast<std::uint32_t>(n);
    borrow_seq(&w->fields, s->fields, n_fields);
    w->is_bigendian = false;
    w->point_step = step;
    w->row_step = static_cast<std::uint32_t>(n * step);
    borrow_seq(&w->data, s->data.data(), s->data.size());
    w->is_dense = dense;
    return Ok{};
}

Status Wire<LivoxCustomMsg>::to_wire(const LivoxCustomMsg& m, Type* w, Scratch* s) {
    const Status h = header_to_wire(m.header.stamp_ns, m.header.frame_id, &w->header);
    if (!h) return h;
    w->timebase = m.timebase_ns;
    w->point_num = m.point_num;
    w->lidar_id = m.lidar_id;
    std::copy(m.rsvd.begin(), m.rsvd.end(), w->rsvd);
    s->points.resize(m.points.size());
    for (std::size_t i = 0; i < m.points.size(); ++i) {
        const LivoxPoint& p = m.points[i];
        s->points[i] = {p.offset_time_ns, p.x_m, p.y_m, p.z_m, p.reflectivity, p.tag, p.line};
    }
    if (!borrow_seq(&w->points, s->points.data(), s->points.size())) {
        return too_long("CustomMsg points", m.points.size());
    }
    return Ok{};
}

bool Wire<LivoxCustomMsg>::from_wire(const Type& w, const DdsReaderLimits& limits,
                                     LivoxCustomMsg* out, Rejection* r) {
    if (limits.max_points > 0 && w.points._length > limits.max_points) {
        r->reason = kCloudOverCapacity;
        r->detail = std::to_string(w.points._length) + " points, capacity " +
                    std::to_string(limits.max_points);
        return false;
    }
    // point_num disagreeing with the points is decode_livox's to count (it is non-fatal).
    header_from_wire(w.header, &out->header);
    out->timebase_ns = w.timebase;
    out->point_num = w.point_num;
    out->lidar_id = w.lidar_id;
    std::copy(w.rsvd, w.rsvd + 3, out->rsvd.begin());
    out->points.resize(w.points._length);
    for (std::uint32_t i = 0; i < w.points._length; ++i) {
        const livox_ros_driver2_msg_dds__CustomPoint_& p = w.points._buffer[i];
        out->points[i] = {p.offset_time, p.x, p.y, p.z, p.reflectivity, p.tag, p.line};
    }
    return true;
}

}  // namespace plumb::io::dds_detail
