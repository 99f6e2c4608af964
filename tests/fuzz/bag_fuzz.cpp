// ROS1 bag files through our reader: the input is a whole .bag (written to an in-memory file),
// opened with the structure check on, every message visited and decoded by type. A damaged
// file is an error from open() or visit(), never a crash inside librosbag-storage.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <string>

#include "plumb/io/bag.hpp"
#include "plumb/io/decode.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const int fd = ::memfd_create("plumb_bag_fuzz", 0);
    if (fd < 0) return 0;
    std::size_t done = 0;
    while (done < size) {
        const ssize_t n = ::write(fd, data + done, size - done);
        if (n <= 0) break;
        done += static_cast<std::size_t>(n);
    }
    const std::string path = "/proc/self/fd/" + std::to_string(fd);
    auto bag = io::BagReader::open(path, true);
    if (bag) {
        const io::PreprocessConfig cfg;
        io::Diagnostics diag;
        (void)bag->topics();
        (void)bag->visit({}, [&](const io::BagMessage& m) {
            core::Scan scan;
            io::PointCloud2Msg cloud;
            io::LivoxCustomMsg livox;
            if (m.to_pointcloud2(&cloud)) {
                io::decode_pointcloud2(cloud, cfg, m.topic(), &scan, &diag, true);
            } else if (m.to_livox(&livox)) {
                io::decode_livox(livox, m.topic(), &scan, &diag);
            } else if (const auto imu = m.as_imu()) {
                core::ImuSample s;
                io::decode_imu(*imu, m.topic(), &s, &diag);
            } else {
                (void)m.as_pose_stamped();
                (void)m.as_odometry();
                (void)m.as_string();
            }
            return true;
        });
    }
    ::close(fd);
    return 0;
}
