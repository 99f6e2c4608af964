// dds_serialize: a message's bytes exactly as a writer puts them on the wire, for wire tests
// and tools; DdsDeserializer: bytes back through Cyclone's deserialiser and the reader's
// conversion.
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "entity.hpp"
#include "wire.hpp"

namespace plumb::io {

using dds_detail::dds_error;
using dds_detail::make_qos;
using dds_detail::make_topic;
using dds_detail::Rejection;
using dds_detail::Wire;

namespace {

// A topic name of its own for each call, so nothing else is read from it.
std::string private_topic_name(const char* what) {
    static std::atomic<std::uint64_t> counter{0};
    return std::string("plumb_") + what + "_" + std::to_string(::getpid()) + "_" +
           std::to_string(counter.fetch_add(1));
}

// Writes `msg` through a local writer of `topic` and takes back the serialised sample that its
// local reader received (local delivery is synchronous). The caller owns the reference.
template <class Msg>
Expected<ddsi_serdata*> take_serialized(dds_entity_t pp, dds_entity_t topic, const Msg& msg,
                                        const char* what) {
    using W = Wire<Msg>;
    const DdsQos qos{true, false, 1};
    dds_qos_t* wq = make_qos(qos);
    dds_qos_t* rq = make_qos(qos);
    const dds_entity_t rd = dds_create_reader(pp, topic, rq, nullptr);
    const dds_entity_t wr = dds_create_writer(pp, topic, wq, nullptr);
    dds_delete_qos(wq);
    dds_delete_qos(rq);
    Expected<ddsi_serdata*> result = Error{std::string(what) + ": no sample came back"};
    typename W::Type w{};
    typename W::Scratch scratch;
    const Status converted = W::to_wire(msg, &w, &scratch);
    if (rd < 0 || wr < 0) {
        result = Error{
            dds_error((std::string(what) + ": creating the endpoints").c_str(), rd < 0 ? rd : wr)};
    } else if (!converted) {
        result = Error{converted.error()};
    } else if (const dds_return_t rc = dds_write(wr, &w); rc < 0) {
        result = Error{dds_error((std::string(what) + ": writing").c_str(), rc)};
    } else {
        ddsi_serdata* sd = nullptr;
        dds_sample_info_t info;
        if (dds_takecdr(rd, &sd, 1, &info, DDS_ANY_STATE) == 1 && sd != nullptr) result = sd;
    }
    if (wr > 0) dds_delete(wr);
    if (rd > 0) dds_delete(rd);
    return result;
}

}  // namespace

template <class Msg>
Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant& participant,
                                                  const Msg& msg) {
    if (!participant.impl()) return Error{"dds_serialize on a moved-from participant"};
    const dds_entity_t pp = participant.impl()->handle;
    auto t = make_topic(pp, Wire<Msg>::desc(), private_topic_name("serialize"));
    if (!t) return Error{t.error()};
    auto sd = take_serialized(pp, *t, msg, "serialising");
    dds_delete(*t);
    if (!sd) return Error{sd.error()};
    std::vector<std::uint8_t> bytes(ddsi_serdata_size(*sd));
    ddsi_serdata_to_ser(*sd, 0, bytes.size(), bytes.data());
    ddsi_serdata_unref(*sd);
    return bytes;
}

template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const PointCloud2Msg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const LivoxCustomMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&, const ImuMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const OdometryMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const PoseStampedMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const HealthSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const TransformSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const RegisteredCloudSample&);

template <class Msg>
struct DdsDeserializer<Msg>::Impl {
    using W = Wire<Msg>;
    std::shared_ptr<DdsParticipant::Impl> participant;  // keeps the domain alive
    dds_entity_t topic = 0;
    ddsi_sertype* type = nullptr;  // the topic's serialised type, one reference held
    // The wire sample Cyclone fills; mutable because decode() is logically const.
    mutable typename W::Type wire{};

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        reset_wire();
        if (type != nullptr) ddsi_sertype_unref(type);
        if (topic > 0) dds_delete(topic);
    }
    // Frees what Cyclone allocated in the wire sample and zeroes it (an empty sample).
    void reset_wire() const {
        dds_sample_free(&wire, W::desc(), DDS_FREE_CONTENTS);
        std::memset(static_cast<void*>(&wire), 0, sizeof(wire));
    }
};

template <class Msg>
Expected<DdsDeserializer<Msg>> DdsDeserializer<Msg>::create(const DdsParticipant& participant) {
    if (!participant.impl()) return Error{"DdsDeserializer on a moved-from participant"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    const dds_entity_t pp = participant.impl()->handle;
    auto t = make_topic(pp, Wire<Msg>::desc(), private_topic_name("deserialize"));
    if (!t) return Error{t.error()};
    impl->topic = *t;
    // The sertype is reached through a serialised sample: keep the type of a default message.
    auto sd = take_serialized(pp, impl->topic, Msg{}, "deserialiser");
    if (!sd) return Error{sd.error()};
    impl->type = ddsi_sertype_ref((*sd)->type);
    ddsi_serdata_unref(*sd);
    return DdsDeserializer(std::move(impl));
}

namespace dds_detail {

bool plain_cdr_header(const std::uint8_t* data, std::size_t size, std::string* why) {
    if (size < 4) {
        *why = "shorter than the 4-byte CDR encapsulation header";
        return false;
    }
    if (data[0] != 0x00 || (data[1] != 0x00 && data[1] != 0x01)) {
        char id[40];
        std::snprintf(id, sizeof id, "encapsulation 0x%02x%02x", data[0], data[1]);
        *why = std::string(id) + " is not plain CDR (0x0000 or 0x0001): refused";
        return false;
    }
    return true;
}

}  // namespace dds_detail

template <class Msg>
bool DdsDeserializer<Msg>::decode_into(const std::uint8_t* data, std::size_t size, Msg* out,
                                       std::string* why, const DdsReaderLimits& limits) const {
    using W = Wire<Msg>;
    if (!impl_) {
        *why = "decode on a moved-from DdsDeserializer";
        return false;
    }
    if (!dds_detail::plain_cdr_header(data, size, why)) return false;
    ddsrt_iovec_t iov;
    iov.iov_base = const_cast<std::uint8_t*>(data);  // NOLINT: Cyclone only reads it
    iov.iov_len = static_cast<ddsrt_iov_len_t>(size);
    ddsi_serdata* sd = ddsi_serdata_from_ser_iov(impl_->type, SDK_DATA, 1, &iov, size);
    if (sd == nullptr) {
        *why = "Cyclone refused the bytes: not valid CDR for the type";
        return false;
    }
    // The wire sample still holds the previous message's sequences and strings: Cyclone reads
    // into them, growing (reallocating) only what is too small.
    const bool read = ddsi_serdata_to_sample(sd, &impl_->wire, nullptr, nullptr);
    ddsi_serdata_unref(sd);
    if (!read) {
        // Whatever a failed read left in the sample is released; the next one starts empty.
        impl_->reset_wire();
        *why = "Cyclone could not turn the bytes into a sample";
        return false;
    }
    Rejection r;
    if (!W::from_wire(impl_->wire, limits, out, &r)) {
        *why = std::string(r.reason != nullptr ? r.reason : "refused") + ": " + r.detail;
        return false;
    }
    return true;
}

template <class Msg>
Expected<Msg> DdsDeserializer<Msg>::decode(const std::uint8_t* data, std::size_t size,
                                           const DdsReaderLimits& limits) const {
    Msg out{};
    std::string why;
    if (!decode_into(data, size, &out, &why, limits)) return Error{why};
    return out;
}

template <class Msg>
DdsDeserializer<Msg>::DdsDeserializer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
template <class Msg>
DdsDeserializer<Msg>::DdsDeserializer(DdsDeserializer&&) noexcept = default;
template <class Msg>
DdsDeserializer<Msg>& DdsDeserializer<Msg>::operator=(DdsDeserializer&&) noexcept = default;
template <class Msg>
DdsDeserializer<Msg>::~DdsDeserializer() = default;

template class DdsDeserializer<PointCloud2Msg>;
template class DdsDeserializer<LivoxCustomMsg>;
template class DdsDeserializer<ImuMsg>;
template class DdsDeserializer<OdometryMsg>;
template class DdsDeserializer<PoseStampedMsg>;
template class DdsDeserializer<HealthSample>;

}  // namespace plumb::io
