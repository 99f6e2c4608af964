// DDS samples through Cyclone's deserialiser and the readers' conversions, for each input type
// (and the outputs tools read): one selector byte, then the wire bytes (encapsulation header and
// CDR). Cyclone validates the CDR, the conversion applies the readers' limits, and the decoders
// then refuse or count what is malformed. The target runs in a private network namespace when
// it may (root), and always on the loopback-only Cyclone configuration.

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "common/private_netns.hpp"
#include "plumb/io/dds.hpp"
#include "plumb/io/decode.hpp"

using namespace plumb;

namespace {

struct Decoders {
    io::DdsParticipant participant;
    io::DdsDeserializer<io::PointCloud2Msg> cloud;
    io::DdsDeserializer<io::LivoxCustomMsg> livox;
    io::DdsDeserializer<io::ImuMsg> imu;
    io::DdsDeserializer<io::OdometryMsg> odom;
    io::DdsDeserializer<io::HealthSample> health;
};

std::unique_ptr<Decoders> make_decoders() {
    (void)test::enter_private_netns();  // best effort: the loopback XML keeps traffic on lo
    io::DdsConfig cfg;
    cfg.config_xml = std::string(PLUMB_SOURCE_DIR) + "/config/cyclonedds-loopback.xml";
    auto p = io::DdsParticipant::create(cfg);
    if (!p) std::abort();
    auto cloud = io::DdsDeserializer<io::PointCloud2Msg>::create(*p);
    auto livox = io::DdsDeserializer<io::LivoxCustomMsg>::create(*p);
    auto imu = io::DdsDeserializer<io::ImuMsg>::create(*p);
    auto odom = io::DdsDeserializer<io::OdometryMsg>::create(*p);
    auto health = io::DdsDeserializer<io::HealthSample>::create(*p);
    if (!cloud || !livox || !imu || !odom || !health) std::abort();
    return std::unique_ptr<Decoders>(
        new Decoders{std::move(p).value(), std::move(cloud).value(), std::move(livox).value(),
                     std::move(imu).value(), std::move(odom).value(), std::move(health).value()});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::unique_ptr<Decoders> d = make_decoders();
    if (size == 0) return 0;
    const std::uint8_t* bytes = data + 1;
    const std::size_t n = size - 1;
    io::DdsReaderLimits limits;
    limits.max_points = 20000;
    io::Diagnostics diag;
    core::Scan scan;
    switch (data[0] % 5) {
        case 0: {
            auto m = d->cloud.decode(bytes, n, limits);
            if (m) {
                if (m->width * static_cast<std::uint64_t>(m->height) > limits.max_points) {
                    std::abort();  // the limit must hold
                }
                io::decode_pointcloud2(*m, io::PreprocessConfig{}, "/points", &scan, &diag, true);
            }
            break;
        }
        case 1: {
            auto m = d->livox.decode(bytes, n, limits);
            if (m) io::decode_livox(*m, "/livox/lidar", &scan, &diag);
            break;
        }
        case 2: {
            auto m = d->imu.decode(bytes, n, limits);
            core::ImuSample s;
            if (m && io::decode_imu(*m, "/imu", &s, &diag)) {
                if (!s.acc_mps2.allFinite() || !s.gyr_radps.allFinite()) std::abort();
            }
            break;
        }
        case 3:
            (void)d->odom.decode(bytes, n, limits);
            break;
        default:
            (void)d->health.decode(bytes, n, limits);
            break;
    }
    return 0;
}
