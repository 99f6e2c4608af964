// Runs a test binary in its own network namespace with only `lo`, up, so tests that use DDS
// never touch a real network and never see each other (ctest runs cases in parallel processes).
// Include it in a test file: the environment below moves the process before the first test,
// before any DDS entity exists. Tests run as root (CAP_SYS_ADMIN); when unshare is refused the
// run fails loudly rather than falling back to the host's network.
#pragma once

#include <gtest/gtest.h>
#include <net/if.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace plumb::test {

// Moves the calling process (its main thread; threads started later inherit it) into a fresh
// network namespace and brings `lo` up. Returns "" on success, else what failed. Idempotent per
// process: a second call does nothing.
inline std::string enter_private_netns() {
    static std::string result = [] {
        if (::unshare(CLONE_NEWNET) != 0) {
            return std::string("unshare(CLONE_NEWNET) failed: ") + std::strerror(errno) +
                   " (DDS tests need root or CAP_SYS_ADMIN to get a private network)";
        }
        const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd < 0) return std::string("socket() in the new namespace: ") + std::strerror(errno);
        ifreq ifr{};
        std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
        std::string err;
        if (::ioctl(fd, SIOCGIFFLAGS, &ifr) != 0) {
            err = std::string("SIOCGIFFLAGS lo: ") + std::strerror(errno);
        } else {
            ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP | IFF_RUNNING);
            if (::ioctl(fd, SIOCSIFFLAGS, &ifr) != 0) {
                err = std::string("SIOCSIFFLAGS lo up: ") + std::strerror(errno);
            }
        }
        ::close(fd);
        return err;
    }();
    return result;
}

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
