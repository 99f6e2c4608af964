// Livox CustomMsg: a serialized ROS1 livox_ros_driver/CustomMsg (read by our own byte parser,
// since the type has no Debian package), then decode_livox. Anything malformed is refused or
// counted; what is delivered is finite with times in [0, duration].
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "fuzz_bytes.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/decode.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::ByteReader in(data, size);
    const io::BagMessage msg = io::BagMessage::from_raw("/livox/lidar", io::kLivoxCustomType,
                                                        io::kLivoxCustomMd5, 1, in.rest());
    io::LivoxCustomMsg livox;
    if (!msg.to_livox(&livox)) return 0;
    core::Scan scan;
    io::Diagnostics diag;
    if (!io::decode_livox(livox, "/livox/lidar", &scan, &diag)) return 0;
    for (const core::LidarPoint& p : scan.points) {
        if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m) ||
            !(p.time_s >= 0.0F) || p.time_s > scan.duration_s + 1e-6) {
            std::abort();
        }
    }
    return 0;
}
