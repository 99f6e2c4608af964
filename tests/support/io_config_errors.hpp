// The config error check (tests/common/config_expect.hpp) bound to the origin file name that
// every refusal of one test file parses as: expect_error(yaml, key, line, fragment).
#pragma once

#include <string>
#include <utility>

#include "common/config_expect.hpp"

namespace plumb::test {

class ConfigErrorCheck {
  public:
    explicit ConfigErrorCheck(std::string origin) : origin_(std::move(origin)) {}
    void operator()(const std::string& yaml, const std::string& key, int line,
                    const std::string& fragment) const {
        expect_config_error(origin_, yaml, key, line, fragment);
    }

  private:
    std::string origin_;
};

}  // namespace plumb::test
