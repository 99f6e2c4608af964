// Rows and cross checks of the config's `dds` section (the struct is DdsConfig in
// plumb/io/dds_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp.
#include "config_schema.hpp"

namespace plumb::io::config_detail {

void append_dds_rows(std::vector<KeySpec>* rows) { static_cast<void>(rows); }

bool check_dds(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    static_cast<void>(c);
    static_cast<void>(cc);
    static_cast<void>(err);
    return true;
}

}  // namespace plumb::io::config_detail
