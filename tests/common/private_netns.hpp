// A fresh network namespace with only `lo`, up, for the calling process: what the DDS tests
// (netns.hpp) and the DDS fuzz target run in. No GoogleTest here, so the fuzz targets can use it.
#pragma once

#include <net/if.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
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

}  // namespace plumb::test
