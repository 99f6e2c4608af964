// sensor_msgs/Imu: a serialized ROS1 message through the ROS1 deserializer and decode_imu.
// A delivered sample is finite; anything else is refused.
#include <cstdint>
#include <cstdlib>

#include "fuzz_bytes.hpp"
#include "plumb/io/bag.hpp"
#include "plumb/io/decode.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::ByteReader in(data, size);
    const io::BagMessage msg =
        io::BagMessage::from_raw("/imu", io::kImuType, io::ros1_md5sum(io::kImuType), 1, in.rest());
    const auto imu = msg.as_imu();
    if (!imu) return 0;
    core::ImuSample sample;
    io::Diagnostics diag;
    if (!io::decode_imu(*imu, "/imu", &sample, &diag)) return 0;
    if (!sample.acc_mps2.allFinite() || !sample.gyr_radps.allFinite()) std::abort();
    return 0;
}
