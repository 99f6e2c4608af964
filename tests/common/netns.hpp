// Runs a test binary in its own network namespace with only `lo`, up, so tests that use DDS
// never touch a real network and never see each other (ctest runs cases in parallel processes).
// Include it in a test file: the environment below moves the process before the first test,
// before any DDS entity exists. Tests run as root (CAP_SYS_ADMIN); when unshare is refused the
// run fails loudly rather than falling back to the host's network.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/private_netns.hpp"

namespace plumb::test {

class PrivateNetnsEnvironment : public ::testing::Environment {
  public:
    void SetUp() override {
        const std::string err = enter_private_netns();
        if (!err.empty()) {
            std::fprintf(stderr, "FATAL: no private network namespace: %s\n", err.c_str());
            FAIL() << "no private network namespace: " << err;
        }
    }
};

// Registered at static initialisation, so every binary that includes this header runs in its
// own namespace (gtest_main's RUN_ALL_TESTS sets it up before the first test).
inline ::testing::Environment* const kPrivateNetnsEnvironment =
    ::testing::AddGlobalTestEnvironment(new PrivateNetnsEnvironment);

// The loopback-only Cyclone configuration every DDS test uses.
inline std::string loopback_dds_xml() {
    return std::string(PLUMB_SOURCE_DIR) + "/config/cyclonedds-loopback.xml";
}

}  // namespace plumb::test
