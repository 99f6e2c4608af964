// DdsWriter: converts a plain message into its wire struct (borrowing the message's buffers) and
// writes it.
#include <algorithm>
#include <mutex>
#include <string>
#include <utility>

#include "entity.hpp"
#include "wire.hpp"

namespace plumb::io {

using dds_detail::dds_error;
using dds_detail::make_qos;
using dds_detail::make_topic;
using dds_detail::poll_until;
using dds_detail::topic_type_name;
using dds_detail::Wire;

template <class Msg>
struct DdsWriter<Msg>::Impl {
    using W = Wire<Msg>;
    std::shared_ptr<DdsParticipant::Impl> participant;
    std::string topic;
    dds_entity_t topic_handle = 0;
    dds_entity_t writer = 0;
    std::mutex mutex;  // guards scratch
    typename W::Scratch scratch;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (writer > 0 && participant) participant->remove_endpoint(writer, false);
        if (writer > 0) dds_delete(writer);
        if (topic_handle > 0) dds_delete(topic_handle);
    }
};

template <class Msg>
Expected<DdsWriter<Msg>> DdsWriter<Msg>::create(const DdsParticipant& participant,
                                                const std::string& topic, const DdsQos& qos) {
    if (!participant.impl()) return Error{"DDS writer on a moved-from participant"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    impl->topic = topic;
    auto t = make_topic(impl->participant->handle, Impl::W::desc(), topic);
    if (!t) return Error{t.error()};
    impl->topic_handle = *t;
    dds_qos_t* q = make_qos(qos);
    if (impl->participant->ros2_graph) {
        dds_detail::set_type_hash_user_data(q, Impl::W::desc()->m_typename);
    }
    const dds_entity_t wr =
        dds_create_writer(impl->participant->handle, impl->topic_handle, q, nullptr);
    dds_delete_qos(q);
    if (wr < 0) {
        return Error{dds_error(("creating a DDS writer on \"" + topic + "\"").c_str(), wr)};
    }
    impl->writer = wr;
    impl->participant->add_endpoint(wr, false);
    return DdsWriter(std::move(impl));
}

template <class Msg>
Status DdsWriter<Msg>::write(const Msg& msg) {
    const std::lock_guard<std::mutex> lock(impl_->mutex);
    typename Impl::W::Type w{};
    const Status converted = Impl::W::to_wire(msg, &w, &impl_->scratch);
    if (!converted) return Error{impl_->topic + ": " + converted.error()};
    const dds_return_t rc = dds_write(impl_->writer, &w);
    if (rc < 0) return Error{dds_error(("writing to \"" + impl_->topic + "\"").c_str(), rc)};
    return Ok{};
}

template <class Msg>
DdsWriter<Msg>::DdsWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
template <class Msg>
DdsWriter<Msg>::DdsWriter(DdsWriter&&) noexcept = default;
template <class Msg>
DdsWriter<Msg>& DdsWriter<Msg>::operator=(DdsWriter&&) noexcept = default;
template <class Msg>
DdsWriter<Msg>::~DdsWriter() = default;

template <class Msg>
const std::string& DdsWriter<Msg>::topic() const {
    return impl_->topic;
}
template <class Msg>
std::string DdsWriter<Msg>::type_name() const {
    return topic_type_name(impl_->topic_handle);
}
template <class Msg>
std::size_t DdsWriter<Msg>::matched_readers() const {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(impl_->writer, &st) < 0) return 0;
    return st.current_count;
}
template <class Msg>
bool DdsWriter<Msg>::wait_for_readers(std::size_t n, double timeout_s) const {
    return poll_until(timeout_s, [&] { return matched_readers() >= n; });
}
template <class Msg>
bool DdsWriter<Msg>::wait_for_acks(double timeout_s) const {
    const auto timeout_ns = static_cast<dds_duration_t>(std::max(0.0, timeout_s) * 1e9);
    return dds_wait_for_acks(impl_->writer, timeout_ns) == DDS_RETCODE_OK;
}

template class DdsWriter<PointCloud2Msg>;
template class DdsWriter<LivoxCustomMsg>;
template class DdsWriter<ImuMsg>;
template class DdsWriter<OdometryMsg>;
template class DdsWriter<HealthSample>;
template class DdsWriter<TransformSample>;
template class DdsWriter<RegisteredCloudSample>;

}  // namespace plumb::io
