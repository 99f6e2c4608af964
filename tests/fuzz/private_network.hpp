// A private network namespace with loopback up, for the targets that start Cyclone DDS: they
// then never send to the host's real network. Best effort: without the privilege to unshare
// (not root), the process stays where it is and the loopback-only Cyclone configuration keeps
// traffic on `lo`.
#pragma once

#include <net/if.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

namespace plumb::fuzz {

inline void enter_private_network() {
    if (::unshare(CLONE_NEWNET) != 0) return;
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return;
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
    if (::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0) {
        ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP | IFF_RUNNING);
        (void)::ioctl(fd, SIOCSIFFLAGS, &ifr);
    }
    ::close(fd);
}

}  // namespace plumb::fuzz
