// The domain registry. Cyclone creates a domain once per process; participants of the same id
// share it. The registry remembers which XML created it, so a second participant asking for
// another XML gets an error instead of silently running with the first one's settings.
#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "entity.hpp"

namespace plumb::io::dds_detail {
namespace {

struct DomainEntry {
    dds_entity_t handle = 0;  // 0: created implicitly by the first participant
    std::string config_xml;
    int refs = 0;
};

std::mutex& domain_mutex() {
    static std::mutex m;
    return m;
}
std::map<int, DomainEntry>& domains() {
    static std::map<int, DomainEntry> d;
    return d;
}

std::atomic<std::uint64_t> g_type_information_drops{0};

// Remote participants as Cyclone discovered them (DCPSParticipant), so the warning below can
// name the candidates: Cyclone's message carries no GUID.
struct RemotePeer {
    std::string name;  // PID_ENTITY_NAME, when the peer sends one (Fast DDS does)
    std::chrono::steady_clock::time_point seen;
};
std::mutex& peers_mutex() {
    static std::mutex m;
    return m;
}
std::map<std::string, RemotePeer>& peers() {  // by GUID, hex
    static std::map<std::string, RemotePeer> p;
    return p;
}

std::string guid_hex(const dds_guid_t& g) {
    char text[40];
    for (int i = 0; i < 16; ++i) std::snprintf(text + 2 * i, 3, "%02x", g.v[i]);
    return text;
}

// Listener on a participant's DCPSParticipant builtin reader; `arg` is that participant.
void on_participant_data(dds_entity_t reader, void* arg) {
    const auto self = static_cast<dds_entity_t>(reinterpret_cast<std::intptr_t>(arg));
    dds_guid_t own{};
    const bool have_own = dds_get_guid(self, &own) == DDS_RETCODE_OK;
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    for (;;) {
        const dds_return_t n = dds_take(reader, samples, infos, 8, 8);
        if (n <= 0) break;
        for (dds_return_t i = 0; i < n; ++i) {
            const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
            if (have_own && std::memcmp(p->key.v, own.v, 12) == 0) continue;
            const std::string key = guid_hex(p->key);
            const std::lock_guard<std::mutex> lock(peers_mutex());
            if (infos[i].instance_state != DDS_IST_ALIVE) {
                peers().erase(key);
                continue;
            }
            if (!infos[i].valid_data) continue;
            char* name = nullptr;
            RemotePeer& peer = peers()[key];
            if (p->qos != nullptr && dds_qget_entity_name(p->qos, &name) && name != nullptr) {
                peer.name = name;
            }
            if (name != nullptr) dds_free(name);
            peer.seen = std::chrono::steady_clock::now();
        }
        dds_return_loan(reader, samples, n);
    }
}

// "'name' (guid), ..." of the remote participants known now.
std::string known_peers() {
    const std::lock_guard<std::mutex> lock(peers_mutex());
    std::string out;
    for (const auto& [guid, peer] : peers()) {
        if (!out.empty()) out += ", ";
        out += "\"" + peer.name + "\" (" + guid + ")";
    }
    return out.empty() ? "none known" : out;
}

const char* vendor_name(unsigned major, unsigned minor) {
    if (major != 1) return "unknown vendor";
    switch (minor) {
        case 1:
            return "RTI Connext DDS";
        case 3:
            return "OpenDDS";
        case 15:
            return "eProsima Fast DDS";
        case 16:
            return "Eclipse Cyclone DDS";
        default:
            return "another DDS";
    }
}

// Cyclone's log and trace messages go to stderr as its default sink writes them (header, then
// the message, one a line; the same function is both sinks, so Cyclone writes a line once, and
// a trace the XML sends to a file comes here too). Warnings and errors are read twice: for the
// DDS Security refusal record (security.cpp), and for one that Cyclone cannot make clear:
// discovery data of a remote endpoint refused for its TypeInformation parameter. Cyclone logs
// "invalid parameter list (vendor 1.15, version 2.3): pid 75 (TYPE_INFORMATION) invalid, input =
// ..." and then drops the whole endpoint.
void log_sink(void*, const dds_log_data_t* d) {
    if (d == nullptr || d->message == nullptr) return;
    std::fwrite(d->message - d->hdrsize, 1, d->size + d->hdrsize, stderr);
    if (d->size == 0 || d->message[d->size - 1] != '\n') std::fputc('\n', stderr);
    if ((d->priority & (DDS_LC_WARNING | DDS_LC_ERROR)) == 0) return;
    note_security_log_line(d->message, d->size);
    const std::string m(d->message, d->size);
    if (m.find("(TYPE_INFORMATION)") == std::string::npos ||
        m.find("invalid parameter list") == std::string::npos) {
        return;
    }
    unsigned major = 0;
    unsigned minor = 0;
    const std::size_t v = m.find("(vendor ");
    if (v == std::string::npos ||
        std::sscanf(m.c_str() + v, "(vendor %u.%u", &major, &minor) != 2) {
        major = minor = 0;
    }
    const std::uint64_t n = g_type_information_drops.fetch_add(1) + 1;
    std::fprintf(stderr,
                 "plumb: WARNING: a remote DDS endpoint of %s (vendor id %u.%u) is ignored: its "
                 "discovery data carries XTypes TypeInformation (PID 0x75), which Cyclone DDS "
                 "0.10.2 cannot parse, so it never matches plumb and none of its data arrives "
                 "(%llu such endpoints so far). On the remote side, publish types without type "
                 "objects (fastddsgen without -typeobject, no dynamic types) or turn off sending "
                 "type information (io/src/dds/README.md, \"Fast DDS peers\"). Remote "
                 "participants (the endpoint belongs to one of them): %s.\n",
                 vendor_name(major, minor), major, minor, static_cast<unsigned long long>(n),
                 known_peers().c_str());
}

}  // namespace

void watch_remote_participants(dds_entity_t participant) {
    dds_listener_t* l =
        dds_create_listener(reinterpret_cast<void*>(static_cast<std::intptr_t>(participant)));
    dds_lset_data_available(l, &on_participant_data);
    // Deleted with the participant; without it the warning just names no candidates.
    (void)dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, l);
    dds_delete_listener(l);
}

namespace {
void install_log_sinks() {
    static std::once_flag sink_once;
    std::call_once(sink_once, [] {
        dds_set_log_sink(&log_sink, nullptr);
        dds_set_trace_sink(&log_sink, nullptr);
    });
}
}  // namespace

Status acquire_domain(int domain_id, const std::string& config_xml) {
    install_log_sinks();
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it != domains().end()) {
        if (it->second.config_xml != config_xml) {
            return Error{"DDS domain " + std::to_string(domain_id) +
                         " already runs in this process with config_xml \"" +
                         it->second.config_xml + "\"; a second participant asked for \"" +
                         config_xml + "\""};
        }
        ++it->second.refs;
        return Ok{};
    }
    DomainEntry entry;
    entry.config_xml = config_xml;
    entry.refs = 1;
    if (!config_xml.empty()) {
        if (!std::ifstream(config_xml).good()) {
            return Error{"cannot read Cyclone DDS XML file " + config_xml};
        }
        // Absolute, so the file:// URI does not depend on how Cyclone resolves relative ones.
        std::error_code ec;
        const std::string uri = "file://" + std::filesystem::absolute(config_xml, ec).string();
        const dds_entity_t d =
            dds_create_domain(static_cast<dds_domainid_t>(domain_id), uri.c_str());
        if (d < 0) {
            return Error{dds_error(("creating DDS domain " + std::to_string(domain_id) + " from " +
                                    config_xml)
                                       .c_str(),
                                   d) +
                         (d == DDS_RETCODE_PRECONDITION_NOT_MET
                              ? " (the domain exists already, created without this XML)"
                              : "")};
        }
        entry.handle = d;
    }
    domains().emplace(domain_id, std::move(entry));
    return Ok{};
}

Status acquire_domain_from_text(int domain_id, const std::string& name, const std::string& xml) {
    install_log_sinks();
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it != domains().end()) {
        if (it->second.config_xml != name) {
            return Error{"DDS domain " + std::to_string(domain_id) +
                         " already runs in this process with config_xml \"" +
                         it->second.config_xml + "\"; " + name + " needs it"};
        }
        ++it->second.refs;
        return Ok{};
    }
    // Cyclone takes XML text where it takes a URI; given a config, it does not read
    // CYCLONEDDS_URI for this domain.
    const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(domain_id), xml.c_str());
    if (d < 0) {
        return Error{dds_error(
            ("creating DDS domain " + std::to_string(domain_id) + " for " + name).c_str(), d)};
    }
    DomainEntry entry;
    entry.handle = d;
    entry.config_xml = name;
    entry.refs = 1;
    domains().emplace(domain_id, std::move(entry));
    return Ok{};
}

void release_domain(int domain_id) {
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it == domains().end() || --it->second.refs > 0) return;
    if (it->second.handle > 0) dds_delete(it->second.handle);
    domains().erase(it);
}

}  // namespace plumb::io::dds_detail

namespace plumb::io {
std::uint64_t dds_type_information_drops() { return dds_detail::g_type_information_drops.load(); }
}  // namespace plumb::io
