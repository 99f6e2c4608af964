// Builds a PointCloud2 in any field layout, for decoder tests of layouts plumb has no encoder
// for (drivers with unusual time fields). Fields are packed in the order given, each at the
// next offset; value(i, name) gives field `name` of point i, stored in the field's type.
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "plumb/io/messages.hpp"

namespace plumb::test {

struct FieldSpec {
    std::string name;
    io::PointFieldType type;
};

inline std::uint32_t field_size(io::PointFieldType type) {
    switch (type) {
        case io::PointFieldType::kInt8:
        case io::PointFieldType::kUint8:
            return 1;
        case io::PointFieldType::kInt16:
        case io::PointFieldType::kUint16:
            return 2;
        case io::PointFieldType::kInt32:
        case io::PointFieldType::kUint32:
        case io::PointFieldType::kFloat32:
            return 4;
        case io::PointFieldType::kFloat64:
            return 8;
    }
    return 0;
}

template <class T>
void put(std::uint8_t* p, double v) {
    const T t = static_cast<T>(v);
    std::memcpy(p, &t, sizeof(T));
}

inline void store_as(std::uint8_t* p, io::PointFieldType type, double v) {
    switch (type) {
        case io::PointFieldType::kInt8:
            return put<std::int8_t>(p, v);
        case io::PointFieldType::kUint8:
            return put<std::uint8_t>(p, v);
        case io::PointFieldType::kInt16:
            return put<std::int16_t>(p, v);
        case io::PointFieldType::kUint16:
            return put<std::uint16_t>(p, v);
        case io::PointFieldType::kInt32:
            return put<std::int32_t>(p, v);
        case io::PointFieldType::kUint32:
            return put<std::uint32_t>(p, v);
        case io::PointFieldType::kFloat32:
            return put<float>(p, v);
        case io::PointFieldType::kFloat64:
            return put<double>(p, v);
    }
}

inline io::PointCloud2Msg build_cloud(
    const io::Header& header, const std::vector<FieldSpec>& specs, std::size_t points,
    const std::function<double(std::size_t, const std::string&)>& value) {
    io::PointCloud2Msg msg;
    msg.header = header;
    std::uint32_t offset = 0;
    for (const auto& s : specs) {
        msg.fields.push_back({s.name, offset, static_cast<std::uint8_t>(s.type), 1});
        offset += field_size(s.type);
    }
    msg.point_step = offset;
    msg.width = static_cast<std::uint32_t>(points);
    msg.height = 1;
    msg.row_step = msg.point_step * msg.width;
    msg.is_dense = true;
    msg.data.assign(msg.row_step, 0);
    for (std::size_t i = 0; i < points; ++i) {
        std::uint8_t* p = msg.data.data() + i * msg.point_step;
        for (std::size_t f = 0; f < specs.size(); ++f) {
            store_as(p + msg.fields[f].offset, specs[f].type, value(i, specs[f].name));
        }
    }
    return msg;
}

}  // namespace plumb::test
