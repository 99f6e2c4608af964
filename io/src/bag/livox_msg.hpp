// Internal to plumb_io_bag: ROS traits and serializer for plumb's LivoxCustomMsg, the wire format
// of livox_ros_driver/CustomMsg, so FAST-LIO2's livox input subscribes to bags written here.
// livox_ros_driver has no Debian package: its message is read and written from raw bytes.
#pragma once

#include <ros/serialization.h>

#include <cstdint>
#include <string>

#include "plumb/io/bag.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io::bag_detail {

// The stored message definition, with its dependencies (livox_msg.cpp).
const std::string& livox_definition();

// Bytes of one CustomPoint on the wire: offset_time, x, y, z, reflectivity, tag, line.
constexpr std::uint32_t kLivoxPointBytes = 4 + 3 * 4 + 3;

}  // namespace plumb::io::bag_detail

// ROS traits and serializer for plumb's LivoxCustomMsg: the wire format of
// livox_ros_driver/CustomMsg, so FAST-LIO2's livox input subscribes to bags written here.
namespace ros {
namespace message_traits {
template <>
struct IsMessage<plumb::io::LivoxCustomMsg> : TrueType {};
template <>
struct HasHeader<plumb::io::LivoxCustomMsg> : TrueType {};
template <>
struct MD5Sum<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::kLivoxCustomMd5; }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
template <>
struct DataType<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::kLivoxCustomType; }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
template <>
struct Definition<plumb::io::LivoxCustomMsg> {
    static const char* value() { return plumb::io::bag_detail::livox_definition().c_str(); }
    static const char* value(const plumb::io::LivoxCustomMsg&) { return value(); }
};
}  // namespace message_traits

namespace serialization {
template <>
struct Serializer<plumb::io::LivoxCustomMsg> {
    // Writing and reading walk the same fields in wire order: an OStream's next() takes them
    // const, an IStream's fills them. `Msg` and `Point` are const when writing.
    template <typename Stream, typename Msg>
    static void next_fields(Stream& stream, Msg& m) {  // between the header and the points
        stream.next(m.timebase_ns);
        stream.next(m.point_num);
        stream.next(m.lidar_id);
        for (auto& b : m.rsvd) stream.next(b);  // fixed-size array: no length
    }
    template <typename Stream, typename Point>
    static void next_point(Stream& stream, Point& p) {
        stream.next(p.offset_time_ns);
        stream.next(p.x_m);
        stream.next(p.y_m);
        stream.next(p.z_m);
        stream.next(p.reflectivity);
        stream.next(p.tag);
        stream.next(p.line);
    }

    template <typename Stream>
    static void write(Stream& stream, const plumb::io::LivoxCustomMsg& m) {
        stream.next(m.header.seq);
        stream.next(static_cast<std::uint32_t>(m.header.stamp_ns / 1000000000));
        stream.next(static_cast<std::uint32_t>(m.header.stamp_ns % 1000000000));
        stream.next(m.header.frame_id);
        next_fields(stream, m);
        stream.next(static_cast<std::uint32_t>(m.points.size()));
        for (const auto& p : m.points) next_point(stream, p);
    }

    template <typename Stream>
    static void read(Stream& stream, plumb::io::LivoxCustomMsg& m) {
        std::uint32_t sec = 0;
        std::uint32_t nsec = 0;
        stream.next(m.header.seq);
        stream.next(sec);
        stream.next(nsec);
        m.header.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
        stream.next(m.header.frame_id);
        next_fields(stream, m);
        std::uint32_t n = 0;
        stream.next(n);
        // Check the claimed length against the bytes left before allocating for it.
        if (static_cast<std::uint64_t>(n) * plumb::io::bag_detail::kLivoxPointBytes >
            stream.getLength()) {
            throwStreamOverrun();
        }
        m.points.resize(n);
        for (auto& p : m.points) next_point(stream, p);
    }

    static std::uint32_t serializedLength(const plumb::io::LivoxCustomMsg& m) {
        return 4 + 8 + 4 + static_cast<std::uint32_t>(m.header.frame_id.size()) + 8 + 4 + 1 + 3 +
               4 +
               static_cast<std::uint32_t>(m.points.size()) *
                   plumb::io::bag_detail::kLivoxPointBytes;
    }
};
}  // namespace serialization
}  // namespace ros
