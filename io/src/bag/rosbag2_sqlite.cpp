// rosbag2's sqlite3 storage (libsqlite3): one or more .db3 split files, each with a topics table
// (name, type, serialization_format, offered_qos_profiles) and a messages table (topic_id,
// timestamp, data); and the rosbag2 folder, whose metadata.yaml lists the split files and says
// which storage they are. A pass reads the files in the folder's order, each by timestamp.
#include <sqlite3.h>
#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "rosbag2.hpp"

namespace plumb::io::bag_detail {
namespace {

struct DbCloser {
    void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtCloser {
    void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtCloser>;

bool is_file(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

Expected<Db> open_db(const std::string& path) {
    if (!is_file(path)) return Error{"split file '" + path + "' is missing"};
    sqlite3* raw = nullptr;
    const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
    Db db(raw);
    if (rc != SQLITE_OK) {
        return Error{"'" + path + "': cannot open as sqlite3: " +
                     (raw != nullptr ? sqlite3_errmsg(raw) : "out of memory")};
    }
    return db;
}

Expected<Stmt> prepare(sqlite3* db, const std::string& path, const char* sql) {
    sqlite3_stmt* raw = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &raw, nullptr) != SQLITE_OK) {
        return Error{"'" + path + "': not a rosbag2 sqlite3 file (" + sqlite3_errmsg(db) + ")"};
    }
    return Stmt(raw);
}

std::string column_text(sqlite3_stmt* s, int i) {
    const unsigned char* t = sqlite3_column_text(s, i);
    return t != nullptr ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}

// One split file's topics (by id) and per-topic counts and time range.
struct DbFile {
    std::string path;
    std::map<std::int64_t, BagTopicInfo> topics;
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;
    std::uint64_t messages = 0;
};

Expected<DbFile> read_db_file(const std::string& path) {
    auto db = open_db(path);
    if (!db) return Error{db.error()};
    DbFile f;
    f.path = path;
    auto topics = prepare(db->get(), path,
                          "SELECT id, name, type, serialization_format, offered_qos_profiles "
                          "FROM topics");
    if (!topics) return Error{topics.error()};
    while (sqlite3_step(topics->get()) == SQLITE_ROW) {
        BagTopicInfo t;
        const std::int64_t id = sqlite3_column_int64(topics->get(), 0);
        t.topic = column_text(topics->get(), 1);
        t.type = column_text(topics->get(), 2);
        t.datatype = ros1_type_name(t.type);
        t.md5sum = ros1_md5sum(t.datatype);
        t.serialization_format = column_text(topics->get(), 3);
        t.offered_qos = column_text(topics->get(), 4);
        f.topics[id] = std::move(t);
    }
    auto counts = prepare(db->get(), path,
                          "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) "
                          "FROM messages GROUP BY topic_id");
    if (!counts) return Error{counts.error()};
    bool first = true;
    int rc = SQLITE_ROW;
    while ((rc = sqlite3_step(counts->get())) == SQLITE_ROW) {
        const std::int64_t id = sqlite3_column_int64(counts->get(), 0);
        const auto n = static_cast<std::uint64_t>(sqlite3_column_int64(counts->get(), 1));
        const std::int64_t lo = sqlite3_column_int64(counts->get(), 2);
        const std::int64_t hi = sqlite3_column_int64(counts->get(), 3);
        if (const auto it = f.topics.find(id); it != f.topics.end()) it->second.count += n;
        f.messages += n;
        if (first || lo < f.start_ns) f.start_ns = lo;
        if (first || hi > f.end_ns) f.end_ns = hi;
        first = false;
    }
    if (rc != SQLITE_DONE) {
        return Error{"'" + path +
                     "': reading the messages table failed: " + sqlite3_errmsg(db->get())};
    }
    return f;
}

class SqlitePass : public Rosbag2Pass {
  public:
    SqlitePass(std::vector<DbFile> files, std::vector<std::string> topics)
        : files_(std::move(files)), topics_(std::move(topics)) {}

    bool next(BagMessage* out, std::string* error) override {
        while (true) {
            if (!stmt_ && !open_next(error)) return false;
            const int rc = sqlite3_step(stmt_.get());
            if (rc == SQLITE_ROW) {
                const std::int64_t id = sqlite3_column_int64(stmt_.get(), 0);
                const auto it = files_[file_ - 1].topics.find(id);
                if (it == files_[file_ - 1].topics.end()) continue;  // no such topic: skipped
                const auto* data =
                    static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_.get(), 2));
                const int n = sqlite3_column_bytes(stmt_.get(), 2);
                MessageFill::fill(out, it->second, sqlite3_column_int64(stmt_.get(), 1), data,
                                  static_cast<std::size_t>(std::max(n, 0)));
                return true;
            }
            if (rc != SQLITE_DONE) {
                *error = "'" + files_[file_ - 1].path +
                         "': reading stopped: " + sqlite3_errmsg(db_.get());
                done_ = true;
                return false;
            }
            stmt_.reset();
            db_.reset();
        }
    }

  private:
    bool open_next(std::string* error) {
        if (done_ || file_ >= files_.size()) return false;
        const DbFile& f = files_[file_++];
        auto db = open_db(f.path);
        if (!db) {
            *error = db.error();
            done_ = true;
            return false;
        }
        db_ = std::move(db).value();
        std::string sql = "SELECT topic_id, timestamp, data FROM messages";
        std::string ids;
        for (const auto& [id, t] : f.topics) {
            if (topics_.empty() ||
                std::find(topics_.begin(), topics_.end(), t.topic) != topics_.end()) {
                ids += (ids.empty() ? "" : ",") + std::to_string(id);
            }
        }
        sql += " WHERE topic_id IN (" + ids + ") ORDER BY timestamp, id";
        auto stmt = prepare(db_.get(), f.path, sql.c_str());
        if (!stmt) {
            *error = stmt.error();
            done_ = true;
            return false;
        }
        stmt_ = std::move(stmt).value();
        return true;
    }

    std::vector<DbFile> files_;
    std::vector<std::string> topics_;
    std::size_t file_ = 0;
    Db db_;
    Stmt stmt_;
    bool done_ = false;
};

class SqliteStorage : public Rosbag2Storage {
  public:
    std::vector<DbFile> files;
    std::unique_ptr<Rosbag2Pass> read(const std::vector<std::string>& topics) const override {
        return std::make_unique<SqlitePass>(files, topics);
    }
};

Expected<std::unique_ptr<Rosbag2Storage>> from_files(std::vector<DbFile> files) {
    auto storage = std::make_unique<SqliteStorage>();
    storage->storage = BagStorage::kSqlite3;
    std::map<std::string, BagTopicInfo> by_topic;
    bool first = true;
    for (const DbFile& f : files) {
        for (const auto& [id, t] : f.topics) {
            auto [it, inserted] = by_topic.try_emplace(t.topic, t);
            if (!inserted) it->second.count += t.count;
        }
        if (f.messages == 0) continue;
        if (first || f.start_ns < storage->start_ns) storage->start_ns = f.start_ns;
        if (first || f.end_ns > storage->end_ns) storage->end_ns = f.end_ns;
        first = false;
    }
    for (auto& [name, t] : by_topic) storage->topics.push_back(std::move(t));
    storage->files = std::move(files);
    return std::unique_ptr<Rosbag2Storage>(std::move(storage));
}

}  // namespace

Expected<std::unique_ptr<Rosbag2Storage>> open_sqlite3(const std::string& path) {
    auto f = read_db_file(path);
    if (!f) return Error{"db3 " + f.error()};
    std::vector<DbFile> files;
    files.push_back(std::move(f).value());
    return from_files(std::move(files));
}

Expected<std::unique_ptr<Rosbag2Storage>> open_rosbag2_folder(const std::string& dir) {
    const std::string meta = dir + "/metadata.yaml";
    const std::string where = "rosbag2 folder '" + dir + "': ";
    if (!is_file(meta)) return Error{where + "no metadata.yaml"};
    std::string storage_id;
    std::vector<std::string> rel;
    try {
        const YAML::Node root = YAML::LoadFile(meta);
        const YAML::Node info = root["rosbag2_bagfile_information"];
        if (!info || !info.IsMap()) {
            return Error{where +
                         "metadata.yaml has no rosbag2_bagfile_information (empty or "
                         "not rosbag2 metadata)"};
        }
        if (info["storage_identifier"]) storage_id = info["storage_identifier"].as<std::string>();
        const YAML::Node paths = info["relative_file_paths"];
        if (!paths || !paths.IsSequence() || paths.size() == 0) {
            return Error{where + "metadata.yaml lists no relative_file_paths"};
        }
        for (const auto& p : paths) rel.push_back(p.as<std::string>());
    } catch (const std::exception& e) {
        return Error{where + "metadata.yaml does not parse: " + e.what()};
    }
    if (storage_id == "mcap") {
        if (rel.size() != 1) {
            return Error{where + "MCAP split into " + std::to_string(rel.size()) +
                         " files: only single-file MCAP folders are read (open each file)"};
        }
        return open_mcap(dir + "/" + rel.front());
    }
    if (storage_id != "sqlite3") {
        return Error{where + "storage_identifier '" + storage_id + "' is not one of sqlite3, mcap"};
    }
    std::vector<DbFile> files;
    for (const std::string& r : rel) {
        auto f = read_db_file(dir + "/" + r);
        if (!f) return Error{where + f.error()};
        files.push_back(std::move(f).value());
    }
    return from_files(std::move(files));
}

}  // namespace plumb::io::bag_detail
