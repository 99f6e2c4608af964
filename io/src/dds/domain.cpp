// The domain registry. Cyclone creates a domain once per process; participants of the same id
// share it. The registry remembers which XML created it, so a second participant asking for
// another XML gets an error instead of silently running with the first one's settings.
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

}  // namespace

Status acquire_domain(int domain_id, const std::string& config_xml) {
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

void release_domain(int domain_id) {
    const std::lock_guard<std::mutex> lock(domain_mutex());
    auto it = domains().find(domain_id);
    if (it == domains().end() || --it->second.refs > 0) return;
    if (it->second.handle > 0) dds_delete(it->second.handle);
    domains().erase(it);
}

}  // namespace plumb::io::dds_detail
