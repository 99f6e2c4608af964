// Rows and cross checks of the config's `service` section (the struct is ServiceConfig in
// plumb/io/service_config.hpp). The walker, types and messages live in config.cpp and
// config_schema.hpp.
#include "config_schema.hpp"

namespace plumb::io::config_detail {

void append_service_rows(std::vector<KeySpec>* rows) { static_cast<void>(rows); }

bool check_service(const PlumbConfig& c, const CrossCheck& cc, ConfigError* err) {
    static_cast<void>(c);
    static_cast<void>(cc);
    static_cast<void>(err);
    return true;
}

}  // namespace plumb::io::config_detail
