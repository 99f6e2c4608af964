// Recorded bags: ROS1 bags (read and written through Debian's librosbag-storage, uncompressed,
// bz2, lz4) and rosbag2's two storages, sqlite3 and MCAP (read here; written by rosbag2.hpp's
// Rosbag2Writer), behind one reader. Only plumb::io types appear here: the rosbag headers stay
// inside plumb_io_bag's sources, so code that includes this header needs neither ROS headers nor
// ROS include paths.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io {

namespace bag_detail {
struct MessageFill;    // rosbag2 passes fill messages (io/src/bag/rosbag2.hpp)
class Rosbag2Storage;  // the sqlite3 or MCAP storage behind a BagReader
class Rosbag2Pass;     // one pass over it
}  // namespace bag_detail

enum class BagCompression { kNone, kBz2, kLz4 };

// Where a recording's messages are stored. rosbag2's storages hold CDR (ROS 2's wire format).
enum class BagStorage { kRos1, kSqlite3, kMcap };
const char* to_string(BagStorage s);  // "ros1", "sqlite3", "mcap"

// The storage of `path`, told from the path: a directory is a rosbag2 folder (its
// metadata.yaml's storage_identifier says which), a file starting with MCAP's magic or named
// *.mcap is MCAP, *.db3 (or SQLite's magic) sqlite3, anything else a ROS1 bag. An error only
// for a path that does not exist or a folder without a readable metadata.yaml.
Expected<BagStorage> detect_bag_storage(const std::string& path);

struct BagTopicInfo {
    std::string topic;
    // The ROS1 form of the type, e.g. "sensor_msgs/PointCloud2", for every storage (rosbag2's
    // "sensor_msgs/msg/PointCloud2" without "/msg/"), so one check serves all three.
    std::string datatype;
    // ROS1: the connection's MD5; rosbag2: the ROS1 MD5 of the same type when plumb knows it
    // (ros1_md5sum), "" otherwise.
    std::string md5sum;
    std::uint64_t count = 0;
    std::string type;                  // as the file names it ("sensor_msgs/msg/Imu" in rosbag2)
    std::string serialization_format;  // "ros1" or, for rosbag2, the topic's ("cdr")
    std::string offered_qos;           // rosbag2's offered_qos_profiles (YAML text), or ""
};

// Wire identities of the message types plumb reads and writes.
inline constexpr const char* kPointCloud2Type = "sensor_msgs/PointCloud2";
inline constexpr const char* kImuType = "sensor_msgs/Imu";
inline constexpr const char* kPoseStampedType = "geometry_msgs/PoseStamped";
inline constexpr const char* kOdometryType = "nav_msgs/Odometry";
inline constexpr const char* kStringType = "std_msgs/String";
// livox_ros_driver has no Debian package; its CustomMsg is read and written from raw bytes.
// livox_ros_driver2 publishes the same wire format under another package name.
inline constexpr const char* kLivoxCustomType = "livox_ros_driver/CustomMsg";
inline constexpr const char* kLivoxCustomType2 = "livox_ros_driver2/CustomMsg";
inline constexpr const char* kLivoxCustomMd5 = "e4d6829bdfe657cb6c21a746c86b21a6";

// The ROS1 MD5 sum of a message type plumb reads (the kind a bag's connection carries), or ""
// for a type it does not know.
std::string ros1_md5sum(const std::string& datatype);

// One message read from a bag: its connection data, record time and serialized bytes. The typed
// accessors deserialize on demand and refuse (nullopt / false) when the datatype or MD5 does not
// match or the bytes do not parse, so a corrupt message never throws past this class.
class BagMessage {
  public:
    // A message from its parts, as a cursor fills it: for decoders of serialized ROS1 bytes
    // that did not come from a bag file (fuzzing, tools).
    static BagMessage from_raw(std::string topic, std::string datatype, std::string md5sum,
                               std::int64_t time_ns, std::vector<std::uint8_t> raw);
    // A rosbag2 message (CDR with its encapsulation header) of type "pkg/msg/Type".
    static BagMessage from_cdr(std::string topic, const std::string& ros2_type,
                               std::int64_t time_ns, std::vector<std::uint8_t> raw);

    const std::string& topic() const { return topic_; }
    const std::string& datatype() const { return datatype_; }
    const std::string& md5sum() const { return md5sum_; }
    std::int64_t time_ns() const { return time_ns_; }  // record time
    double time_s() const { return static_cast<double>(time_ns_) * 1e-9; }
    // The message exactly as serialized in the bag: ROS1 wire format (little endian), or for
    // rosbag2 CDR with its 4-byte encapsulation header.
    const std::vector<std::uint8_t>& raw() const { return raw_; }
    // "ros1" or "cdr": which deserialiser the typed accessors use. CDR goes through the DDS
    // side's generated types and Cyclone's deserialiser (plumb_io_dds); without Cyclone DDS in
    // the build they refuse it (as_string always: std_msgs/String has no DDS type here).
    const std::string& encoding() const { return encoding_; }

    std::optional<PointCloud2Msg> as_pointcloud2() const;
    std::optional<LivoxCustomMsg> as_livox() const;
    std::optional<ImuMsg> as_imu() const;
    std::optional<PoseStampedMsg> as_pose_stamped() const;
    std::optional<OdometryMsg> as_odometry() const;
    std::optional<std::string> as_string() const;  // std_msgs/String

    // In-place variants for per-message loops: they reuse `out`'s buffers (a cloud's data vector
    // keeps its capacity). False, with `out` unspecified, where the optional form gives nullopt.
    bool to_pointcloud2(PointCloud2Msg* out) const;
    bool to_livox(LivoxCustomMsg* out) const;

  private:
    friend class BagCursor;
    friend struct bag_detail::MessageFill;
    std::string topic_;
    std::string datatype_;
    std::string md5sum_;
    std::int64_t time_ns_ = 0;
    std::vector<std::uint8_t> raw_;
    std::string encoding_ = "ros1";
};

class BagReader;

// One time-ordered pass over some topics of a bag. Keeps the bag open while it lives (the
// reader it came from may be destroyed first). Movable, not copyable.
class BagCursor {
  public:
    BagCursor();  // an empty pass: next() is false at once
    BagCursor(BagCursor&&) noexcept;
    BagCursor& operator=(BagCursor&&) noexcept;
    ~BagCursor();

    // Fills the next message in record-time order; false at the end or on a read failure (a
    // corrupt chunk): then failed() is true and error() says where.
    bool next(BagMessage* out);
    bool failed() const { return !error_.empty(); }
    const std::string& error() const { return error_; }
    std::uint64_t size() const;  // messages this pass visits, from the bag's index

  private:
    friend class BagReader;
    struct Impl;
    explicit BagCursor(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
    std::string error_;
};

class BagReader {
  public:
    // Opens an existing bag of any storage (detect_bag_storage). A missing, truncated (index
    // unreadable) or corrupt file is an error naming the file and saying what was wrong; a
    // rosbag2 file damaged part-way opens with what is readable, and its passes end with an
    // error where the damage is. `verify_structure` first walks the file's record
    // framing and decompresses every chunk once, because librosbag-storage does not bounds-check
    // the lengths and offsets it reads and would crash on a damaged file; turn it off only for
    // trusted files, to save that pass.
    static Expected<BagReader> open(const std::string& path, bool verify_structure = true);

    BagReader(BagReader&&) noexcept;
    BagReader& operator=(BagReader&&) noexcept;
    ~BagReader();

    const std::string& path() const { return path_; }
    BagStorage storage() const;
    // Record times of the first and last message (0, 0 for an empty bag).
    std::int64_t start_ns() const;
    std::int64_t end_ns() const;
    // Topics sorted by name, with the datatype of their first connection and message counts.
    std::vector<BagTopicInfo> topics() const;
    std::optional<BagTopicInfo> topic(const std::string& name) const;
    std::uint64_t message_count() const;

    // A pass over the given topics (all if empty) in record-time order. Topics absent from the
    // bag are simply not visited.
    BagCursor read(const std::vector<std::string>& topics = {}) const;
    // The same pass with a callback; return false from it to stop early. An error if reading
    // failed part-way (the callback has then seen the messages before the failure).
    Status visit(const std::vector<std::string>& topics,
                 const std::function<bool(const BagMessage&)>& visitor) const;

  private:
    struct Impl;
    BagReader(std::string path, std::shared_ptr<Impl> impl);
    std::string path_;
    std::shared_ptr<Impl> impl_;
};

// Writes messages with record time = header stamp unless told otherwise (a record time must be
// positive: rosbag refuses time 0). Movable; closes the file on destruction.
class BagWriter {
  public:
    static Expected<BagWriter> open(const std::string& path,
                                    BagCompression c = BagCompression::kNone);

    BagWriter(BagWriter&&) noexcept;
    BagWriter& operator=(BagWriter&&) noexcept;
    ~BagWriter();

    // record_time_ns > 0 records the message at that time instead (a recorder's arrival time,
    // which is what orders a bag; header stamps may then disagree with the order).
    Status write(const std::string& topic, const PointCloud2Msg& m,
                 std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const LivoxCustomMsg& m,
                 std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const ImuMsg& m, std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const PoseStampedMsg& m,
                 std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const OdometryMsg& m, std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const std::string& text, std::int64_t time_ns);
    // Writes the index; the bag is unreadable until this ran (or the writer was destroyed).
    Status close();

  private:
    struct Impl;
    explicit BagWriter(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::io
