// Internal to plumb_io_bag: rosbag2's storages (sqlite3 in rosbag2_sqlite.cpp, MCAP in
// mcap_reader.cpp / mcap_writer.cpp) behind the one BagReader, and the CDR codec (cdr.cpp) that
// hands CDR to the DDS side's generated types and Cyclone's deserialiser.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "plumb/io/bag.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io::bag_detail {

// rosbag2 names types "pkg/msg/Type"; the ROS1 form is "pkg/Type".
std::string ros1_type_name(const std::string& ros2_type);

// Fills a BagMessage from a rosbag2 record, reusing its buffers' capacity.
struct MessageFill {
    static void fill(BagMessage* out, const BagTopicInfo& topic, std::int64_t time_ns,
                     const std::uint8_t* data, std::size_t size) {
        if (out->topic_ != topic.topic) out->topic_ = topic.topic;
        if (out->datatype_ != topic.datatype) out->datatype_ = topic.datatype;
        if (out->md5sum_ != topic.md5sum) out->md5sum_ = topic.md5sum;
        if (out->encoding_ != topic.serialization_format) {
            out->encoding_ = topic.serialization_format;
        }
        out->time_ns_ = time_ns;
        out->raw_.assign(data, data + size);
    }
};

// A topic as a storage knows it, with the storage's own id (sqlite topic id, MCAP channel id).
struct StorageTopic {
    std::uint64_t id = 0;
    BagTopicInfo info;
};

// One pass over some topics, in time order within each file (sqlite3: ORDER BY timestamp; MCAP:
// file order of the chunks, each chunk's messages by log time, which is time order for
// rosbag2's writers).
class Rosbag2Pass {
  public:
    virtual ~Rosbag2Pass() = default;
    // False at the end or at damage: then *error says what and where.
    virtual bool next(BagMessage* out, std::string* error) = 0;
};

class Rosbag2Storage {
  public:
    virtual ~Rosbag2Storage() = default;
    BagStorage storage = BagStorage::kMcap;
    std::vector<BagTopicInfo> topics;  // sorted by name
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;
    // Messages of the given topics (all if empty).
    virtual std::unique_ptr<Rosbag2Pass> read(const std::vector<std::string>& topics) const = 0;
};

// `path` is a .mcap file; or a .db3 file; or a rosbag2 folder (metadata.yaml, either storage).
Expected<std::unique_ptr<Rosbag2Storage>> open_mcap(const std::string& path);
Expected<std::unique_ptr<Rosbag2Storage>> open_sqlite3(const std::string& path);
Expected<std::unique_ptr<Rosbag2Storage>> open_rosbag2_folder(const std::string& dir);

// CDR (with its encapsulation header) through DdsDeserializer<Msg>; false with *why when the
// bytes do not decode or the build has no Cyclone DDS.
bool cdr_decode(const std::vector<std::uint8_t>& raw, PointCloud2Msg* out, std::string* why);
bool cdr_decode(const std::vector<std::uint8_t>& raw, LivoxCustomMsg* out, std::string* why);
bool cdr_decode(const std::vector<std::uint8_t>& raw, ImuMsg* out, std::string* why);
bool cdr_decode(const std::vector<std::uint8_t>& raw, OdometryMsg* out, std::string* why);
bool cdr_decode(const std::vector<std::uint8_t>& raw, PoseStampedMsg* out, std::string* why);

// The same messages serialised as a DdsWriter puts them on the wire (dds_serialize).
Expected<std::vector<std::uint8_t>> cdr_encode(const PointCloud2Msg& m);
Expected<std::vector<std::uint8_t>> cdr_encode(const LivoxCustomMsg& m);
Expected<std::vector<std::uint8_t>> cdr_encode(const ImuMsg& m);
Expected<std::vector<std::uint8_t>> cdr_encode(const OdometryMsg& m);
Expected<std::vector<std::uint8_t>> cdr_encode(const PoseStampedMsg& m);

// Whether MCAP passes decompress the next chunk on a thread of their own (mcap_reader.cpp):
// PLUMB_MCAP_READ_AHEAD=1 or 0 when set, otherwise only with three cores or more to run on.
bool mcap_read_ahead();

// CRC-32 (ISO-HDLC, zlib's), which MCAP uses; `crc` continues a running value.
std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t n);
inline std::uint32_t crc32(const std::uint8_t* data, std::size_t n) {
    return crc32_update(0, data, n);
}

}  // namespace plumb::io::bag_detail
