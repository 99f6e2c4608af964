// DdsReader: a Cyclone reader whose listener takes samples into reused wire buffers, converts
// them and hands them to the callback.
#include <dds/ddsi/ddsi_serdata.h>

#include <cstring>
#include <mutex>
#include <string>
#include <utility>

#include "entity.hpp"
#include "wire.hpp"

namespace plumb::io {

using dds_detail::dds_error;
using dds_detail::IsPerElement;
using dds_detail::make_qos;
using dds_detail::make_topic;
using dds_detail::poll_until;
using dds_detail::Rejection;
using dds_detail::topic_type_name;
using dds_detail::Wire;

template <class Msg>
struct DdsReader<Msg>::Impl {
    using W = Wire<Msg>;
    static constexpr std::uint32_t kBatch = 32;

    std::shared_ptr<DdsParticipant::Impl> participant;  // outlives the entities below
    std::string topic;
    dds_entity_t topic_handle = 0;
    dds_entity_t reader = 0;
    Callback callback;
    DdsReaderLimits limits;

    std::mutex take_mutex;  // one take-convert-deliver pass at a time; guards `scratch`
    Msg scratch;            // reused, so steady-state samples reuse its buffers
    // Our own wire samples, taken into instead of Cyclone's loan. A loan's sequences are freed
    // when it is returned, so every large cloud would be deserialised into freshly allocated
    // memory, and on a VM first-touch page faults on 3 MB cost several milliseconds. Taken
    // into these, Cyclone reuses a sequence buffer that is already large enough.
    void* wire[kBatch] = {};
    mutable std::mutex stats_mutex;
    DdsReaderStats stats;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (reader > 0 && participant) participant->remove_endpoint(reader, true);
        // Deleting the reader waits for a running listener callback to return.
        if (reader > 0) dds_delete(reader);
        if (topic_handle > 0) dds_delete(topic_handle);
        for (void*& w : wire) {
            if (w != nullptr) dds_sample_free(w, W::desc(), DDS_FREE_ALL);
            w = nullptr;
        }
    }

    static void on_data_available(dds_entity_t rd, void* arg) {
        static_cast<Impl*>(arg)->take_all(rd);
    }

    // false: the sample was refused (malformed, beyond capacity).
    bool deliver(const typename W::Type& w) {
        if constexpr (IsPerElement<W>::value) {
            const std::uint32_t n = W::elements(w);
            for (std::uint32_t i = 0; i < n; ++i) {
                W::element_from_wire(w, i, &scratch);
                callback(scratch);
            }
            const std::lock_guard<std::mutex> lock(stats_mutex);
            ++stats.received;
            stats.delivered += n;
            return true;
        } else {
            Rejection r;
            const bool ok = W::from_wire(w, limits, &scratch, &r);
            {
                const std::lock_guard<std::mutex> lock(stats_mutex);
                ++stats.received;
                if (ok) {
                    ++stats.delivered;
                } else {
                    ++stats.dropped;
                    ++stats.rejected[r.reason];
                    stats.last_rejection = topic + ": " + r.reason + ": " + r.detail;
                    if (limits.dropped_counter != nullptr) {
                        limits.dropped_counter->fetch_add(1, std::memory_order_relaxed);
                    }
                }
            }
            if (ok) callback(scratch);
            return ok;
        }
    }

    void count_rejection(const char* reason, const std::string& detail) {
        const std::lock_guard<std::mutex> lock(stats_mutex);
        ++stats.received;
        ++stats.dropped;
        ++stats.rejected[reason];
        stats.last_rejection = topic + ": " + reason + ": " + detail;
        if (limits.dropped_counter != nullptr) {
            limits.dropped_counter->fetch_add(1, std::memory_order_relaxed);
        }
    }

    // Takes the serialised samples and turns them into wire samples here instead of in
    // dds_take, so that a sample whose encapsulation is not plain CDR never reaches Cyclone's
    // to_sample (a writer may announce XCDR1 and send XCDR2 bytes; see plain_cdr_header).
    void take_all(dds_entity_t rd) {
        const std::lock_guard<std::mutex> lock(take_mutex);
        dds_sample_info_t infos[kBatch];
        ddsi_serdata* sds[kBatch];
        for (;;) {
            const dds_return_t n = dds_takecdr(rd, sds, kBatch, infos, DDS_ANY_STATE);
            if (n <= 0) break;
            for (dds_return_t i = 0; i < n; ++i) {
                ddsi_serdata* sd = sds[i];
                if (sd == nullptr) continue;
                if (infos[i].valid_data) take_one(sd, wire[i]);
                ddsi_serdata_unref(sd);
            }
        }
    }

    void take_one(ddsi_serdata* sd, void* w) {
        std::uint8_t header[4] = {};
        const std::size_t size = ddsi_serdata_size(sd);
        if (size >= sizeof header) ddsi_serdata_to_ser(sd, 0, sizeof header, header);
        std::string why;
        if (!dds_detail::plain_cdr_header(header, size, &why)) {
            count_rejection("encapsulation", why);
            return;
        }
        // Cyclone reads into the wire sample's sequences and strings, growing only what is
        // too small (as dds_take with our own buffers does).
        const bool read = ddsi_serdata_to_sample(sd, w, nullptr, nullptr);
        if (!read || !deliver(*static_cast<const typename W::Type*>(w))) {
            if (!read) count_rejection("cdr", "Cyclone could not turn the bytes into a sample");
            // A refused sample (an oversized cloud, say) does not keep its buffers.
            dds_sample_free(w, W::desc(), DDS_FREE_CONTENTS);
            std::memset(w, 0, sizeof(typename W::Type));
        }
    }
};

template <class Msg>
Expected<DdsReader<Msg>> DdsReader<Msg>::create(const DdsParticipant& participant,
                                                const std::string& topic, const DdsQos& qos,
                                                Callback callback, const DdsReaderLimits& limits) {
    if (!participant.impl()) return Error{"DDS reader on a moved-from participant"};
    if (!callback) return Error{"DDS reader on \"" + topic + "\" without a callback"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    impl->topic = topic;
    impl->callback = std::move(callback);
    impl->limits = limits;
    auto t = make_topic(impl->participant->handle, Impl::W::desc(), topic);
    if (!t) return Error{t.error()};
    impl->topic_handle = *t;
    for (void*& w : impl->wire) {
        w = dds_alloc(sizeof(typename Impl::W::Type));
        if (w == nullptr) return Error{"DDS reader on \"" + topic + "\": out of memory"};
        std::memset(w, 0, sizeof(typename Impl::W::Type));  // empty strings and sequences
    }

    dds_qos_t* q = make_qos(qos);
    if (impl->participant->ros2_graph) {
        dds_detail::set_type_hash_user_data(q, Impl::W::desc()->m_typename);
    }
    dds_listener_t* listener = dds_create_listener(impl.get());
    dds_lset_data_available(listener, &Impl::on_data_available);
    const dds_entity_t rd =
        dds_create_reader(impl->participant->handle, impl->topic_handle, q, listener);
    dds_delete_listener(listener);
    dds_delete_qos(q);
    if (rd < 0) {
        return Error{dds_error(("creating a DDS reader on \"" + topic + "\"").c_str(), rd)};
    }
    impl->reader = rd;
    impl->participant->add_endpoint(rd, true);
    // Samples that arrived between creation and now (transient-local history) may have been
    // signalled before the listener saw them: take them once.
    impl->take_all(rd);
    return DdsReader(std::move(impl));
}

template <class Msg>
DdsReader<Msg>::DdsReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
template <class Msg>
DdsReader<Msg>::DdsReader(DdsReader&&) noexcept = default;
template <class Msg>
DdsReader<Msg>& DdsReader<Msg>::operator=(DdsReader&&) noexcept = default;
template <class Msg>
DdsReader<Msg>::~DdsReader() = default;

template <class Msg>
const std::string& DdsReader<Msg>::topic() const {
    return impl_->topic;
}
template <class Msg>
std::string DdsReader<Msg>::type_name() const {
    return topic_type_name(impl_->topic_handle);
}
template <class Msg>
DdsReaderStats DdsReader<Msg>::stats() const {
    const std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    return impl_->stats;
}
template <class Msg>
std::size_t DdsReader<Msg>::matched_writers() const {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(impl_->reader, &st) < 0) return 0;
    return st.current_count;
}
template <class Msg>
bool DdsReader<Msg>::wait_for_writers(std::size_t n, double timeout_s) const {
    return poll_until(timeout_s, [&] { return matched_writers() >= n; });
}

template class DdsReader<PointCloud2Msg>;
template class DdsReader<LivoxCustomMsg>;
template class DdsReader<ImuMsg>;
template class DdsReader<OdometryMsg>;
template class DdsReader<HealthSample>;
template class DdsReader<TransformSample>;

}  // namespace plumb::io
