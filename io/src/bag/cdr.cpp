// rosbag2's CDR payloads through the DDS side's generated types: DdsDeserializer<Msg> (Cyclone's
// own serdata path, which validates the CDR, then the reader's conversion) to read, and
// dds_serialize (what a DdsWriter puts on the wire) to write. Both need a DDS participant; one
// is created on first use and shared: DdsParticipant::create_private(), which never goes on
// the network. A mutex serialises the codec: a DdsDeserializer reuses one wire sample.
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "plumb/io/rosbag2.hpp"
#include "rosbag2.hpp"

#ifdef PLUMB_BAG_HAVE_CDR
#include "plumb/io/dds.hpp"
#endif

namespace plumb::io {
namespace {

std::mutex& codec_mutex() {
    static std::mutex m;
    return m;
}

#ifdef PLUMB_BAG_HAVE_CDR
struct Codec {
    DdsParticipant participant;
    std::optional<DdsDeserializer<PointCloud2Msg>> cloud;
    std::optional<DdsDeserializer<LivoxCustomMsg>> livox;
    std::optional<DdsDeserializer<ImuMsg>> imu;
    std::optional<DdsDeserializer<OdometryMsg>> odom;
    std::optional<DdsDeserializer<PoseStampedMsg>> pose;
};

// The shared codec, created on first use (caller holds codec_mutex()). Never destroyed: the
// DDS side's domain registry is a static of its own, which may be gone by the time a static
// here would be destroyed (a crash at exit); Cyclone cleans up its entities at exit itself.
Expected<Codec*> codec() {
    static Codec* c = nullptr;
    static std::string failed;
    if (c != nullptr) return c;
    if (!failed.empty()) return Error{failed};
    auto p = DdsParticipant::create_private();
    if (!p) {
        failed = "no DDS participant for the CDR codec: " + p.error();
        return Error{failed};
    }
    c = new Codec{std::move(p).value(), {}, {}, {}, {}, {}};  // NOLINT: see above
    return c;
}

template <class Msg>
bool decode_with(std::optional<DdsDeserializer<Msg>> Codec::*member,
                 const std::vector<std::uint8_t>& raw, Msg* out, std::string* why) {
    const std::lock_guard<std::mutex> lock(codec_mutex());
    auto c = codec();
    if (!c) {
        *why = c.error();
        return false;
    }
    auto& d = (*c)->*member;
    if (!d) {
        auto made = DdsDeserializer<Msg>::create((*c)->participant);
        if (!made) {
            *why = made.error();
            return false;
        }
        d.emplace(std::move(made).value());
    }
    return d->decode_into(raw.data(), raw.size(), out, why);
}

template <class Msg>
Expected<std::vector<std::uint8_t>> encode_with(const Msg& msg) {
    const std::lock_guard<std::mutex> lock(codec_mutex());
    auto c = codec();
    if (!c) return Error{c.error()};
    return dds_serialize((*c)->participant, msg);
}
#endif

}  // namespace

bool rosbag2_cdr_available() {
#ifdef PLUMB_BAG_HAVE_CDR
    return true;
#else
    return false;
#endif
}

namespace bag_detail {

#ifdef PLUMB_BAG_HAVE_CDR
bool cdr_decode(const std::vector<std::uint8_t>& raw, PointCloud2Msg* out, std::string* why) {
    return decode_with(&Codec::cloud, raw, out, why);
}
bool cdr_decode(const std::vector<std::uint8_t>& raw, LivoxCustomMsg* out, std::string* why) {
    return decode_with(&Codec::livox, raw, out, why);
}
bool cdr_decode(const std::vector<std::uint8_t>& raw, ImuMsg* out, std::string* why) {
    return decode_with(&Codec::imu, raw, out, why);
}
bool cdr_decode(const std::vector<std::uint8_t>& raw, OdometryMsg* out, std::string* why) {
    return decode_with(&Codec::odom, raw, out, why);
}
bool cdr_decode(const std::vector<std::uint8_t>& raw, PoseStampedMsg* out, std::string* why) {
    return decode_with(&Codec::pose, raw, out, why);
}
Expected<std::vector<std::uint8_t>> cdr_encode(const PointCloud2Msg& m) { return encode_with(m); }
Expected<std::vector<std::uint8_t>> cdr_encode(const LivoxCustomMsg& m) { return encode_with(m); }
Expected<std::vector<std::uint8_t>> cdr_encode(const ImuMsg& m) { return encode_with(m); }
Expected<std::vector<std::uint8_t>> cdr_encode(const OdometryMsg& m) { return encode_with(m); }
Expected<std::vector<std::uint8_t>> cdr_encode(const PoseStampedMsg& m) { return encode_with(m); }
#else
namespace {
constexpr const char* kNoCdr =
    "CDR needs plumb_io_dds (this build has no Cyclone DDS; scripts/setup.sh installs it)";
template <class Msg>
bool no_decode(Msg*, std::string* why) {
    *why = kNoCdr;
    return false;
}
}  // namespace
bool cdr_decode(const std::vector<std::uint8_t>&, PointCloud2Msg* o, std::string* w) {
    return no_decode(o, w);
}
bool cdr_decode(const std::vector<std::uint8_t>&, LivoxCustomMsg* o, std::string* w) {
    return no_decode(o, w);
}
bool cdr_decode(const std::vector<std::uint8_t>&, ImuMsg* o, std::string* w) {
    return no_decode(o, w);
}
bool cdr_decode(const std::vector<std::uint8_t>&, OdometryMsg* o, std::string* w) {
    return no_decode(o, w);
}
bool cdr_decode(const std::vector<std::uint8_t>&, PoseStampedMsg* o, std::string* w) {
    return no_decode(o, w);
}
Expected<std::vector<std::uint8_t>> cdr_encode(const PointCloud2Msg&) { return Error{kNoCdr}; }
Expected<std::vector<std::uint8_t>> cdr_encode(const LivoxCustomMsg&) { return Error{kNoCdr}; }
Expected<std::vector<std::uint8_t>> cdr_encode(const ImuMsg&) { return Error{kNoCdr}; }
Expected<std::vector<std::uint8_t>> cdr_encode(const OdometryMsg&) { return Error{kNoCdr}; }
Expected<std::vector<std::uint8_t>> cdr_encode(const PoseStampedMsg&) { return Error{kNoCdr}; }
#endif

}  // namespace bag_detail
}  // namespace plumb::io
