// PID 1 of the CAN test VM (tests/can_vm/run_can_vm.sh): a static binary that is the whole
// userland. It mounts devtmpfs for a console, loads the CAN modules, creates vcan0 over
// rtnetlink (no iproute2 in the initramfs), runs the socket tests (can_vm_socket_test.cpp) and
// powers the machine off. The host script reads the result line from the serial console.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/mount.h>
#include <sys/reboot.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>

namespace {

// Loaded in dependency order (can-raw needs can, vcan needs can-dev).
constexpr const char* kModules[] = {"can", "can-raw", "can-dev", "vcan"};
constexpr const char* kInterface = "vcan0";
constexpr unsigned kCanFdMtu = 72;  // CANFD_MTU: lets vcan0 carry CAN FD frames too

double boot_s() {
    timespec ts{};
    ::clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

bool fail(const char* what) {
    std::printf("can_vm: %s: %s\n", what, std::strerror(errno));
    return false;
}

void console() {
    ::mkdir("/dev", 0755);
    if (::mount("devtmpfs", "/dev", "devtmpfs", 0, nullptr) != 0 && errno != EBUSY) return;
    const int fd = ::open("/dev/console", O_RDWR);
    if (fd < 0) return;
    ::dup2(fd, 0);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    if (fd > 2) ::close(fd);
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
}

bool load_modules() {
    for (const char* m : kModules) {
        const std::string path = std::string("/lib/can/") + m + ".ko";
        const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) return fail(path.c_str());
        const long rc = ::syscall(SYS_finit_module, fd, "", 0);
        const int err = errno;
        ::close(fd);
        if (rc != 0 && err != EEXIST) {
            errno = err;
            return fail(("finit_module " + path).c_str());
        }
    }
    return true;
}

void put_attr(nlmsghdr* nh, unsigned short type, const void* data, std::size_t len) {
    auto* a = reinterpret_cast<rtattr*>(reinterpret_cast<char*>(nh) + NLMSG_ALIGN(nh->nlmsg_len));
    a->rta_type = type;
    a->rta_len = static_cast<unsigned short>(RTA_LENGTH(len));
    if (len > 0) std::memcpy(RTA_DATA(a), data, len);
    nh->nlmsg_len = NLMSG_ALIGN(nh->nlmsg_len) + RTA_ALIGN(a->rta_len);
}

// ip link add vcan0 mtu 72 up type vcan
bool create_vcan() {
    alignas(nlmsghdr) char buf[512] = {};
    auto* nh = reinterpret_cast<nlmsghdr*>(buf);
    nh->nlmsg_len = NLMSG_LENGTH(sizeof(ifinfomsg));
    nh->nlmsg_type = RTM_NEWLINK;
    nh->nlmsg_flags = NLM_F_REQUEST | NLM_F_CREATE | NLM_F_EXCL | NLM_F_ACK;
    nh->nlmsg_seq = 1;
    auto* ifi = static_cast<ifinfomsg*>(NLMSG_DATA(nh));
    ifi->ifi_family = AF_UNSPEC;
    ifi->ifi_flags = IFF_UP;
    ifi->ifi_change = IFF_UP;
    put_attr(nh, IFLA_IFNAME, kInterface, std::strlen(kInterface) + 1);
    put_attr(nh, IFLA_MTU, &kCanFdMtu, sizeof(kCanFdMtu));
    auto* linkinfo =
        reinterpret_cast<rtattr*>(reinterpret_cast<char*>(nh) + NLMSG_ALIGN(nh->nlmsg_len));
    put_attr(nh, IFLA_LINKINFO, nullptr, 0);
    put_attr(nh, IFLA_INFO_KIND, "vcan", 4);
    linkinfo->rta_len = static_cast<unsigned short>(reinterpret_cast<char*>(nh) + nh->nlmsg_len -
                                                    reinterpret_cast<char*>(linkinfo));

    const int s = ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (s < 0) return fail("netlink socket");
    sockaddr_nl kernel{};
    kernel.nl_family = AF_NETLINK;
    if (::sendto(s, buf, nh->nlmsg_len, 0, reinterpret_cast<sockaddr*>(&kernel), sizeof(kernel)) <
        0) {
        ::close(s);
        return fail("RTM_NEWLINK");
    }
    alignas(nlmsghdr) char reply[1024];
    const ssize_t n = ::recv(s, reply, sizeof(reply), 0);
    ::close(s);
    if (n < static_cast<ssize_t>(NLMSG_LENGTH(sizeof(nlmsgerr)))) return fail("netlink ack");
    const auto* rh = reinterpret_cast<const nlmsghdr*>(reply);
    const auto* e = static_cast<const nlmsgerr*>(NLMSG_DATA(rh));
    if (rh->nlmsg_type == NLMSG_ERROR && e->error != 0) {
        errno = -e->error;
        return fail("create vcan0");
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    const bool init = ::getpid() == 1;
    if (init) console();
    std::printf("can_vm: init started %.3f s after boot\n", boot_s());
    // The serial log is read by a script and by people, not a terminal: no colour codes.
    testing::GTEST_FLAG(color) = "no";
    testing::InitGoogleTest(&argc, argv);
    int failed = 1;
    if (!init || (load_modules() && create_vcan())) {
        std::printf("can_vm: vcan0 up %.3f s after boot\n", boot_s());
        const int rc = RUN_ALL_TESTS();
        const testing::UnitTest& u = *testing::UnitTest::GetInstance();
        failed = u.failed_test_count();
        std::printf("CAN_VM_RESULT rc=%d passed=%d failed=%d\n", rc, u.successful_test_count(),
                    failed);
        if (rc != 0 && failed == 0) failed = 1;
    } else {
        std::printf("CAN_VM_RESULT setup failed\n");
    }
    std::fflush(stdout);
    if (!init) return failed == 0 ? 0 : 1;
    ::sync();
    ::reboot(RB_POWER_OFF);
    return 0;  // not reached: PID 1 must not exit (the kernel would panic)
}
