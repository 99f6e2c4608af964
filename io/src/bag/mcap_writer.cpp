// The MCAP container writer (mcap_writer.hpp), from the specification's record layouts.
#include "mcap_writer.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "rosbag2.hpp"

namespace plumb::io::bag_detail {
namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr int kZstdLevel = 3;

// Little-endian record content.
class Bytes {
  public:
    template <class T>
    Bytes& num(T v) {
        const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
        b_.insert(b_.end(), p, p + sizeof(T));
        return *this;
    }
    Bytes& str(const std::string& s) {
        num(static_cast<std::uint32_t>(s.size()));
        b_.insert(b_.end(), s.begin(), s.end());
        return *this;
    }
    Bytes& raw(const std::uint8_t* p, std::size_t n) {
        b_.insert(b_.end(), p, p + n);
        return *this;
    }
    Bytes& raw(const std::vector<std::uint8_t>& v) { return raw(v.data(), v.size()); }
    std::vector<std::uint8_t>& get() { return b_; }

  private:
    std::vector<std::uint8_t> b_;
};

// opcode, u64 length, content.
std::vector<std::uint8_t> record(std::uint8_t op, const std::vector<std::uint8_t>& content) {
    Bytes r;
    r.num(op).num(static_cast<std::uint64_t>(content.size())).raw(content);
    return std::move(r.get());
}

std::vector<std::uint8_t> string_map(const std::map<std::string, std::string>& m) {
    Bytes inner;
    for (const auto& [k, v] : m) inner.str(k).str(v);
    Bytes out;
    out.num(static_cast<std::uint32_t>(inner.get().size())).raw(inner.get());
    return std::move(out.get());
}

}  // namespace

McapWriter::~McapWriter() {
    if (f_ != nullptr) std::fclose(f_);
}

std::string McapWriter::put(const std::vector<std::uint8_t>& bytes) {
    if (std::fwrite(bytes.data(), 1, bytes.size(), f_) != bytes.size()) {
        return "write failed on " + path_;
    }
    data_crc_ = crc32_update(data_crc_, bytes.data(), bytes.size());
    offset_ += bytes.size();
    return "";
}

std::string McapWriter::open(const std::string& path, const std::string& profile,
                             const std::string& library, std::size_t chunk_bytes,
                             const std::string& compression) {
    path_ = path;
    chunk_bytes_ = chunk_bytes;
    compression_ = compression;
    if (compression != "zstd" && compression != "lz4" && !compression.empty()) {
        return "MCAP chunk compression '" + compression + "' is not one of zstd, lz4, none";
    }
    f_ = std::fopen(path.c_str(), "wb");
    if (f_ == nullptr) return "cannot create " + path;
    std::vector<std::uint8_t> magic(kMagic, kMagic + 8);
    Bytes header;
    header.str(profile).str(library);
    std::string e = put(magic);
    if (e.empty()) e = put(record(0x01, header.get()));
    return e;
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                     const std::string& data) {
    const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
    schemas_[id] = Schema{name, encoding, data};
    return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
    const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
    Channel c;
    c.schema_id = schema_id;
    c.topic = topic;
    c.encoding = message_encoding;
    c.metadata = metadata;
    channels_[id] = std::move(c);
    return id;
}

namespace {
std::vector<std::uint8_t> schema_record(std::uint16_t id, const std::string& name,
                                        const std::string& encoding, const std::string& data) {
    Bytes s;
    s.num(id).str(name).str(encoding).str(data);
    return record(0x03, s.get());
}
}  // namespace

std::string McapWriter::write(std::uint16_t channel_id, std::uint64_t log_time_ns,
                              const std::uint8_t* data, std::size_t size) {
    auto it = channels_.find(channel_id);
    if (it == channels_.end()) return "no channel " + std::to_string(channel_id);
    Channel& ch = it->second;
    auto append = [this](const std::vector<std::uint8_t>& r) {
        chunk_.insert(chunk_.end(), r.begin(), r.end());
    };
    if (!schema_in_file_[ch.schema_id]) {
        const Schema& s = schemas_[ch.schema_id];
        append(schema_record(ch.schema_id, s.name, s.encoding, s.data));
        schema_in_file_[ch.schema_id] = true;
    }
    if (!channel_in_file_[channel_id]) {
        Bytes c;
        c.num(channel_id)
            .num(ch.schema_id)
            .str(ch.topic)
            .str(ch.encoding)
            .raw(string_map(ch.metadata));
        append(record(0x04, c.get()));
        channel_in_file_[channel_id] = true;
    }
    if (chunk_index_.empty() || log_time_ns < chunk_start_ns_) chunk_start_ns_ = log_time_ns;
    if (chunk_index_.empty() || log_time_ns > chunk_end_ns_) chunk_end_ns_ = log_time_ns;
    chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
    Bytes m;
    m.num(channel_id).num(ch.sequence++).num(log_time_ns).num(log_time_ns).raw(data, size);
    append(record(0x05, m.get()));
    ++ch.count;
    if (messages_ == 0 || log_time_ns < start_ns_) start_ns_ = log_time_ns;
    if (messages_ == 0 || log_time_ns > end_ns_) end_ns_ = log_time_ns;
    ++messages_;
    if (chunk_.size() >= chunk_bytes_) return flush_chunk();
    return "";
}

std::string McapWriter::flush_chunk() {
    if (chunk_.empty()) return "";
    std::vector<std::uint8_t> packed;
    if (compression_ == "zstd") {
        packed.resize(ZSTD_compressBound(chunk_.size()));
        const std::size_t n =
            ZSTD_compress(packed.data(), packed.size(), chunk_.data(), chunk_.size(), kZstdLevel);
        if (ZSTD_isError(n) != 0U) return std::string("zstd: ") + ZSTD_getErrorName(n);
        packed.resize(n);
    } else if (compression_ == "lz4") {
        LZ4F_preferences_t prefs{};
        prefs.frameInfo.contentSize = chunk_.size();
        packed.resize(LZ4F_compressFrameBound(chunk_.size(), &prefs));
        const std::size_t n =
            LZ4F_compressFrame(packed.data(), packed.size(), chunk_.data(), chunk_.size(), &prefs);
        if (LZ4F_isError(n) != 0U) return std::string("lz4: ") + LZ4F_getErrorName(n);
        packed.resize(n);
    } else {
        packed = chunk_;
    }
    Bytes c;
    c.num(chunk_start_ns_)
        .num(chunk_end_ns_)
        .num(static_cast<std::uint64_t>(chunk_.size()))
        .num(crc32(chunk_.data(), chunk_.size()))
        .str(compression_)
        .num(static_cast<std::uint64_t>(packed.size()))
        .raw(packed);
    ChunkIndex ci;
    ci.start_ns = chunk_start_ns_;
    ci.end_ns = chunk_end_ns_;
    ci.offset = offset_;
    const std::vector<std::uint8_t> chunk_record = record(0x06, c.get());
    ci.length = chunk_record.size();
    ci.compressed = packed.size();
    ci.uncompressed = chunk_.size();
    std::string e = put(chunk_record);
    const std::uint64_t index_start = offset_;
    for (const auto& [channel, entries] : chunk_index_) {
        Bytes mi;
        mi.num(channel).num(static_cast<std::uint32_t>(entries.size() * 16));
        for (const auto& [t, at] : entries) mi.num(t).num(at);
        ci.index_offsets[channel] = offset_;
        if (e.empty()) e = put(record(0x07, mi.get()));
    }
    ci.index_length = offset_ - index_start;
    chunks_.push_back(std::move(ci));
    chunk_.clear();
    chunk_index_.clear();
    return e;
}

std::string McapWriter::close() {
    if (f_ == nullptr) return "";
    std::string e = flush_chunk();
    // DataEnd carries the CRC of everything before it.
    Bytes de;
    de.num(data_crc_);
    if (e.empty()) e = put(record(0x0F, de.get()));
    // Summary: schemas, channels, statistics, chunk indexes; then the summary offsets.
    const std::uint64_t summary_start = offset_;
    std::vector<std::uint8_t> summary;
    struct Group {
        std::uint8_t op;
        std::uint64_t start;
        std::uint64_t length;
    };
    std::vector<Group> groups;
    auto add_group = [&](std::uint8_t op, const std::vector<std::vector<std::uint8_t>>& recs) {
        if (recs.empty()) return;
        const std::uint64_t start = summary_start + summary.size();
        for (const auto& r : recs) summary.insert(summary.end(), r.begin(), r.end());
        groups.push_back({op, start, summary_start + summary.size() - start});
    };
    std::vector<std::vector<std::uint8_t>> recs;
    for (const auto& [id, s] : schemas_)
        recs.push_back(schema_record(id, s.name, s.encoding, s.data));
    add_group(0x03, recs);
    recs.clear();
    for (const auto& [id, ch] : channels_) {
        Bytes c;
        c.num(id).num(ch.schema_id).str(ch.topic).str(ch.encoding).raw(string_map(ch.metadata));
        recs.push_back(record(0x04, c.get()));
    }
    add_group(0x04, recs);
    recs.clear();
    Bytes st;
    st.num(messages_)
        .num(static_cast<std::uint16_t>(schemas_.size()))
        .num(static_cast<std::uint32_t>(channels_.size()))
        .num(static_cast<std::uint32_t>(0))
        .num(static_cast<std::uint32_t>(0))
        .num(static_cast<std::uint32_t>(chunks_.size()))
        .num(start_ns_)
        .num(end_ns_);
    Bytes counts;
    for (const auto& [id, ch] : channels_) counts.num(id).num(ch.count);
    st.num(static_cast<std::uint32_t>(counts.get().size())).raw(counts.get());
    recs.push_back(record(0x0B, st.get()));
    add_group(0x0B, recs);
    recs.clear();
    for (const ChunkIndex& ci : chunks_) {
        Bytes c;
        Bytes offsets;
        for (const auto& [ch, at] : ci.index_offsets) offsets.num(ch).num(at);
        c.num(ci.start_ns)
            .num(ci.end_ns)
            .num(ci.offset)
            .num(ci.length)
            .num(static_cast<std::uint32_t>(offsets.get().size()))
            .raw(offsets.get())
            .num(ci.index_length)
            .str(compression_)
            .num(ci.compressed)
            .num(ci.uncompressed);
        recs.push_back(record(0x08, c.get()));
    }
    add_group(0x08, recs);
    const std::uint64_t summary_offset_start = summary_start + summary.size();
    for (const Group& g : groups) {
        Bytes so;
        so.num(g.op).num(g.start).num(g.length);
        const auto r = record(0x0E, so.get());
        summary.insert(summary.end(), r.begin(), r.end());
    }
    // Footer: its CRC covers the summary and the footer up to the CRC field.
    Bytes footer;
    footer.num(static_cast<std::uint8_t>(0x02))
        .num(static_cast<std::uint64_t>(8 + 8 + 4))
        .num(summary_start)
        .num(summary_offset_start);
    std::uint32_t crc = crc32(summary.data(), summary.size());
    crc = crc32_update(crc, footer.get().data(), footer.get().size());
    footer.num(crc);
    if (e.empty()) e = put(summary);
    if (e.empty()) e = put(footer.get());
    if (e.empty()) e = put(std::vector<std::uint8_t>(kMagic, kMagic + 8));
    if (std::fclose(f_) != 0 && e.empty()) e = "closing " + path_ + " failed";
    f_ = nullptr;
    return e;
}

}  // namespace plumb::io::bag_detail
