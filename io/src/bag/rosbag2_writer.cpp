// Rosbag2Writer: the types plumb writes, serialised to CDR by the DDS side (dds_serialize), into
// an MCAP file (mcap_writer.hpp) or a sqlite3 folder with its metadata.yaml.
#include <sqlite3.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mcap_writer.hpp"
#include "plumb/io/rosbag2.hpp"
#include "rosbag2.hpp"

namespace plumb::io {
namespace {

using bag_detail::cdr_encode;

// ros2msg definitions as rosbag2 stores them in MCAP schemas: the type's .msg text, then each
// type it uses after a line of '=' and "MSG: pkg/msg/Type" (constants and comments left out).
constexpr const char* kSep =
    "================================================================================\n";
const std::string kTimeDef = "int32 sec\nuint32 nanosec\n";
const std::string kHeaderDef = "builtin_interfaces/Time stamp\nstring frame_id\n";
const std::string kVector3Def = "float64 x\nfloat64 y\nfloat64 z\n";
const std::string kQuatDef = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";

std::string dep(const std::string& name, const std::string& def) {
    return std::string(kSep) + "MSG: " + name + "\n" + def;
}

std::string header_deps() {
    return dep("std_msgs/Header", kHeaderDef) + dep("builtin_interfaces/Time", kTimeDef);
}

const std::string& definition(const std::string& type) {
    static const std::map<std::string, std::string> defs = {
        {"sensor_msgs/msg/PointCloud2",
         "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n"
         "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n" +
             header_deps() +
             dep("sensor_msgs/PointField",
                 "string name\nuint32 offset\nuint8 datatype\nuint32 count\n")},
        {"sensor_msgs/msg/Imu",
         "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
         "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
         "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
         "float64[9] linear_acceleration_covariance\n" +
             header_deps() + dep("geometry_msgs/Quaternion", kQuatDef) +
             dep("geometry_msgs/Vector3", kVector3Def)},
        {"nav_msgs/msg/Odometry",
         "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
         "geometry_msgs/TwistWithCovariance twist\n" +
             header_deps() +
             dep("geometry_msgs/PoseWithCovariance",
                 "geometry_msgs/Pose pose\nfloat64[36] covariance\n") +
             dep("geometry_msgs/Pose",
                 "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n") +
             dep("geometry_msgs/Point", kVector3Def) + dep("geometry_msgs/Quaternion", kQuatDef) +
             dep("geometry_msgs/TwistWithCovariance",
                 "geometry_msgs/Twist twist\nfloat64[36] covariance\n") +
             dep("geometry_msgs/Twist",
                 "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n") +
             dep("geometry_msgs/Vector3", kVector3Def)},
        {"geometry_msgs/msg/PoseStamped",
         "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + header_deps() +
             dep("geometry_msgs/Pose",
                 "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n") +
             dep("geometry_msgs/Point", kVector3Def) + dep("geometry_msgs/Quaternion", kQuatDef)},
        {"livox_ros_driver2/msg/CustomMsg",
         "std_msgs/Header header\nuint64 timebase\nuint32 point_num\nuint8 lidar_id\n"
         "uint8[3] rsvd\nCustomPoint[] points\n" +
             header_deps() +
             dep("livox_ros_driver2/CustomPoint",
                 "uint32 offset_time\nfloat32 x\nfloat32 y\nfloat32 z\nuint8 reflectivity\n"
                 "uint8 tag\nuint8 line\n")},
    };
    static const std::string none;
    const auto it = defs.find(type);
    return it == defs.end() ? none : it->second;
}

// rosbag2's offered_qos_profiles for one reliable, volatile, keep-last writer (what
// `ros2 bag play` offers again when it replays the topic).
const char* kQosYaml =
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
    "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n";

struct DbCloser {
    void operator()(sqlite3* db) const { sqlite3_close(db); }
};

std::string base_name(std::string path) {
    while (path.size() > 1 && path.back() == '/') path.pop_back();
    const auto slash = path.rfind('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

struct Rosbag2Writer::Impl {
    BagStorage storage = BagStorage::kMcap;
    std::string path;
    bool open = false;
    // MCAP
    bag_detail::McapWriter mcap;
    std::map<std::string, std::uint16_t> schema_ids;
    // sqlite3
    std::unique_ptr<sqlite3, DbCloser> db;
    std::string db_name;
    sqlite3_stmt* insert = nullptr;
    // both: topic -> (id, type), counts and times for metadata.yaml
    struct Topic {
        std::uint64_t id = 0;
        std::string type;
        std::uint64_t count = 0;
    };
    std::map<std::string, Topic> topics;
    std::uint64_t count = 0;
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;

    ~Impl() {
        if (insert != nullptr) sqlite3_finalize(insert);
    }

    std::string sql(const char* statement) {
        char* err = nullptr;
        if (sqlite3_exec(db.get(), statement, nullptr, nullptr, &err) != SQLITE_OK) {
            std::string e = err != nullptr ? err : "sqlite error";
            sqlite3_free(err);
            return e;
        }
        return "";
    }

    Status put(const std::string& topic, const std::string& type, std::int64_t time_ns,
               const std::vector<std::uint8_t>& cdr);
    Status write_metadata();
};

Status Rosbag2Writer::Impl::put(const std::string& topic, const std::string& type,
                                std::int64_t time_ns, const std::vector<std::uint8_t>& cdr) {
    if (!open) return Error{"rosbag2 '" + path + "': written after close"};
    if (time_ns <= 0) return Error{"rosbag2 '" + path + "': record time must be positive"};
    auto [it, inserted] = topics.try_emplace(topic);
    Topic& t = it->second;
    if (inserted) {
        t.id = topics.size();
        t.type = type;
        if (storage == BagStorage::kMcap) {
            auto s = schema_ids.find(type);
            if (s == schema_ids.end()) {
                s = schema_ids.emplace(type, mcap.add_schema(type, "ros2msg", definition(type)))
                        .first;
            }
            t.id = mcap.add_channel(s->second, topic, "cdr", {{"offered_qos_profiles", kQosYaml}});
        } else {
            sqlite3_stmt* st = nullptr;
            sqlite3_prepare_v2(db.get(),
                               "INSERT INTO topics (id, name, type, serialization_format, "
                               "offered_qos_profiles, type_description_hash) "
                               "VALUES (?, ?, ?, 'cdr', ?, '')",
                               -1, &st, nullptr);
            sqlite3_bind_int64(st, 1, static_cast<sqlite3_int64>(t.id));
            sqlite3_bind_text(st, 2, topic.c_str(), -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 3, type.c_str(), -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 4, kQosYaml, -1, SQLITE_STATIC);
            const int rc = sqlite3_step(st);
            sqlite3_finalize(st);
            if (rc != SQLITE_DONE) {
                return Error{"rosbag2 '" + path + "': " + sqlite3_errmsg(db.get())};
            }
        }
    }
    if (storage == BagStorage::kMcap) {
        const std::string e =
            mcap.write(static_cast<std::uint16_t>(t.id), static_cast<std::uint64_t>(time_ns),
                       cdr.data(), cdr.size());
        if (!e.empty()) return Error{"mcap '" + path + "': " + e};
    } else {
        sqlite3_reset(insert);
        sqlite3_bind_int64(insert, 1, static_cast<sqlite3_int64>(t.id));
        sqlite3_bind_int64(insert, 2, time_ns);
        sqlite3_bind_blob(insert, 3, cdr.data(), static_cast<int>(cdr.size()), SQLITE_STATIC);
        if (sqlite3_step(insert) != SQLITE_DONE) {
            return Error{"rosbag2 '" + path + "': " + sqlite3_errmsg(db.get())};
        }
    }
    ++t.count;
    if (count == 0 || time_ns < start_ns) start_ns = time_ns;
    if (count == 0 || time_ns > end_ns) end_ns = time_ns;
    ++count;
    return Ok{};
}

// metadata.yaml as rosbag2 (version 5, Humble) writes it.
Status Rosbag2Writer::Impl::write_metadata() {
    const std::string meta = path + "/metadata.yaml";
    std::FILE* f = std::fopen(meta.c_str(), "w");
    if (f == nullptr) return Error{"cannot write " + meta};
    const std::int64_t duration = count == 0 ? 0 : end_ns - start_ns;
    std::string y = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n";
    y += "  duration:\n    nanoseconds: " + std::to_string(duration) + "\n";
    y += "  starting_time:\n    nanoseconds_since_epoch: " + std::to_string(start_ns) + "\n";
    y += "  message_count: " + std::to_string(count) + "\n  topics_with_message_count:\n";
    for (const auto& [name, t] : topics) {
        y += "    - topic_metadata:\n        name: " + name + "\n        type: " + t.type +
             "\n        serialization_format: cdr\n        offered_qos_profiles: \"";
        for (const char* c = kQosYaml; *c != '\0'; ++c)
            y += *c == '\n' ? std::string("\\n") : std::string(1, *c);
        y += "\"\n      message_count: " + std::to_string(t.count) + "\n";
    }
    y += "  compression_format: \"\"\n  compression_mode: \"\"\n";
    y += "  relative_file_paths:\n    - " + db_name + "\n";
    y += "  files:\n    - path: " + db_name +
         "\n      starting_time:\n"
         "        nanoseconds_since_epoch: " +
         std::to_string(start_ns) + "\n" +
         "      duration:\n        nanoseconds: " + std::to_string(duration) + "\n" +
         "      message_count: " + std::to_string(count) + "\n";
    const bool ok = std::fwrite(y.data(), 1, y.size(), f) == y.size();
    if (std::fclose(f) != 0 || !ok) return Error{"write failed on " + meta};
    return Ok{};
}

Rosbag2Writer::Rosbag2Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Rosbag2Writer::Rosbag2Writer(Rosbag2Writer&&) noexcept = default;
Rosbag2Writer& Rosbag2Writer::operator=(Rosbag2Writer&&) noexcept = default;
Rosbag2Writer::~Rosbag2Writer() {
    if (impl_) (void)close();
}

Expected<Rosbag2Writer> Rosbag2Writer::open(const std::string& path, BagStorage storage,
                                            std::size_t mcap_chunk_bytes,
                                            const std::string& mcap_compression) {
    if (!rosbag2_cdr_available()) {
        return Error{"rosbag2 '" + path +
                     "': writing CDR needs plumb_io_dds (this build has no Cyclone DDS)"};
    }
    auto impl = std::make_unique<Impl>();
    impl->storage = storage;
    impl->path = path;
    if (storage == BagStorage::kMcap) {
        const std::string e =
            impl->mcap.open(path, "ros2", "plumb", mcap_chunk_bytes, mcap_compression);
        if (!e.empty()) return Error{"mcap '" + path + "': " + e};
    } else if (storage == BagStorage::kSqlite3) {
        if (::mkdir(path.c_str(), 0755) != 0) {
            return Error{"rosbag2 '" + path + "': cannot create the folder: " +
                         std::strerror(errno) + " (it must not exist yet)"};
        }
        impl->db_name = base_name(path) + "_0.db3";
        sqlite3* raw = nullptr;
        const std::string db_path = path + "/" + impl->db_name;
        if (sqlite3_open_v2(db_path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                            nullptr) != SQLITE_OK) {
            sqlite3_close(raw);
            return Error{"rosbag2 '" + path + "': cannot create " + db_path};
        }
        impl->db.reset(raw);
        // rosbag2's tables (the topics table as Iron and later write it).
        std::string e = impl->sql(
            "PRAGMA journal_mode=MEMORY; PRAGMA synchronous=OFF;"
            "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
            "INSERT INTO schema VALUES (3, 'humble');"
            "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,"
            " metadata TEXT NOT NULL);"
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
            " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,"
            " type_description_hash TEXT NOT NULL);"
            "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
            " timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
            "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
            "BEGIN TRANSACTION;");
        if (e.empty() &&
            sqlite3_prepare_v2(impl->db.get(),
                               "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                               -1, &impl->insert, nullptr) != SQLITE_OK) {
            e = sqlite3_errmsg(impl->db.get());
        }
        if (!e.empty()) return Error{"rosbag2 '" + path + "': " + e};
    } else {
        return Error{"Rosbag2Writer writes sqlite3 or mcap; ROS1 bags go through BagWriter"};
    }
    impl->open = true;
    return Rosbag2Writer(std::move(impl));
}

namespace {
std::int64_t record_time(std::int64_t record_time_ns, const Header& h) {
    return record_time_ns > 0 ? record_time_ns : h.stamp_ns;
}
template <class Msg>
Status write_cdr(Rosbag2Writer::Impl* impl, const std::string& topic, const char* type,
                 const Msg& m, std::int64_t time_ns) {
    auto cdr = cdr_encode(m);
    if (!cdr) return Error{"rosbag2: " + topic + ": " + cdr.error()};
    return impl->put(topic, type, time_ns, *cdr);
}
}  // namespace

Status Rosbag2Writer::write(const std::string& topic, const PointCloud2Msg& m,
                            std::int64_t record_time_ns) {
    return write_cdr(impl_.get(), topic, "sensor_msgs/msg/PointCloud2", m,
                     record_time(record_time_ns, m.header));
}
Status Rosbag2Writer::write(const std::string& topic, const LivoxCustomMsg& m,
                            std::int64_t record_time_ns) {
    return write_cdr(impl_.get(), topic, "livox_ros_driver2/msg/CustomMsg", m,
                     record_time(record_time_ns, m.header));
}
Status Rosbag2Writer::write(const std::string& topic, const ImuMsg& m,
                            std::int64_t record_time_ns) {
    return write_cdr(impl_.get(), topic, "sensor_msgs/msg/Imu", m,
                     record_time(record_time_ns, m.header));
}
Status Rosbag2Writer::write(const std::string& topic, const OdometryMsg& m,
                            std::int64_t record_time_ns) {
    return write_cdr(impl_.get(), topic, "nav_msgs/msg/Odometry", m,
                     record_time(record_time_ns, m.header));
}

Status Rosbag2Writer::write(const std::string& topic, const PoseStampedMsg& m,
                            std::int64_t record_time_ns) {
    return write_cdr(impl_.get(), topic, "geometry_msgs/msg/PoseStamped", m,
                     record_time(record_time_ns, m.header));
}

Status Rosbag2Writer::write_raw(const std::string& topic, const std::string& ros2_type,
                                std::int64_t record_time_ns, const std::vector<std::uint8_t>& cdr) {
    if (definition(ros2_type).empty()) {
        return Error{"rosbag2: no schema for '" + ros2_type + "'"};
    }
    return impl_->put(topic, ros2_type, record_time_ns, cdr);
}

Status Rosbag2Writer::close() {
    if (!impl_ || !impl_->open) return Ok{};
    impl_->open = false;
    if (impl_->storage == BagStorage::kMcap) {
        const std::string e = impl_->mcap.close();
        if (!e.empty()) return Error{"mcap '" + impl_->path + "': " + e};
        return Ok{};
    }
    std::string e = impl_->sql("COMMIT;");
    if (impl_->insert != nullptr) sqlite3_finalize(impl_->insert);
    impl_->insert = nullptr;
    impl_->db.reset();
    if (!e.empty()) return Error{"rosbag2 '" + impl_->path + "': " + e};
    return impl_->write_metadata();
}

}  // namespace plumb::io
