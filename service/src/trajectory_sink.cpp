#include "plumb/service/trajectory_sink.hpp"

#include <cerrno>
#include <cstring>

#include "plumb/io/trajectory_io.hpp"

namespace plumb::service {

io::Expected<std::unique_ptr<TrajectorySink>> TrajectorySink::open(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "a");
    if (f == nullptr) {
        return io::Error{"cannot append to " + path + ": " + std::strerror(errno)};
    }
    if (std::ftell(f) == 0) {
        std::fprintf(f, "# plumb trajectory: t x y z qx qy qz qw (IMU frame in world)\n");
    }
    return std::unique_ptr<TrajectorySink>(new TrajectorySink(f));
}

void TrajectorySink::publish(const OutputRecord& record, const PublishInfo& info) {
    static_cast<void>(info);
    if (record.heartbeat) return;  // no new pose
    io::StampedPose pose;
    pose.stamp_s = record.stamp_s;
    pose.pos_m = record.pos_world_m;
    pose.q = record.q_world_imu;
    if (io::write_tum_line(file_, pose)) ++written_;
}

}  // namespace plumb::service
