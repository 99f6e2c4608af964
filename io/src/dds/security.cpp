// DDS Security (DESIGN.md §8): a participant secured from an SROS2 enclave directory, and the
// record of remote participants that Cyclone's security plugins refused.
//
// Cyclone reports a refused handshake or permissions check only as a warning in its log, and
// only on the side that refuses. plumb's log sink (domain.cpp) hands every warning and error to
// note_security_log_line: the lines that say a remote participant was refused are counted by
// reason and kept (bounded) for the service to report.
#include <dds/dds.h>
#include <dds/security/dds_security_api_defs.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "entity.hpp"

namespace plumb::io {

namespace {

// --- the refusal record ---

struct SecurityRecord {
    std::atomic<std::uint64_t> refused{0};
    std::array<std::atomic<std::uint64_t>, kDdsRefusalReasons> by_reason{};
    std::mutex mutex;
    std::deque<DdsSecurityEvent> events;  // at most kMaxEvents, oldest dropped
    // Remotes already refused by a logged reason (bounded), so the discovery watch does not
    // refuse them a second time as merely unauthenticated.
    std::set<std::string> named;
};

constexpr std::size_t kMaxEvents = 64;

SecurityRecord& record() {
    static SecurityRecord r;
    return r;
}

bool contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

// What a Cyclone warning says about a refused remote participant; false when the line is not
// about one. The phrases are those of Cyclone 0.10's handshake and access control ("Begin
// handshake reply failed: Certificate not valid: ...", "Could not get remote participant ...
// permissions from plugin: ...", the remote reader/writer permission checks). A failure of our
// own credentials says "local" and is not a refusal of a peer (the participant is not created).
bool classify(const std::string& line, DdsRefusal* reason) {
    if (contains(line, "validating local") || contains(line, "local identity") ||
        contains(line, "local permission") || contains(line, "local participant")) {
        return false;
    }
    const bool remote = contains(line, "remote") || contains(line, "Remote");
    const bool handshake = contains(line, "handshake") || contains(line, "Handshake");
    if (!remote && !handshake) return false;
    if (contains(line, "permissions from plugin") || contains(line, "ermissions token") ||
        contains(line, "ermissions credential") || contains(line, "overnance")) {
        *reason = DdsRefusal::kInvalidPermissions;
    } else if (contains(line, "expired") || contains(line, "not yet valid")) {
        *reason = DdsRefusal::kExpiredIdentity;
    } else if (contains(line, "ertificate") || contains(line, "dentity")) {
        *reason = DdsRefusal::kUntrustedIdentity;
    } else if (contains(line, "ermission") || contains(line, "not allowed") ||
               contains(line, "denied")) {
        *reason = DdsRefusal::kAccessDenied;
    } else if (handshake && (contains(line, "failed") || contains(line, "Failed"))) {
        *reason = DdsRefusal::kHandshakeFailed;
    } else {
        return false;
    }
    return true;
}

// The remote participant's GUID as Cyclone prints it (x:x:x:x), or failing that the subject of
// the certificate the line names, or "".
std::string remote_name(const std::string& line) {
    for (const char* key : {"rguid=", "remote participant ", "proxypp "}) {
        const std::size_t at = line.find(key);
        if (at == std::string::npos) continue;
        std::size_t i = at + std::strlen(key);
        const std::size_t start = i;
        int colons = 0;
        while (i < line.size() && (std::isxdigit(static_cast<unsigned char>(line[i])) != 0 ||
                                   (line[i] == ':' && colons < 3))) {
            if (line[i] == ':') ++colons;
            ++i;
        }
        if (colons == 3 && i > start) return line.substr(start, i - start);
    }
    const std::size_t subject = line.find("subject: ");
    if (subject != std::string::npos) {
        std::size_t end = subject + 9;
        while (end < line.size() && line[end] != '(' && line[end] != '\n' && line[end] != ';')
            ++end;
        return line.substr(subject + 9, end - subject - 9);
    }
    return {};
}

void record_refusal(DdsRefusal reason, std::string remote, std::string detail) {
    SecurityRecord& r = record();
    r.refused.fetch_add(1, std::memory_order_relaxed);
    r.by_reason[static_cast<std::size_t>(reason)].fetch_add(1, std::memory_order_relaxed);
    const std::lock_guard<std::mutex> lock(r.mutex);
    if (r.events.size() >= kMaxEvents) {
        r.events.pop_front();
    }
    if (reason != DdsRefusal::kNotAuthenticated && !remote.empty() && r.named.size() < 4096) {
        r.named.insert(remote);
    }
    r.events.push_back(DdsSecurityEvent{reason, std::move(remote), std::move(detail)});
}

bool already_named(const std::string& remote) {
    SecurityRecord& r = record();
    const std::lock_guard<std::mutex> lock(r.mutex);
    return r.named.count(remote) != 0;
}

void note_line(const char* text, std::size_t size) {
    std::string line(text, size);
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    for (char& c : line) {
        if (c == '\n') c = ' ';  // OpenSSL's error stack comes on a second line
    }
    DdsRefusal reason = DdsRefusal::kHandshakeFailed;
    if (!classify(line, &reason)) return;
    std::string remote = remote_name(line);
    record_refusal(reason, std::move(remote), std::move(line));
}

std::string file_uri(const std::string& dir, const char* name) {
    std::error_code ec;
    return "file:" + std::filesystem::absolute(std::filesystem::path(dir) / name, ec).string();
}

}  // namespace

const char* to_string(DdsRefusal reason) noexcept {
    switch (reason) {
        case DdsRefusal::kUntrustedIdentity:
            return "untrusted_identity";
        case DdsRefusal::kExpiredIdentity:
            return "expired_identity";
        case DdsRefusal::kInvalidPermissions:
            return "invalid_permissions";
        case DdsRefusal::kAccessDenied:
            return "access_denied";
        case DdsRefusal::kHandshakeFailed:
            return "handshake_failed";
        case DdsRefusal::kNotAuthenticated:
            return "not_authenticated";
    }
    return "unknown";
}

DdsSecurityStats dds_security_stats() {
    DdsSecurityStats s;
    SecurityRecord& r = record();
    s.refused = r.refused.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < kDdsRefusalReasons; ++i) {
        s.by_reason[i] = r.by_reason[i].load(std::memory_order_relaxed);
    }
    return s;
}

std::size_t take_dds_security_events(std::vector<DdsSecurityEvent>* out) {
    SecurityRecord& r = record();
    const std::lock_guard<std::mutex> lock(r.mutex);
    const std::size_t n = r.events.size();
    for (auto& e : r.events) out->push_back(std::move(e));
    r.events.clear();
    return n;
}

void note_dds_log_line_for_test(const std::string& line) { note_line(line.data(), line.size()); }

namespace dds_detail {

void note_security_log_line(const char* text, std::size_t size) { note_line(text, size); }

dds_qos_t* make_participant_qos(const DdsConfig& cfg) {
    if (cfg.security_enclave.empty()) return nullptr;
    dds_qos_t* qos = dds_create_qos();
    const std::string& d = cfg.security_enclave;
    // The plugins Debian's Cyclone ships (libddsc0debian/libdds_security_*.so, found by
    // Cyclone's own library search): PKI-DH authentication, permissions access control and
    // AES-GCM cryptography.
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_LIBRARY_PATH, "dds_security_auth");
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_LIBRARY_INIT, "init_authentication");
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_LIBRARY_FINALIZE, "finalize_authentication");
    dds_qset_prop(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_PATH, "dds_security_crypto");
    dds_qset_prop(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_INIT, "init_crypto");
    dds_qset_prop(qos, DDS_SEC_PROP_CRYPTO_LIBRARY_FINALIZE, "finalize_crypto");
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_LIBRARY_PATH, "dds_security_ac");
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_LIBRARY_INIT, "init_access_control");
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_LIBRARY_FINALIZE, "finalize_access_control");
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_IDENTITY_CA, file_uri(d, "identity_ca.cert.pem").c_str());
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_IDENTITY_CERT, file_uri(d, "cert.pem").c_str());
    dds_qset_prop(qos, DDS_SEC_PROP_AUTH_PRIV_KEY, file_uri(d, "key.pem").c_str());
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_PERMISSIONS_CA,
                  file_uri(d, "permissions_ca.cert.pem").c_str());
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_GOVERNANCE, file_uri(d, "governance.p7s").c_str());
    dds_qset_prop(qos, DDS_SEC_PROP_ACCESS_PERMISSIONS, file_uri(d, "permissions.p7s").c_str());
    return qos;
}

}  // namespace dds_detail

// --- DdsSecurityWatch ---

namespace {

using WatchClock = std::chrono::steady_clock;

std::string guid_text(const dds_guid_t& g) {
    char buf[48];
    std::uint32_t w[4];
    for (int k = 0; k < 4; ++k) {
        w[k] = (std::uint32_t{g.v[4 * k]} << 24) | (std::uint32_t{g.v[4 * k + 1]} << 16) |
               (std::uint32_t{g.v[4 * k + 2]} << 8) | std::uint32_t{g.v[4 * k + 3]};
    }
    std::snprintf(buf, sizeof(buf), "%x:%x:%x:%x", w[0], w[1], w[2], w[3]);
    return buf;
}

}  // namespace

struct DdsSecurityWatch::Impl {
    struct Remote {
        WatchClock::time_point first_seen;
        bool reported = false;
    };
    std::shared_ptr<DdsParticipant::Impl> participant;  // keeps the participant alive
    dds_entity_t participants = 0, publications = 0, subscriptions = 0;
    dds_guid_t own{};
    double grace_s = 5.0;
    std::map<std::string, Remote> remotes;  // by GUID text, while discovered
    std::set<std::string> with_endpoints;   // participants whose endpoints we saw
    ~Impl() {
        for (dds_entity_t e : {participants, publications, subscriptions}) {
            if (e > 0) dds_delete(e);
        }
    }
    void take_endpoints(dds_entity_t reader) {
        for (;;) {
            void* samples[16] = {};
            dds_sample_info_t infos[16];
            const dds_return_t n = dds_take(reader, samples, infos, 16, 16);
            if (n <= 0) return;
            for (dds_return_t i = 0; i < n; ++i) {
                if (!infos[i].valid_data) continue;
                const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
                with_endpoints.insert(guid_text(e->participant_key));
            }
            dds_return_loan(reader, samples, n);
        }
    }
    void refuse(const std::string& guid, const Remote& r, const char* when) {
        if (already_named(guid)) return;  // Cyclone said why already
        const double age_s =
            std::chrono::duration<double>(WatchClock::now() - r.first_seen).count();
        char detail[160];
        std::snprintf(detail, sizeof(detail),
                      "discovered %.1f s ago, %s, no endpoint visible: never authenticated", age_s,
                      when);
        record_refusal(DdsRefusal::kNotAuthenticated, guid, detail);
    }
};

Expected<DdsSecurityWatch> DdsSecurityWatch::create(const DdsParticipant& participant,
                                                    double grace_s) {
    if (!participant.impl()) return Error{"DdsSecurityWatch: no participant"};
    auto impl = std::make_unique<Impl>();
    impl->participant = participant.impl();
    impl->grace_s = grace_s;
    const dds_entity_t pp = participant.impl()->handle;
    if (const dds_return_t rc = dds_get_guid(pp, &impl->own); rc < 0) {
        return Error{dds_detail::dds_error("reading the participant's GUID", rc)};
    }
    impl->participants = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
    impl->publications = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    impl->subscriptions =
        dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
    for (dds_entity_t e : {impl->participants, impl->publications, impl->subscriptions}) {
        if (e < 0) return Error{dds_detail::dds_error("creating a discovery reader", e)};
    }
    return DdsSecurityWatch(std::move(impl));
}

DdsSecurityWatch::DdsSecurityWatch(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsSecurityWatch::DdsSecurityWatch(DdsSecurityWatch&&) noexcept = default;
DdsSecurityWatch& DdsSecurityWatch::operator=(DdsSecurityWatch&&) noexcept = default;
DdsSecurityWatch::~DdsSecurityWatch() = default;

std::size_t DdsSecurityWatch::remote_participants() const {
    return impl_ ? impl_->remotes.size() : 0;
}

void DdsSecurityWatch::poll() {
    if (!impl_) return;
    Impl& w = *impl_;
    w.take_endpoints(w.publications);
    w.take_endpoints(w.subscriptions);
    const std::string own = guid_text(w.own);
    const auto now = WatchClock::now();
    for (;;) {
        void* samples[16] = {};
        dds_sample_info_t infos[16];
        const dds_return_t n = dds_take(w.participants, samples, infos, 16, 16);
        if (n <= 0) break;
        for (dds_return_t i = 0; i < n; ++i) {
            const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
            const std::string guid = guid_text(p->key);
            if (guid == own) continue;
            if (infos[i].instance_state == DDS_IST_ALIVE) {
                w.remotes.try_emplace(guid, Impl::Remote{now, false});
                continue;
            }
            // Gone. One that left unauthenticated after a second or more was refused too.
            auto it = w.remotes.find(guid);
            if (it == w.remotes.end()) continue;
            if (!it->second.reported && w.with_endpoints.count(guid) == 0 &&
                std::chrono::duration<double>(now - it->second.first_seen).count() >= 1.0) {
                w.refuse(guid, it->second, "then left");
            }
            w.with_endpoints.erase(guid);
            w.remotes.erase(it);
        }
        dds_return_loan(w.participants, samples, n);
    }
    for (auto& [guid, r] : w.remotes) {
        if (r.reported || w.with_endpoints.count(guid) != 0) continue;
        if (std::chrono::duration<double>(now - r.first_seen).count() < w.grace_s) continue;
        r.reported = true;
        w.refuse(guid, r, "still there");
    }
}

}  // namespace plumb::io
