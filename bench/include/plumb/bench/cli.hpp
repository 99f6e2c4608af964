// Small pieces every `plumb` subcommand's argument loop shares.
#pragma once

#include <optional>
#include <string>

#include "plumb/io/dds_config.hpp"

namespace plumb::bench {

// The value after option argv[*i] (advancing *i), or, when it is missing, a
// "plumb CMD: NAME needs a value" message and exit status 2.
const char* option_value(int argc, char** argv, int* i, const char* cmd, const char* name);

// `--enclave DIR` of the DDS tools: replaces dds.security.enclave ("" turns security off).
// False, after a "plumb CMD: --enclave: PATH: error: ..." message, when DIR is not an enclave.
bool apply_enclave_option(const char* cmd, const std::optional<std::string>& enclave,
                          io::DdsConfig* dds);

}  // namespace plumb::bench
