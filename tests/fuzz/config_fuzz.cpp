// The YAML config loader: the input is a config file's text, parsed and validated as
// `plumb replay --config` and plumbd load it (includes resolved beside the shipped configs).
// An accepted config dumps and re-parses to an equal dump; anything else is an error message.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "plumb/io/config.hpp"

using namespace plumb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const std::string origin = std::string(PLUMB_SOURCE_DIR) + "/config/fuzz.yaml";
    auto config = io::parse_config(text, origin);
    if (!config) {
        if (config.error().empty()) std::abort();  // every refusal says why
        return 0;
    }
    const std::string dump = io::dump_config(*config);
    auto again = io::parse_config(dump, origin);
    if (!again || io::dump_config(*again) != dump) std::abort();
    return 0;
}
