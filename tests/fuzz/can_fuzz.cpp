// The CAN frame codec over every frame map: the input describes a map (can_map.hpp), which is
// built only when the config check accepts it, then a stream of received frames goes through
// the IMU decoder and the heartbeat decoder. Each frame is a sample, pending or a counted
// rejection; samples are finite; counts add up.
#include <cstdint>
#include <cstdlib>

#include "can_map.hpp"
#include "plumb/io/can_codec.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::ByteReader in(data, size);
    const io::CanConfig config = fuzz::CanMapBytes::read(&in).config();
    const auto map = io::make_imu_frame_map(config);
    const auto heartbeat = io::make_heartbeat_map(config);
    if (!map && !heartbeat) return 0;
    io::ImuFrameDecoder decoder(map ? *map : io::ImuFrameMap{});
    std::int64_t stamp_ns = 1'000'000'000;
    std::uint64_t frames = 0;
    std::uint64_t samples = 0;
    while (!in.empty()) {
        io::CanFrame f;
        const std::uint8_t flags = in.u8();
        f.extended = (flags & 1U) != 0;
        f.fd = (flags & 2U) != 0;
        f.id = in.u32();
        f.len = in.u8();
        if (f.len > io::kCanMaxDataBytes) f.len = io::kCanMaxDataBytes;
        for (int i = 0; i < f.len; ++i) f.data[static_cast<std::size_t>(i)] = in.u8();
        stamp_ns += static_cast<std::int64_t>(in.u16()) * 1000;
        f.stamp_ns = stamp_ns;
        if (map) {
            ++frames;
            core::ImuSample s;
            io::CanReject reason{};
            const auto r = decoder.push(f, &s, &reason);
            if (r == io::ImuFrameDecoder::Result::kSample) {
                ++samples;
                if (!s.acc_mps2.allFinite() || !s.gyr_radps.allFinite()) std::abort();
            }
        }
        if (heartbeat) {
            io::Heartbeat hb;
            io::CanReject reason{};
            if (io::decode_heartbeat(*heartbeat, f, &hb, &reason)) {
                // What decodes re-encodes to the same bytes.
                const io::CanFrame again = io::encode_heartbeat(*heartbeat, hb);
                for (int i = 0; i < io::kHeartbeatBytes; ++i) {
                    if (again.data[static_cast<std::size_t>(i)] !=
                        f.data[static_cast<std::size_t>(i)]) {
                        std::abort();
                    }
                }
            }
        }
    }
    if (decoder.samples() != samples || samples > frames) std::abort();
    return 0;
}
