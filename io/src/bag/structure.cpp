// The structure check of a ROS1 bag v2.0 file: record framing, chunks and their index.
#include <rosbag/chunked_file.h>
#include <rosbag/constants.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "detail.hpp"

namespace plumb::io::bag_detail {
namespace {

// librosbag-storage trusts the offsets and lengths it reads: a record length or an index offset
// overwritten by corruption makes it read past its buffers (a crash, not an exception). Before
// handing a file to it, walk the record framing of the ROS1 bag v2.0 format once: every record
// fits in the file, every chunk decompresses (with rosbag's own decompressors) to records that
// fit in the chunk, and every index entry points at the start of a message record of the chunk
// it follows. Reading itself stays librosbag's.

struct RecordHeader {
    std::map<std::string, std::string> fields;
    std::uint8_t op = 0;
};

// A header is a sequence of fields, each a uint32 length then `name=value`. Parsed here
// with every length checked against the header's end: cpp_common's ros::Header::parse reads a
// field's bytes before checking that they fit (found by tests/fuzz/bag_fuzz), so a file whose
// headers pass this check is also safe for librosbag-storage to parse.
bool parse_header_fields(const std::uint8_t* data, std::uint32_t len, RecordHeader* out) {
    out->fields.clear();
    std::uint32_t at = 0;
    while (at < len) {
        if (len - at < 4) return false;
        std::uint32_t field_len = 0;
        std::memcpy(&field_len, data + at, 4);
        at += 4;
        if (field_len > len - at) return false;
        const char* field = reinterpret_cast<const char*>(data + at);
        const void* eq = std::memchr(field, '=', field_len);
        if (eq == nullptr) return false;
        const std::size_t name_len = static_cast<std::size_t>(static_cast<const char*>(eq) - field);
        out->fields[std::string(field, name_len)] =
            std::string(field + name_len + 1, field_len - name_len - 1);
        at += field_len;
    }
    return true;
}

bool parse_record_header(const std::uint8_t* data, std::uint32_t len, RecordHeader* out) {
    if (!parse_header_fields(data, len, out)) return false;
    const auto op = out->fields.find("op");
    if (op == out->fields.end() || op->second.size() != 1) return false;
    out->op = static_cast<std::uint8_t>(op->second[0]);
    return true;
}

// A connection record's data is itself a header (topic, type, md5sum, message_definition),
// which librosbag parses with the same unchecked parser (found by tests/fuzz/bag_fuzz).
bool connection_data_ok(const std::uint8_t* data, std::uint32_t len) {
    RecordHeader fields;
    return parse_header_fields(data, len, &fields);
}

template <class T>
bool field_as(const RecordHeader& h, const std::string& name, T* out) {
    const auto it = h.fields.find(name);
    if (it == h.fields.end() || it->second.size() != sizeof(T)) return false;
    std::memcpy(out, it->second.data(), sizeof(T));
    return true;
}

// Walks the records inside one (decompressed) chunk; fills the offsets of message records.
std::string check_chunk_records(std::vector<std::uint8_t>* chunk, std::set<std::uint32_t>* msgs) {
    msgs->clear();
    const std::uint64_t size = chunk->size();
    std::uint64_t pos = 0;
    RecordHeader header;
    while (pos < size) {
        std::uint32_t header_len = 0;
        std::uint32_t data_len = 0;
        if (pos + 4 > size) return "record length cut at chunk offset " + std::to_string(pos);
        std::memcpy(&header_len, chunk->data() + pos, 4);
        if (pos + 4 + header_len + 4 > size) {
            return "record header overruns the chunk at offset " + std::to_string(pos);
        }
        if (!parse_record_header(chunk->data() + pos + 4, header_len, &header)) {
            return "unparsable record header at chunk offset " + std::to_string(pos);
        }
        std::memcpy(&data_len, chunk->data() + pos + 4 + header_len, 4);
        if (pos + 8 + header_len + data_len > size) {
            return "record data overruns the chunk at offset " + std::to_string(pos);
        }
        if (header.op == rosbag::OP_MSG_DATA) msgs->insert(static_cast<std::uint32_t>(pos));
        if (header.op == rosbag::OP_CONNECTION &&
            !connection_data_ok(chunk->data() + pos + 8 + header_len, data_len)) {
            return "unparsable connection record at chunk offset " + std::to_string(pos);
        }
        pos += 8ULL + header_len + data_len;
    }
    return {};
}

}  // namespace

std::string check_bag_structure(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(0, std::ios::end);
    const std::uint64_t file_size = static_cast<std::uint64_t>(in.tellg());
    in.seekg(0);
    // The version line as librosbag reads it: up to the first newline, then
    // sscanf("#ROS%99s V%d.%d"). Anything it accepts as 2.0 ("#ROSBAG V2.0junk", say) is walked
    // from after that line; a line it refuses is its own clean error; another version is refused
    // here (librosbag's 1.x reader is as unchecked, and plumb has no use for it). Found by
    // tests/fuzz/bag_fuzz: a bent version line used to skip this check.
    std::string version_line;
    std::getline(in, version_line);
    if (!in) return {};
    char logtype[100] = {};
    int major = 0;
    int minor = 0;
    if (std::sscanf(version_line.c_str(), "#ROS%99s V%d.%d", logtype, &major, &minor) != 3) {
        return {};
    }
    if (major != 2 || minor != 0) {
        return "bag format version " + std::to_string(major) + "." + std::to_string(minor) +
               " is not supported (only 2.0)";
    }
    std::uint64_t pos = version_line.size() + 1;
    std::vector<std::uint8_t> header_bytes;
    std::vector<std::uint8_t> data;
    std::vector<std::uint8_t> chunk;
    std::set<std::uint32_t> msg_offsets;
    bool encrypted = false;
    rosbag::ChunkedFile decompressor;
    RecordHeader header;
    const auto where = [&](std::uint64_t at) { return " at file offset " + std::to_string(at); };
    while (pos < file_size) {
        std::uint32_t header_len = 0;
        std::uint32_t data_len = 0;
        if (pos + 4 > file_size) return "record length cut off" + where(pos);
        in.seekg(static_cast<std::streamoff>(pos));
        in.read(reinterpret_cast<char*>(&header_len), 4);
        if (pos + 8 + static_cast<std::uint64_t>(header_len) > file_size) {
            return "record header overruns the file" + where(pos);
        }
        header_bytes.resize(header_len);
        in.read(reinterpret_cast<char*>(header_bytes.data()), header_len);
        in.read(reinterpret_cast<char*>(&data_len), 4);
        if (!in) return "read error" + where(pos);
        if (!parse_record_header(header_bytes.data(), header_len, &header)) {
            return "unparsable record header" + where(pos);
        }
        const std::uint64_t data_pos = pos + 8 + header_len;
        if (data_pos + data_len > file_size) return "record data overruns the file" + where(pos);
        if (header.op == rosbag::OP_CONNECTION && !encrypted) {
            data.resize(data_len);
            in.read(reinterpret_cast<char*>(data.data()), data_len);
            if (!in) return "read error in a connection record" + where(pos);
            if (!connection_data_ok(data.data(), data_len)) {
                return "unparsable connection record" + where(pos);
            }
        } else if (header.op == rosbag::OP_FILE_HEADER) {
            const auto it = header.fields.find("encryptor");
            encrypted = it != header.fields.end() && !it->second.empty();
        } else if (header.op == rosbag::OP_CHUNK && !encrypted) {
            std::string compression;
            std::uint32_t size = 0;
            const auto it = header.fields.find("compression");
            if (it != header.fields.end()) compression = it->second;
            if (!field_as(header, "size", &size)) return "chunk without size" + where(pos);
            data.resize(data_len);
            in.read(reinterpret_cast<char*>(data.data()), data_len);
            if (!in) return "read error in chunk" + where(pos);
            if (compression == "none") {
                if (size != data_len) return "chunk size mismatch" + where(pos);
                chunk.swap(data);
            } else {
                rosbag::compression::CompressionType type = rosbag::compression::Uncompressed;
                if (compression == "bz2") {
                    type = rosbag::compression::BZ2;
                } else if (compression == "lz4") {
                    type = rosbag::compression::LZ4;
                } else {
                    return "unknown chunk compression '" + compression + "'" + where(pos);
                }
                chunk.resize(size);
                try {
                    decompressor.decompress(type, chunk.data(), size, data.data(), data_len);
                } catch (const std::exception& e) {
                    return "chunk does not decompress (" + describe_exception(e) + ")" + where(pos);
                }
            }
            const std::string problem = check_chunk_records(&chunk, &msg_offsets);
            if (!problem.empty()) return problem + " in the chunk" + where(pos);
        } else if (header.op == rosbag::OP_INDEX_DATA && !encrypted) {
            std::uint32_t count = 0;
            if (!field_as(header, "count", &count) ||
                static_cast<std::uint64_t>(count) * 12 != data_len) {
                return "index record count does not match its size" + where(pos);
            }
            data.resize(data_len);
            in.read(reinterpret_cast<char*>(data.data()), data_len);
            for (std::uint32_t i = 0; i < count; ++i) {
                std::uint32_t offset = 0;
                std::memcpy(&offset, data.data() + 12 * i + 8, 4);  // after the 8-byte time
                if (msg_offsets.count(offset) == 0) {
                    return "index entry points inside a record" + where(pos);
                }
            }
        }
        pos = data_pos + data_len;
    }
    return {};
}

}  // namespace plumb::io::bag_detail
