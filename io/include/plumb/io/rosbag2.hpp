// rosbag2 recordings without ROS: writing sqlite3 folders and MCAP files that `ros2 bag play`
// accepts, and the DDS settings of the CDR codec both storages use. Reading goes through
// BagReader (bag.hpp), which detects the storage from the path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "plumb/io/bag.hpp"
#include "plumb/io/expected.hpp"
#include "plumb/io/messages.hpp"

namespace plumb::io {

// rosbag2 payloads are CDR, decoded and encoded by the DDS side's generated types and Cyclone
// (plumb_io_dds), through one DDS participant created on first use:
// DdsParticipant::create_private(), a domain of its own on a built-in loopback-only config that
// sends nothing and is found by no one, whatever CYCLONEDDS_URI or the process's dds config say.
// False in a build without Cyclone DDS: rosbag2 files then open and list their topics, but no
// message decodes and nothing can be written.
bool rosbag2_cdr_available();

// Writes a rosbag2 recording: kSqlite3 makes the folder `path` with `<name>_0.db3` and
// metadata.yaml (version 5, written when closed); kMcap writes the file `path` (profile ros2,
// ros2msg schemas, cdr channels, zstd chunks, message indexes, a summary with statistics and
// chunk indexes). Record time is the header stamp unless record_time_ns > 0. Same messages,
// same bytes. Ground truth goes as geometry_msgs/PoseStamped, as in plumb's ROS1 bags.
class Rosbag2Writer {
  public:
    // mcap_chunk_bytes: a chunk is closed once its uncompressed records reach it (rosbag2's
    // default is 4 MiB too); small values are for tests of damage between chunks.
    // mcap_compression: "zstd" (what plumb sim writes), "lz4" or "" (none).
    static Expected<Rosbag2Writer> open(const std::string& path, BagStorage storage,
                                        std::size_t mcap_chunk_bytes = kMcapChunkBytes,
                                        const std::string& mcap_compression = "zstd");
    static constexpr std::size_t kMcapChunkBytes = 4U << 20;

    Rosbag2Writer(Rosbag2Writer&&) noexcept;
    Rosbag2Writer& operator=(Rosbag2Writer&&) noexcept;
    ~Rosbag2Writer();

    Status write(const std::string& topic, const PointCloud2Msg& m,
                 std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const LivoxCustomMsg& m,
                 std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const ImuMsg& m, std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const OdometryMsg& m, std::int64_t record_time_ns = 0);
    Status write(const std::string& topic, const PoseStampedMsg& m,
                 std::int64_t record_time_ns = 0);
    // Bytes as they are (CDR with its encapsulation header) under a "pkg/msg/Type" that has a
    // schema here (PointCloud2, Imu, Odometry, PoseStamped, Livox CustomMsg); for tests and
    // tools.
    Status write_raw(const std::string& topic, const std::string& ros2_type,
                     std::int64_t record_time_ns, const std::vector<std::uint8_t>& cdr);
    // Finishes the file (MCAP summary and footer; sqlite metadata.yaml); unreadable before.
    Status close();

    struct Impl;

  private:
    explicit Rosbag2Writer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::io
