#include "plumb/service/sd_notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace plumb::service {

SdNotifier SdNotifier::from_environment() {
    const char* sock = std::getenv("NOTIFY_SOCKET");
    std::uint64_t usec = 0;
    if (const char* w = std::getenv("WATCHDOG_USEC")) {
        const char* pid = std::getenv("WATCHDOG_PID");
        const bool ours = pid == nullptr || std::strtoll(pid, nullptr, 10) == getpid();
        if (ours) usec = std::strtoull(w, nullptr, 10);
    }
    return SdNotifier(sock != nullptr ? sock : "", usec);
}

SdNotifier::SdNotifier(std::string socket_path, std::uint64_t watchdog_usec)
    : socket_path_(std::move(socket_path)), watchdog_usec_(watchdog_usec) {}

SdNotifier::SdNotifier(SdNotifier&& other) noexcept
    : socket_path_(std::move(other.socket_path_)),
      watchdog_usec_(other.watchdog_usec_),
      fd_(other.fd_) {
    other.fd_ = -1;
    other.socket_path_.clear();
}

SdNotifier::~SdNotifier() {
    if (fd_ >= 0) close(fd_);
}

io::Status SdNotifier::status(std::string_view line) {
    std::string msg = "STATUS=";
    // One line: a newline would start another assignment.
    for (char c : line) msg.push_back(c == '\n' ? ' ' : c);
    return notify(msg);
}

io::Status SdNotifier::notify(std::string_view state) {
    if (socket_path_.empty()) return io::Ok{};
    const bool abstract = socket_path_[0] == '@';
    if (socket_path_[0] != '/' && !abstract) {
        return io::Error{"NOTIFY_SOCKET must be an absolute path or start with '@', got " +
                         socket_path_};
    }
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (socket_path_.size() >= sizeof(addr.sun_path)) {
        return io::Error{"NOTIFY_SOCKET path too long: " + socket_path_};
    }
    std::memcpy(addr.sun_path, socket_path_.data(), socket_path_.size());
    // An abstract name starts with a NUL byte and is exactly as long as given (no terminator).
    if (abstract) addr.sun_path[0] = '\0';
    const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + socket_path_.size() +
                                            (abstract ? 0 : 1));
    if (fd_ < 0) {
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0) return io::Error{std::string("notify socket: ") + std::strerror(errno)};
    }
    const ssize_t n = sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(&addr), len);
    if (n < 0 || static_cast<std::size_t>(n) != state.size()) {
        return io::Error{"notify " + socket_path_ + ": " + std::strerror(errno)};
    }
    return io::Ok{};
}

}  // namespace plumb::service
