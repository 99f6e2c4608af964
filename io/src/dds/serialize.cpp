// dds_serialize: a message's bytes exactly as a writer puts them on the wire, for wire tests
// and tools.
#include <dds/ddsi/ddsi_serdata.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <utility>
#include <vector>

#include "entity.hpp"
#include "wire.hpp"

namespace plumb::io {

using dds_detail::dds_error;
using dds_detail::make_qos;
using dds_detail::make_topic;
using dds_detail::Wire;

template <class Msg>
Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant& participant,
                                                  const Msg& msg) {
    using W = Wire<Msg>;
    if (!participant.impl()) return Error{"dds_serialize on a moved-from participant"};
    // A topic of its own per call, so nothing else is read from it.
    static std::atomic<std::uint64_t> counter{0};
    const std::string name = "plumb_serialize_" + std::to_string(::getpid()) + "_" +
                             std::to_string(counter.fetch_add(1));
    const dds_entity_t pp = participant.impl()->handle;
    auto t = make_topic(pp, W::desc(), name);
    if (!t) return Error{t.error()};
    const DdsQos qos{true, false, 1};
    dds_qos_t* wq = make_qos(qos, true);
    dds_qos_t* rq = make_qos(qos, false);
    const dds_entity_t rd = dds_create_reader(pp, *t, rq, nullptr);
    const dds_entity_t wr = dds_create_writer(pp, *t, wq, nullptr);
    dds_delete_qos(wq);
    dds_delete_qos(rq);
    Expected<std::vector<std::uint8_t>> result = Error{"serialising: no sample came back"};
    typename W::Type w{};
    typename W::Scratch scratch;
    const Status converted = W::to_wire(msg, &w, &scratch);
    if (rd < 0 || wr < 0) {
        result = Error{dds_error("serialising: creating the endpoints", rd < 0 ? rd : wr)};
    } else if (!converted) {
        result = Error{converted.error()};
    } else if (const dds_return_t rc = dds_write(wr, &w); rc < 0) {
        result = Error{dds_error("serialising: writing", rc)};
    } else {
        // Local delivery is synchronous: the writer's serialised sample is in the reader now.
        ddsi_serdata* sd = nullptr;
        dds_sample_info_t info;
        if (dds_takecdr(rd, &sd, 1, &info, DDS_ANY_STATE) == 1 && sd != nullptr) {
            std::vector<std::uint8_t> bytes(ddsi_serdata_size(sd));
            ddsi_serdata_to_ser(sd, 0, bytes.size(), bytes.data());
            ddsi_serdata_unref(sd);
            result = std::move(bytes);
        }
    }
    if (wr > 0) dds_delete(wr);
    if (rd > 0) dds_delete(rd);
    dds_delete(*t);
    return result;
}

template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const PointCloud2Msg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const LivoxCustomMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&, const ImuMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const OdometryMsg&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const HealthSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const TransformSample&);
template Expected<std::vector<std::uint8_t>> dds_serialize(const DdsParticipant&,
                                                           const RegisteredCloudSample&);

}  // namespace plumb::io
