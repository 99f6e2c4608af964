// The systemd notify protocol (sd_notify(3)), written out rather than linked: one datagram per
// message to the AF_UNIX socket named by $NOTIFY_SOCKET ('@' at the start names an abstract
// socket). READY=1, WATCHDOG=1, STOPPING=1 and STATUS=... are all the daemon sends. Without
// $NOTIFY_SOCKET (not under systemd) every call is a successful no-op.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "plumb/io/expected.hpp"

namespace plumb::service {

class SdNotifier {
  public:
    // Reads $NOTIFY_SOCKET, $WATCHDOG_USEC and $WATCHDOG_PID (the watchdog applies to this
    // process only when WATCHDOG_PID is unset or equals getpid()).
    static SdNotifier from_environment();
    // A notifier for `socket_path` ("" disables it); watchdog_usec 0 means no watchdog.
    SdNotifier(std::string socket_path, std::uint64_t watchdog_usec);
    ~SdNotifier();
    SdNotifier(SdNotifier&& other) noexcept;
    SdNotifier& operator=(SdNotifier&&) = delete;
    SdNotifier(const SdNotifier&) = delete;
    SdNotifier& operator=(const SdNotifier&) = delete;

    bool enabled() const { return !socket_path_.empty(); }
    // The interval systemd expects kicks within (0: no watchdog requested).
    std::uint64_t watchdog_usec() const { return watchdog_usec_; }

    // Sends `state` ("READY=1", "STATUS=...", several lines joined by '\n'). Error when the
    // socket path is invalid or the send fails.
    io::Status notify(std::string_view state);
    io::Status ready() { return notify("READY=1"); }
    io::Status stopping() { return notify("STOPPING=1"); }
    io::Status watchdog() { return notify("WATCHDOG=1"); }
    io::Status status(std::string_view line);

  private:
    std::string socket_path_;
    std::uint64_t watchdog_usec_ = 0;
    int fd_ = -1;
};

}  // namespace plumb::service
