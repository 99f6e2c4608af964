#include "plumb/bench/cli.hpp"

#include <cstdio>
#include <cstdlib>

namespace plumb::bench {

const char* option_value(int argc, char** argv, int* i, const char* cmd, const char* name) {
    if (*i + 1 >= argc) {
        std::fprintf(stderr, "plumb %s: %s needs a value\n", cmd, name);
        std::exit(2);
    }
    return argv[++*i];
}

bool apply_enclave_option(const char* cmd, const std::optional<std::string>& enclave,
                          io::DdsConfig* dds) {
    if (!enclave) return true;
    dds->security_enclave = *enclave;
    if (enclave->empty()) return true;
    const io::Status files = io::check_dds_enclave(*enclave);
    if (!files) std::fprintf(stderr, "plumb %s: --enclave: %s\n", cmd, files.error().c_str());
    return static_cast<bool>(files);
}

}  // namespace plumb::bench
