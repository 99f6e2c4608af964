// Reading MCAP (https://mcap.dev/spec, written from the specification): the data section's
// records, chunks compressed with zstd, lz4 (frame format) or not at all, the summary section
// (Schema, Channel, Statistics) when the footer points to a sound one, a linear scan of the data
// section when it does not. CRCs are checked where the file has them (non-zero): each chunk's
// uncompressed records, the summary. A pass reads the data section linearly, one chunk at a
// time (with read-ahead: one delivered while a thread reads and decompresses the next, so memory
// stays two chunks); message indexes are not needed for that and are skipped.
#include <lz4frame.h>
#include <zstd.h>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <sched.h>

#include <algorithm>
#include <array>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "detail.hpp"
#include "rosbag2.hpp"

namespace plumb::io::bag_detail {
namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::uint8_t kOpHeader = 0x01;
constexpr std::uint8_t kOpFooter = 0x02;
constexpr std::uint8_t kOpSchema = 0x03;
constexpr std::uint8_t kOpChannel = 0x04;
constexpr std::uint8_t kOpMessage = 0x05;
constexpr std::uint8_t kOpChunk = 0x06;
constexpr std::uint8_t kOpStatistics = 0x0B;
constexpr std::uint8_t kOpDataEnd = 0x0F;
constexpr std::uint64_t kFooterBytes = 1 + 8 + 8 + 8 + 4;  // opcode, length, 2 offsets, crc
// A chunk claiming more than this uncompressed is a corrupt length, not data.
constexpr std::uint64_t kMaxChunkBytes = 1ULL << 30;

// Bounds-checked little-endian reads over one record's content.
class Cursor {
  public:
    Cursor(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
    bool ok() const { return ok_; }
    std::size_t left() const { return n_ - at_; }
    const std::uint8_t* here() const { return p_ + at_; }
    template <class T>
    T num() {
        T v{};
        if (!ok_ || left() < sizeof(T)) {
            ok_ = false;
            return v;
        }
        std::memcpy(&v, p_ + at_, sizeof(T));
        at_ += sizeof(T);
        return v;
    }
    std::string str() {
        const auto n = num<std::uint32_t>();
        if (!ok_ || left() < n) {
            ok_ = false;
            return {};
        }
        std::string s(reinterpret_cast<const char*>(p_ + at_), n);
        at_ += n;
        return s;
    }
    void skip(std::uint64_t n) {
        if (!ok_ || left() < n) {
            ok_ = false;
            return;
        }
        at_ += static_cast<std::size_t>(n);
    }
    // A map<string, string>: u32 byte length, then key/value pairs.
    std::map<std::string, std::string> str_map() {
        std::map<std::string, std::string> m;
        const auto bytes = num<std::uint32_t>();
        if (!ok_ || left() < bytes) {
            ok_ = false;
            return m;
        }
        Cursor inner(p_ + at_, bytes);
        while (inner.ok() && inner.left() > 0) {
            std::string k = inner.str();
            std::string v = inner.str();
            if (inner.ok()) m[k] = v;
        }
        if (!inner.ok()) ok_ = false;
        at_ += bytes;
        return m;
    }

  private:
    const std::uint8_t* p_;
    std::size_t n_;
    std::size_t at_ = 0;
    bool ok_ = true;
};

struct McapChannel {
    std::uint16_t schema_id = 0;
    std::string topic;
    std::string message_encoding;
    std::string qos;
};

struct McapSchema {
    std::string name;
    std::string encoding;
};

// The file's schemas and channels as far as they were read, shared by the passes.
struct McapIndex {
    std::map<std::uint16_t, McapSchema> schemas;
    std::map<std::uint16_t, McapChannel> channels;
};

bool read_schema(Cursor c, McapIndex* index) {
    const auto id = c.num<std::uint16_t>();
    McapSchema s;
    s.name = c.str();
    s.encoding = c.str();
    if (!c.ok()) return false;
    index->schemas[id] = s;
    return true;
}

bool read_channel(Cursor c, McapIndex* index) {
    const auto id = c.num<std::uint16_t>();
    McapChannel ch;
    ch.schema_id = c.num<std::uint16_t>();
    ch.topic = c.str();
    ch.message_encoding = c.str();
    const auto meta = c.str_map();
    if (!c.ok()) return false;
    if (const auto it = meta.find("offered_qos_profiles"); it != meta.end()) ch.qos = it->second;
    index->channels[id] = ch;
    return true;
}

// One message record's fields (the data points into the record buffer).
struct McapMessage {
    std::uint16_t channel = 0;
    std::uint64_t log_time_ns = 0;
    const std::uint8_t* data = nullptr;
    std::size_t size = 0;
};

bool read_message(Cursor c, McapMessage* m) {
    m->channel = c.num<std::uint16_t>();
    (void)c.num<std::uint32_t>();  // sequence
    m->log_time_ns = c.num<std::uint64_t>();
    (void)c.num<std::uint64_t>();  // publish time
    if (!c.ok()) return false;
    m->data = c.here();
    m->size = c.left();
    return true;
}

// A byte buffer that keeps its capacity and does not zero what it grows into (a chunk of
// megabytes per call otherwise costs a memset before every read). It grows by half again at
// least: chunks close at a size plus one message, so their sizes creep upwards, and each new
// maximum meant fresh pages from the kernel (8,700 page faults of 15,136 reading a 120 s
// VLP-16 drive).
class Buffer {
  public:
    void resize(std::size_t n) {
        if (n > cap_) {
            const std::size_t cap = std::max(n, cap_ + cap_ / 2);
            data_.reset(new std::uint8_t[cap]);  // NOLINT: uninitialised on purpose
            cap_ = cap;
        }
        size_ = n;
    }
    std::uint8_t* data() { return data_.get(); }
    const std::uint8_t* data() const { return data_.get(); }
    std::size_t size() const { return size_; }
    std::uint8_t* begin() { return data_.get(); }

  private:
    std::unique_ptr<std::uint8_t[]> data_;
    std::size_t cap_ = 0;
    std::size_t size_ = 0;
};

// One zstd decompression context per pass, reused for every chunk (ZSTD_decompress would
// create and free one per call).
struct ZstdContext {
    ZstdContext() : dctx(ZSTD_createDCtx()) {}
    ZstdContext(const ZstdContext&) = delete;
    ZstdContext& operator=(const ZstdContext&) = delete;
    ~ZstdContext() { ZSTD_freeDCtx(dctx); }
    ZSTD_DCtx* dctx;
};

// Decompresses one chunk's records into `out`, sized from the chunk's uncompressed_size; "" or
// what is wrong.
std::string decompress(const std::string& compression, const std::uint8_t* in, std::size_t n,
                       std::uint64_t uncompressed_size, ZstdContext* zstd, Buffer* out) {
    if (uncompressed_size > kMaxChunkBytes) {
        return "chunk claims " + std::to_string(uncompressed_size) + " bytes uncompressed";
    }
    if (compression.empty() && n != uncompressed_size) {
        return "uncompressed chunk size disagrees with its records";
    }
    if (compression == "zstd") {
        // A frame that says its size must agree before anything is allocated for it.
        const unsigned long long framed = ZSTD_getFrameContentSize(in, n);
        if (framed == ZSTD_CONTENTSIZE_ERROR) return "zstd chunk is not a zstd frame";
        if (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed != uncompressed_size) {
            return "zstd chunk holds " + std::to_string(framed) + " bytes, its record claims " +
                   std::to_string(uncompressed_size);
        }
    }
    out->resize(static_cast<std::size_t>(uncompressed_size));
    if (compression.empty()) {
        if (n > 0) std::memcpy(out->data(), in, n);
        return "";
    }
    if (compression == "zstd") {
        if (zstd->dctx == nullptr) return "zstd: no decompression context";
        const std::size_t got = ZSTD_decompressDCtx(zstd->dctx, out->data(), out->size(), in, n);
        if (ZSTD_isError(got) != 0U) {
            return std::string("zstd chunk does not decompress: ") + ZSTD_getErrorName(got);
        }
        if (got != uncompressed_size) return "zstd chunk decompresses to another size";
        return "";
    }
    if (compression == "lz4") {
        LZ4F_dctx* ctx = nullptr;
        if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)) != 0U) {
            return "lz4: no decompression context";
        }
        std::size_t in_at = 0;
        std::size_t out_at = 0;
        std::string err;
        while (in_at < n) {
            std::size_t src = n - in_at;
            std::size_t dst = out->size() - out_at;
            const std::size_t r =
                LZ4F_decompress(ctx, out->data() + out_at, &dst, in + in_at, &src, nullptr);
            if (LZ4F_isError(r) != 0U) {
                err = std::string("lz4 chunk does not decompress: ") + LZ4F_getErrorName(r);
                break;
            }
            in_at += src;
            out_at += dst;
            if (r == 0) break;
            if (src == 0 && dst == 0) {
                err = "lz4 chunk decompresses to more than it claims";
                break;
            }
        }
        LZ4F_freeDecompressionContext(ctx);
        if (err.empty() && out_at != uncompressed_size) {
            err = "lz4 chunk decompresses to another size";
        }
        return err;
    }
    return "chunk compression '" + compression + "' is not one of zstd, lz4, none";
}

// One record of the data section as the reading thread hands it over: its content and, for a
// chunk, the chunk's records decompressed and CRC-checked.
struct Slot {
    std::uint8_t op = 0;
    std::uint64_t at = 0;  // the record's byte offset in the file
    Buffer record;
    Buffer chunk;
    std::string error;  // damage: the pass ends here, with this
    bool end = false;   // end of the data (no record, DataEnd or Footer)
    bool ready = false;
};

}  // namespace

// Whether a pass reads ahead on a thread of its own: PLUMB_MCAP_READ_AHEAD=1 or 0 when set,
// otherwise only when this process may run on three cores or more (on two, replay's estimator
// and reading threads already fill them, and a third thread only preempts the estimator).
bool mcap_read_ahead() {
    if (const char* v = std::getenv("PLUMB_MCAP_READ_AHEAD"); v != nullptr && *v != '\0') {
        return std::strcmp(v, "0") != 0;
    }
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof(set), &set) == 0) return CPU_COUNT(&set) >= 3;
    return std::thread::hardware_concurrency() >= 3;
}

namespace {

// A linear scan of the data section. Fills messages in file order (in a chunk: sorted by log
// time, stable), and keeps `index` up to date with the schemas and channels seen. With
// `read_ahead`, a thread of its own reads and decompresses the record after the one being
// delivered (two slots, one ahead), so that zstd overlaps decoding when a core is free;
// without, the caller's thread reads each record when it needs it (one slot). The order of
// what comes out is the file's either way.
class DataScan {
  public:
    DataScan(std::string path, McapIndex* index, bool read_ahead)
        : path_(std::move(path)), index_(index), read_ahead_(read_ahead) {}
    DataScan(const DataScan&) = delete;
    DataScan& operator=(const DataScan&) = delete;
    ~DataScan() {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            stop_ = true;
        }
        changed_.notify_all();
        if (reader_.joinable()) reader_.join();
    }

    std::string open() {
        in_.open(path_, std::ios::binary | std::ios::ate);
        if (!in_) return "cannot open the file (missing or not readable)";
        file_size_ = static_cast<std::uint64_t>(in_.tellg());
        in_.seekg(0);
        std::uint8_t magic[8] = {};
        in_.read(reinterpret_cast<char*>(magic), 8);
        if (!in_ || std::memcmp(magic, kMagic, 8) != 0) return "not an MCAP file (no magic)";
        offset_ = 8;
        opened_ = true;
        if (read_ahead_) reader_ = std::thread([this] { read_ahead(); });
        return "";
    }

    // Fills the next message; false at the end (DataEnd, Footer or end of file with no error)
    // or at damage (*error set).
    bool next(McapMessage* m, std::string* error) {
        while (true) {
            if (pending_at_ < pending_.size()) {
                *m = pending_[pending_at_++];
                return true;
            }
            if (done_ || !opened_) return false;
            Slot& slot = take_next_slot();
            if (!slot.error.empty()) return fail(error, slot.error);
            if (slot.end) {
                done_ = true;
                return false;
            }
            Cursor c(slot.record.data(), slot.record.size());
            switch (slot.op) {
                case kOpSchema:
                    if (!read_schema(c, index_)) return fail(error, bad(slot.at, "schema"));
                    break;
                case kOpChannel:
                    if (!read_channel(c, index_)) return fail(error, bad(slot.at, "channel"));
                    break;
                case kOpMessage: {
                    // Points into the slot, which stays this side's until the next record.
                    McapMessage msg;
                    if (!read_message(c, &msg)) return fail(error, bad(slot.at, "message"));
                    pending_.assign(1, msg);
                    pending_at_ = 0;
                    break;
                }
                case kOpChunk: {
                    const std::string e = split_chunk(slot.chunk);
                    if (!e.empty()) {
                        return fail(error, "chunk at byte " + std::to_string(slot.at) + ": " + e);
                    }
                    break;
                }
                default:  // header, indexes, attachments, metadata: not needed for a pass
                    break;
            }
        }
    }

  private:
    bool fail(std::string* error, const std::string& what) {
        done_ = true;
        *error = what;
        return false;
    }
    static std::string bad(std::uint64_t at, const char* what) {
        return std::string(what) + " record at byte " + std::to_string(at) + " is malformed";
    }

    // Gives the slot this side held back to the reading thread and waits for the next one;
    // without read-ahead, reads the next record into the one slot here.
    Slot& take_next_slot() {
        if (!read_ahead_) {
            pending_.clear();
            pending_at_ = 0;
            fill(&slots_[0]);
            return slots_[0];
        }
        std::unique_lock<std::mutex> lock(mutex_);
        if (held_ >= 0) {
            slots_[held_].ready = false;
            changed_.notify_all();
        }
        const int want = held_ < 0 ? 0 : 1 - held_;
        changed_.wait(lock, [&] { return slots_[want].ready; });
        held_ = want;
        pending_.clear();
        pending_at_ = 0;
        return slots_[want];
    }

    // The reading thread: fills the slots in turn, each once this side has given it back.
    void read_ahead() {
        for (int i = 0;; i = 1 - i) {
            {
                std::unique_lock<std::mutex> lock(mutex_);
                changed_.wait(lock, [&] { return stop_ || !slots_[i].ready; });
                if (stop_) return;
            }
            Slot& slot = slots_[i];  // this thread's until it is marked ready
            fill(&slot);
            const bool last = slot.end || !slot.error.empty();
            {
                const std::lock_guard<std::mutex> lock(mutex_);
                slot.ready = true;
            }
            changed_.notify_all();
            if (last) return;
        }
    }

    void fill(Slot* slot) {
        try {
            read_record(slot);
        } catch (const std::bad_alloc&) {  // a record or chunk larger than memory allows
            slot->error = "no memory for the record at byte " + std::to_string(offset_);
        }
    }

    // The next record into `slot` (on the reading thread, or the caller's without read-ahead):
    // framing checked against the file size, a chunk decompressed and its CRC checked.
    void read_record(Slot* slot) {
        slot->error.clear();
        slot->end = false;
        std::uint8_t op = 0;
        std::uint64_t len = 0;
        in_.read(reinterpret_cast<char*>(&op), 1);
        if (in_.gcount() == 0) {  // end of file with no footer: a cut recording
            slot->end = true;
            return;
        }
        in_.read(reinterpret_cast<char*>(&len), 8);
        if (in_.gcount() != 8) {
            slot->error = "record header cut off";
            return;
        }
        if (len > kMaxChunkBytes || len > file_size_ - std::min(file_size_, offset_ + 9)) {
            slot->error = "record (opcode " + std::to_string(op) + ") claims " +
                          std::to_string(len) + " bytes: cut off by the end of file, or corrupt";
            return;
        }
        slot->record.resize(static_cast<std::size_t>(len));
        in_.read(reinterpret_cast<char*>(slot->record.data()), static_cast<std::streamsize>(len));
        if (static_cast<std::uint64_t>(in_.gcount()) != len) {
            slot->error = "record (opcode " + std::to_string(op) + ", " + std::to_string(len) +
                          " bytes) cut off by the end of file";
            return;
        }
        slot->op = op;
        slot->at = offset_;
        offset_ += 9 + len;
        if (op == kOpDataEnd || op == kOpFooter) {
            slot->end = true;
        } else if (op == kOpChunk) {
            const std::string e = unpack_chunk(slot, &zstd_);
            if (!e.empty()) slot->error = "chunk at byte " + std::to_string(slot->at) + ": " + e;
        }
    }

    static std::string unpack_chunk(Slot* slot, ZstdContext* zstd) {
        Cursor c(slot->record.data(), slot->record.size());
        (void)c.num<std::uint64_t>();  // message start time
        (void)c.num<std::uint64_t>();  // message end time
        const auto uncompressed_size = c.num<std::uint64_t>();
        const auto crc = c.num<std::uint32_t>();
        const std::string compression = c.str();
        const auto records_len = c.num<std::uint64_t>();
        if (!c.ok() || c.left() < records_len) return "malformed chunk header";
        const std::string e =
            decompress(compression, c.here(), static_cast<std::size_t>(records_len),
                       uncompressed_size, zstd, &slot->chunk);
        if (!e.empty()) return e;
        if (crc != 0) {
            const std::uint32_t got = crc32(slot->chunk.data(), slot->chunk.size());
            if (got != crc) {
                return "CRC mismatch (file says " + std::to_string(crc) + ", records give " +
                       std::to_string(got) + ")";
            }
        }
        return "";
    }

    // A chunk's records (on this side): schemas and channels into the index, messages pending.
    std::string split_chunk(const Buffer& chunk) {
        Cursor r(chunk.data(), chunk.size());
        while (r.left() > 0) {
            const auto op = r.num<std::uint8_t>();
            const auto len = r.num<std::uint64_t>();
            if (!r.ok() || r.left() < len) return "record inside the chunk cut off";
            Cursor content(r.here(), static_cast<std::size_t>(len));
            if (op == kOpSchema && !read_schema(content, index_)) return "malformed schema";
            if (op == kOpChannel && !read_channel(content, index_)) return "malformed channel";
            if (op == kOpMessage) {
                McapMessage m;
                if (!read_message(content, &m)) return "malformed message";
                pending_.push_back(m);
            }
            r.skip(len);
        }
        std::stable_sort(pending_.begin(), pending_.end(),
                         [](const McapMessage& a, const McapMessage& b) {
                             return a.log_time_ns < b.log_time_ns;
                         });
        return "";
    }

    std::string path_;
    McapIndex* index_;
    bool read_ahead_;
    bool opened_ = false;
    // The reading thread's (the file, where it is, the zstd context).
    std::ifstream in_;
    ZstdContext zstd_;
    std::uint64_t offset_ = 0;
    std::uint64_t file_size_ = 0;
    // Handed over under mutex_: a slot is the reading thread's while not ready, this side's
    // (held_) from when it is taken until the next one is.
    std::array<Slot, 2> slots_;
    int held_ = -1;
    bool stop_ = false;
    std::mutex mutex_;
    std::condition_variable changed_;
    std::thread reader_;
    // This side's.
    std::vector<McapMessage> pending_;
    std::size_t pending_at_ = 0;
    bool done_ = false;
};

BagTopicInfo topic_info(const McapIndex& index, const McapChannel& ch) {
    BagTopicInfo t;
    t.topic = ch.topic;
    if (const auto s = index.schemas.find(ch.schema_id); s != index.schemas.end()) {
        t.type = s->second.name;
    }
    t.datatype = ros1_type_name(t.type);
    t.md5sum = ros1_md5sum(t.datatype);
    t.serialization_format = ch.message_encoding;
    t.offered_qos = ch.qos;
    return t;
}

class McapStorage;

class McapPass : public Rosbag2Pass {
  public:
    McapPass(const std::string& path, std::vector<std::string> topics)
        : scan_(path, &index_, mcap_read_ahead()), topics_(std::move(topics)) {}
    std::string open() { return scan_.open(); }
    bool next(BagMessage* out, std::string* error) override {
        McapMessage m;
        while (scan_.next(&m, error)) {
            const auto it = index_.channels.find(m.channel);
            if (it == index_.channels.end()) continue;  // a message before its channel: skipped
            if (!topics_.empty() &&
                std::find(topics_.begin(), topics_.end(), it->second.topic) == topics_.end()) {
                continue;
            }
            auto& info = infos_[m.channel];
            if (info.topic.empty()) info = topic_info(index_, it->second);
            MessageFill::fill(out, info, static_cast<std::int64_t>(m.log_time_ns), m.data, m.size);
            return true;
        }
        return false;
    }

  private:
    McapIndex index_;
    DataScan scan_;
    std::vector<std::string> topics_;
    std::map<std::uint16_t, BagTopicInfo> infos_;
};

class McapStorage : public Rosbag2Storage {
  public:
    std::string path;
    std::unique_ptr<Rosbag2Pass> read(const std::vector<std::string>& topics) const override {
        auto pass = std::make_unique<McapPass>(path, topics);
        (void)pass->open();  // a file that opened once; a failure shows as an empty pass
        return pass;
    }
};

// The summary section, when the footer points to one whose CRC (if any) holds; false otherwise
// (then the caller scans the data section).
bool read_summary(std::ifstream& in, std::uint64_t file_size, McapIndex* index,
                  std::map<std::uint16_t, std::uint64_t>* counts, std::int64_t* start_ns,
                  std::int64_t* end_ns) {
    if (file_size < 8 + kFooterBytes + 8) return false;
    std::uint8_t tail[kFooterBytes + 8];
    in.clear();
    in.seekg(static_cast<std::streamoff>(file_size - sizeof(tail)));
    in.read(reinterpret_cast<char*>(tail), sizeof(tail));
    if (!in || std::memcmp(tail + kFooterBytes, kMagic, 8) != 0 || tail[0] != kOpFooter) {
        return false;
    }
    Cursor f(tail + 9, kFooterBytes - 9);
    const auto summary_start = f.num<std::uint64_t>();
    (void)f.num<std::uint64_t>();  // summary offset section
    const auto summary_crc = f.num<std::uint32_t>();
    const std::uint64_t footer_at = file_size - sizeof(tail);
    if (summary_start == 0 || summary_start < 8 || summary_start > footer_at) return false;
    std::vector<std::uint8_t> summary(static_cast<std::size_t>(footer_at - summary_start));
    in.seekg(static_cast<std::streamoff>(summary_start));
    in.read(reinterpret_cast<char*>(summary.data()), static_cast<std::streamsize>(summary.size()));
    if (!in) return false;
    if (summary_crc != 0) {
        // The CRC covers the summary section and the footer up to (not including) its CRC.
        std::uint32_t crc = crc32(summary.data(), summary.size());
        crc = crc32_update(crc, tail, kFooterBytes - 4);
        if (crc != summary_crc) return false;
    }
    bool have_stats = false;
    Cursor c(summary.data(), summary.size());
    while (c.ok() && c.left() > 0) {
        const auto op = c.num<std::uint8_t>();
        const auto len = c.num<std::uint64_t>();
        if (!c.ok() || c.left() < len) return false;
        Cursor content(c.here(), static_cast<std::size_t>(len));
        if (op == kOpSchema && !read_schema(content, index)) return false;
        if (op == kOpChannel && !read_channel(content, index)) return false;
        if (op == kOpStatistics) {
            (void)content.num<std::uint64_t>();  // message count
            (void)content.num<std::uint16_t>();  // schema count
            (void)content.num<std::uint32_t>();  // channel count
            (void)content.num<std::uint32_t>();  // attachment count
            (void)content.num<std::uint32_t>();  // metadata count
            (void)content.num<std::uint32_t>();  // chunk count
            *start_ns = static_cast<std::int64_t>(content.num<std::uint64_t>());
            *end_ns = static_cast<std::int64_t>(content.num<std::uint64_t>());
            const auto bytes = content.num<std::uint32_t>();
            if (!content.ok() || content.left() < bytes) return false;
            Cursor m(content.here(), bytes);
            while (m.ok() && m.left() > 0) {
                const auto ch = m.num<std::uint16_t>();
                const auto n = m.num<std::uint64_t>();
                if (m.ok()) (*counts)[ch] = n;
            }
            if (!m.ok()) return false;
            have_stats = true;
        }
        c.skip(len);
    }
    return c.ok() && have_stats;
}

}  // namespace

Expected<std::unique_ptr<Rosbag2Storage>> open_mcap(const std::string& path) {
    const std::string where = "mcap '" + path + "': ";
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) return Error{where + "cannot open the file (missing or not readable)"};
    const auto file_size = static_cast<std::uint64_t>(in.tellg());
    auto storage = std::make_unique<McapStorage>();
    storage->path = path;
    storage->storage = BagStorage::kMcap;
    McapIndex index;
    std::map<std::uint16_t, std::uint64_t> counts;
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;
    if (!read_summary(in, file_size, &index, &counts, &start_ns, &end_ns)) {
        // No sound summary: count what the data section holds, up to any damage (which the
        // passes then report when they reach it).
        index = McapIndex{};
        counts.clear();
        start_ns = 0;
        end_ns = 0;
        DataScan scan(path, &index, mcap_read_ahead());
        const std::string e = scan.open();
        if (!e.empty()) return Error{where + e};
        McapMessage m;
        std::string error;
        bool first = true;
        while (scan.next(&m, &error)) {
            ++counts[m.channel];
            const auto t = static_cast<std::int64_t>(m.log_time_ns);
            if (first || t < start_ns) start_ns = t;
            if (first || t > end_ns) end_ns = t;
            first = false;
        }
    } else {
        in.seekg(0);
        std::uint8_t magic[8] = {};
        in.read(reinterpret_cast<char*>(magic), 8);
        if (!in || std::memcmp(magic, kMagic, 8) != 0) {
            return Error{where + "not an MCAP file (no magic at the start)"};
        }
    }
    std::map<std::string, BagTopicInfo> by_topic;
    for (const auto& [id, ch] : index.channels) {
        auto [it, inserted] = by_topic.try_emplace(ch.topic, topic_info(index, ch));
        const auto n = counts.find(id);
        it->second.count += n == counts.end() ? 0 : n->second;
    }
    for (auto& [name, t] : by_topic) storage->topics.push_back(std::move(t));
    storage->start_ns = start_ns;
    storage->end_ns = end_ns;
    return std::unique_ptr<Rosbag2Storage>(std::move(storage));
}

std::string ros1_type_name(const std::string& ros2_type) {
    const auto at = ros2_type.find("/msg/");
    if (at == std::string::npos) return ros2_type;
    return ros2_type.substr(0, at) + "/" + ros2_type.substr(at + 5);
}

namespace {

// Slicing-by-8 over the reflected polynomial 0xEDB88320: eight table lookups per 8 bytes.
// `state` is the running CRC inverted (what the register holds between blocks).
std::uint32_t crc32_tables(std::uint32_t state, const std::uint8_t* data, std::size_t n) {
    static const auto tables = [] {
        std::array<std::array<std::uint32_t, 256>, 8> t{};
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
            t[0][i] = c;
        }
        for (std::uint32_t i = 0; i < 256; ++i) {
            for (std::size_t k = 1; k < 8; ++k) {
                t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFU];
            }
        }
        return t;
    }();
    std::uint32_t crc = state;
    while (n >= 8) {
        std::uint32_t lo = 0;
        std::uint32_t hi = 0;
        std::memcpy(&lo, data, 4);  // little-endian host (x86-64, arm64)
        std::memcpy(&hi, data + 4, 4);
        lo ^= crc;
        crc = tables[7][lo & 0xFFU] ^ tables[6][(lo >> 8) & 0xFFU] ^ tables[5][(lo >> 16) & 0xFFU] ^
              tables[4][lo >> 24] ^ tables[3][hi & 0xFFU] ^ tables[2][(hi >> 8) & 0xFFU] ^
              tables[1][(hi >> 16) & 0xFFU] ^ tables[0][hi >> 24];
        data += 8;
        n -= 8;
    }
    for (std::size_t i = 0; i < n; ++i) crc = tables[0][(crc ^ data[i]) & 0xFFU] ^ (crc >> 8);
    return crc;
}

#if defined(__x86_64__)
#define PLUMB_CLMUL __attribute__((target("pclmul,sse4.1")))
PLUMB_CLMUL inline __m128i load(const std::uint8_t* p) {
    return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
}
// x * k (its low half by k's low constant, its high half by k's high one), plus `next`.
PLUMB_CLMUL inline __m128i fold(__m128i x, __m128i k, __m128i next) {
    const __m128i lo = _mm_clmulepi64_si128(x, k, 0x00);
    const __m128i hi = _mm_clmulepi64_si128(x, k, 0x11);
    return _mm_xor_si128(_mm_xor_si128(lo, hi), next);
}

// Carry-less multiplication (PCLMULQDQ) folds the data 16 bytes at a time, four lanes while 64
// bytes remain, one lane after; then 128 bits fold to 64 and a Barrett reduction gives the 32-bit
// remainder (Intel's "Fast CRC Computation for Generic Polynomials Using PCLMULQDQ", for the
// reflected polynomial). The constants are x^k mod P for the fold distances, P and its Barrett
// quotient. n >= 64 and a multiple of 16; `state` as for crc32_tables.
PLUMB_CLMUL std::uint32_t crc32_clmul(std::uint32_t state, const std::uint8_t* data,
                                      std::size_t n) {
    const __m128i k1k2 = _mm_set_epi64x(0x1c6e41596LL, 0x154442bd4LL);  // fold 512 bits
    const __m128i k3k4 = _mm_set_epi64x(0x0ccaa009eLL, 0x1751997d0LL);  // fold 128 bits
    const __m128i k5 = _mm_set_epi64x(0, 0x163cd6124LL);                // 64 -> 32 bits
    const __m128i poly = _mm_set_epi64x(0x1f7011641LL, 0x1db710641LL);  // Barrett mu, P
    const __m128i low32 = _mm_setr_epi32(-1, 0, -1, 0);
    __m128i x1 = _mm_xor_si128(load(data), _mm_cvtsi32_si128(static_cast<int>(state)));
    __m128i x2 = load(data + 16);
    __m128i x3 = load(data + 32);
    __m128i x4 = load(data + 48);
    data += 64;
    n -= 64;
    while (n >= 64) {
        x1 = fold(x1, k1k2, load(data));
        x2 = fold(x2, k1k2, load(data + 16));
        x3 = fold(x3, k1k2, load(data + 32));
        x4 = fold(x4, k1k2, load(data + 48));
        data += 64;
        n -= 64;
    }
    x1 = fold(x1, k3k4, x2);
    x1 = fold(x1, k3k4, x3);
    x1 = fold(x1, k3k4, x4);
    while (n >= 16) {
        x1 = fold(x1, k3k4, load(data));
        data += 16;
        n -= 16;
    }
    // 128 -> 64 bits, then 64 -> 32 bits.
    __m128i t = _mm_clmulepi64_si128(x1, k3k4, 0x10);
    x1 = _mm_xor_si128(_mm_srli_si128(x1, 8), t);
    t = _mm_srli_si128(x1, 4);
    x1 = _mm_xor_si128(_mm_clmulepi64_si128(_mm_and_si128(x1, low32), k5, 0x00), t);
    // Barrett reduction.
    t = _mm_clmulepi64_si128(_mm_and_si128(x1, low32), poly, 0x10);
    t = _mm_clmulepi64_si128(_mm_and_si128(t, low32), poly, 0x00);
    x1 = _mm_xor_si128(x1, t);
    return static_cast<std::uint32_t>(_mm_extract_epi32(x1, 1));
}

bool have_clmul() {
    static const bool yes = __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("sse4.1");
    return yes;
}
#undef PLUMB_CLMUL
#endif

}  // namespace

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t n) {
    std::uint32_t state = ~crc;
#if defined(__x86_64__)
    if (n >= 64 && have_clmul()) {
        const std::size_t blocks = n & ~static_cast<std::size_t>(15);
        state = crc32_clmul(state, data, blocks);
        data += blocks;
        n -= blocks;
    }
#endif
    return ~crc32_tables(state, data, n);
}

}  // namespace plumb::io::bag_detail
