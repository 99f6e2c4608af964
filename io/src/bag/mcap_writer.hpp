// Internal to plumb_io_bag: an MCAP container writer (https://mcap.dev/spec): header, schemas and
// channels, messages in zstd chunks each followed by its message indexes, DataEnd, and a summary
// (schemas, channels, statistics, chunk indexes, summary offsets) with its CRC in the footer.
// Deterministic: the same calls give the same bytes (zstd at a fixed level, one thread).
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace plumb::io::bag_detail {

class McapWriter {
  public:
    McapWriter() = default;
    McapWriter(const McapWriter&) = delete;
    McapWriter& operator=(const McapWriter&) = delete;
    ~McapWriter();

    // "" or what went wrong.
    // A chunk is closed once its uncompressed records reach chunk_bytes; compression is "zstd",
    // "lz4" (frame format) or "" (none).
    std::string open(const std::string& path, const std::string& profile,
                     const std::string& library, std::size_t chunk_bytes,
                     const std::string& compression);
    // Ids start at 1; the writer puts schemas and channels in the first chunk that uses them.
    std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                             const std::string& data);
    std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                              const std::string& message_encoding,
                              const std::map<std::string, std::string>& metadata);
    std::string write(std::uint16_t channel_id, std::uint64_t log_time_ns, const std::uint8_t* data,
                      std::size_t size);
    std::string close();

  private:
    struct Channel {
        std::uint16_t schema_id = 0;
        std::string topic;
        std::string encoding;
        std::map<std::string, std::string> metadata;
        std::uint32_t sequence = 0;
        std::uint64_t count = 0;
    };
    struct Schema {
        std::string name;
        std::string encoding;
        std::string data;
    };
    struct ChunkIndex {
        std::uint64_t start_ns = 0;
        std::uint64_t end_ns = 0;
        std::uint64_t offset = 0;
        std::uint64_t length = 0;
        std::map<std::uint16_t, std::uint64_t> index_offsets;
        std::uint64_t index_length = 0;
        std::uint64_t compressed = 0;
        std::uint64_t uncompressed = 0;
    };
    std::string flush_chunk();
    std::string put(const std::vector<std::uint8_t>& bytes);

    std::FILE* f_ = nullptr;
    std::size_t chunk_bytes_ = 0;
    std::string compression_;
    std::string path_;
    std::uint64_t offset_ = 0;
    std::uint32_t data_crc_ = 0;  // running CRC of everything written before DataEnd
    std::map<std::uint16_t, Schema> schemas_;
    std::map<std::uint16_t, Channel> channels_;
    std::map<std::uint16_t, bool> schema_in_file_;
    std::map<std::uint16_t, bool> channel_in_file_;
    std::vector<std::uint8_t> chunk_;  // uncompressed records of the open chunk
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
    std::uint64_t chunk_start_ns_ = 0;
    std::uint64_t chunk_end_ns_ = 0;
    std::vector<ChunkIndex> chunks_;
    std::uint64_t messages_ = 0;
    std::uint64_t start_ns_ = 0;
    std::uint64_t end_ns_ = 0;
};

}  // namespace plumb::io::bag_detail
