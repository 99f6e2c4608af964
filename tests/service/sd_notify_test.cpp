// The systemd notify protocol against a socket the test owns: path and abstract ('@') names,
// the datagrams' exact text, and plumbd itself under a fake NOTIFY_SOCKET with a watchdog:
// READY=1, WATCHDOG=1 kicks, STATUS= lines, then STOPPING=1 and exit 0 within a second of
// SIGTERM. plumbd runs in this test's private network namespace (its demo speaks DDS).
#include "plumb/service/sd_notify.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "common/netns.hpp"

namespace plumb::service {
namespace {

using Clock = std::chrono::steady_clock;

// A datagram socket bound to `name` (a path, or '@' + an abstract name).
class NotifyListener {
  public:
    explicit NotifyListener(const std::string& name) : name_(name) {
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        sockaddr_un addr{};
        addr.sun_family = AF_UNIX;
        std::memcpy(addr.sun_path, name.data(), name.size());
        const bool abstract = name[0] == '@';
        if (abstract) addr.sun_path[0] = '\0';
        if (!abstract) unlink(name.c_str());
        const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size() +
                                                (abstract ? 0 : 1));
        ok_ = bind(fd_, reinterpret_cast<sockaddr*>(&addr), len) == 0;
        timeval tv{0, 200000};
        setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    }
    ~NotifyListener() {
        close(fd_);
        if (name_[0] == '/') unlink(name_.c_str());
    }
    bool ok() const { return ok_; }
    // One datagram, "" after the 200 ms receive timeout.
    std::string receive() {
        char buf[4096];
        const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
        return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
    }

  private:
    std::string name_;
    int fd_ = -1;
    bool ok_ = false;
};

TEST(SdNotify, SendsExactDatagramsToAPathSocket) {
    const std::string path = "/tmp/plumb_notify_" + std::to_string(getpid()) + ".sock";
    NotifyListener l(path);
    ASSERT_TRUE(l.ok());
    SdNotifier n(path, 0);
    EXPECT_TRUE(n.enabled());
    ASSERT_TRUE(n.ready().ok());
    EXPECT_EQ(l.receive(), "READY=1");
    ASSERT_TRUE(n.status("10.0 Hz\nhealth OK").ok());
    EXPECT_EQ(l.receive(), "STATUS=10.0 Hz health OK");  // one line: no second assignment
    ASSERT_TRUE(n.watchdog().ok());
    EXPECT_EQ(l.receive(), "WATCHDOG=1");
    ASSERT_TRUE(n.stopping().ok());
    EXPECT_EQ(l.receive(), "STOPPING=1");
}

TEST(SdNotify, AbstractSocketNames) {
    const std::string name = "@plumb_notify_" + std::to_string(getpid());
    NotifyListener l(name);
    ASSERT_TRUE(l.ok());
    SdNotifier n(name, 0);
    ASSERT_TRUE(n.ready().ok());
    EXPECT_EQ(l.receive(), "READY=1");
}

TEST(SdNotify, DisabledWithoutSocketAndErrorsOnBadOnes) {
    SdNotifier off("", 0);
    EXPECT_FALSE(off.enabled());
    EXPECT_TRUE(off.ready().ok());
    SdNotifier relative("relative/path", 0);
    const auto st = relative.ready();
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().find("absolute path or start with '@'"), std::string::npos);
    SdNotifier missing("/tmp/plumb_no_such_socket_here", 0);
    EXPECT_FALSE(missing.ready().ok());
}

TEST(SdNotify, WatchdogFromEnvironmentHonoursWatchdogPid) {
    setenv("NOTIFY_SOCKET", "@x", 1);
    setenv("WATCHDOG_USEC", "3000000", 1);
    unsetenv("WATCHDOG_PID");
    EXPECT_EQ(SdNotifier::from_environment().watchdog_usec(), 3000000U);
    setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
    EXPECT_EQ(SdNotifier::from_environment().watchdog_usec(), 3000000U);
    setenv("WATCHDOG_PID", "1", 1);  // meant for another process
    EXPECT_EQ(SdNotifier::from_environment().watchdog_usec(), 0U);
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    unsetenv("WATCHDOG_PID");
}

TEST(Plumbd, NotifyProtocolAndCleanSigtermShutdown) {
    const std::string exe = std::string(PLUMB_BINARY_DIR) + "/service/plumbd";
    if (access(exe.c_str(), X_OK) != 0) GTEST_SKIP() << exe << " not built";
    const std::string name = "@plumbd_test_" + std::to_string(getpid());
    NotifyListener l(name);
    ASSERT_TRUE(l.ok());
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        setenv("NOTIFY_SOCKET", name.c_str(), 1);
        setenv("WATCHDOG_USEC", "1000000", 1);  // kicks every 0.5 s
        const std::string log = "/tmp/plumbd_test_" + std::to_string(getpid()) + ".log";
        freopen(log.c_str(), "w", stdout);
        freopen(log.c_str(), "a", stderr);
        execl(exe.c_str(), exe.c_str(), "--demo", "--duration-s", "60", nullptr);
        _exit(127);
    }
    std::vector<std::string> got;
    auto has = [&](const std::string& prefix) {
        for (const auto& m : got) {
            if (m.rfind(prefix, 0) == 0) return true;
        }
        return false;
    };
    int watchdogs = 0;
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < deadline && !(has("READY=1") && watchdogs >= 3 && has("STATUS="))) {
        const std::string m = l.receive();
        if (m.empty()) continue;
        got.push_back(m);
        if (m == "WATCHDOG=1") {
            ++watchdogs;
            // No kick before READY: the watchdog only runs once the loop exists.
            EXPECT_TRUE(has("READY=1"));
        }
    }
    EXPECT_TRUE(has("READY=1"));
    EXPECT_GE(watchdogs, 3);
    EXPECT_TRUE(has("STATUS="));
    const auto t0 = Clock::now();
    ASSERT_EQ(kill(pid, SIGTERM), 0);
    int status = 0;
    pid_t r = 0;
    while ((r = waitpid(pid, &status, WNOHANG)) == 0 &&
           Clock::now() - t0 < std::chrono::seconds(5)) {
        const std::string m = l.receive();
        if (!m.empty()) got.push_back(m);
    }
    const double stop_s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (r == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        FAIL() << "plumbd did not exit within 5 s of SIGTERM";
    }
    for (std::string m = l.receive(); !m.empty(); m = l.receive()) got.push_back(m);
    EXPECT_TRUE(has("STOPPING=1"));
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_LT(stop_s, 1.5);  // SIGTERM to exit, the receive timeout included
}

}  // namespace
}  // namespace plumb::service
