// SocketCAN raw sockets: open/filter/bind, receive with kernel stamps, send; the IMU reader loop
// and the heartbeat sender. Everything about the bytes is in codec.cpp.
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <utility>

#include "plumb/io/can_socket.hpp"

namespace plumb::io {
namespace {

std::string errno_text(int err) { return std::strerror(err); }

// A read error that a reader waits out: the interface went down or the bus is off.
bool transient(int err) {
    return err == ENETDOWN || err == ENXIO || err == ENOBUFS || err == EIO || err == ENODEV;
}

constexpr int kRetryAfterErrorMs = 100;

Expected<int> make_stop_fd() {
    const int fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (fd < 0) return Error{"eventfd: " + errno_text(errno)};
    return fd;
}

void signal_stop(int fd) {
    const std::uint64_t one = 1;
    // A full counter still wakes poll(); nothing to do on failure.
    const ssize_t n = ::write(fd, &one, sizeof(one));
    static_cast<void>(n);
}

bool stop_requested(int fd) {
    pollfd p{fd, POLLIN, 0};
    return ::poll(&p, 1, 0) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace

Expected<bool> can_interface_up(const std::string& interface) {
    if (interface.size() >= IFNAMSIZ) return Error{"interface name too long: " + interface};
    // Any socket family answers SIOCGIFFLAGS; AF_UNIX exists even without networking.
    const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Error{"socket: " + errno_text(errno)};
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
    const int rc = ::ioctl(fd, SIOCGIFFLAGS, &ifr);
    const int err = errno;
    ::close(fd);
    if (rc < 0) {
        return Error{"no network interface '" + interface + "' (" + errno_text(err) + ")"};
    }
    return (ifr.ifr_flags & IFF_UP) != 0;
}

Expected<CanSocket> CanSocket::open(const std::string& interface,
                                    const std::vector<CanFilterId>& ids, bool fd) {
    const auto up = can_interface_up(interface);
    if (!up) return Error{"CAN: " + up.error()};
    if (!*up) {
        return Error{"CAN: interface '" + interface + "' is down (ip link set " + interface +
                     " up)"};
    }
    const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (s < 0) {
        const int err = errno;
        if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT) {
            return Error{"CAN: cannot open '" + interface +
                         "': this kernel has no SocketCAN raw sockets (" + errno_text(err) +
                         "; modprobe can-raw)"};
        }
        return Error{"CAN: socket: " + errno_text(err)};
    }
    CanSocket sock(s);
    const auto fail = [&](const char* what) {
        return Error{"CAN: " + std::string(what) + " on '" + interface + "': " + errno_text(errno)};
    };

    // Exact id and id kind; remote frames fail the RTR bit of the mask and never arrive.
    std::vector<can_filter> filters;
    filters.reserve(ids.size());
    for (const CanFilterId& f : ids) {
        can_filter k{};
        if (f.extended) {
            k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
            k.can_mask = CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
        } else {
            k.can_id = f.id & CAN_SFF_MASK;
            k.can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
        }
        filters.push_back(k);
    }
    if (::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, filters.empty() ? nullptr : filters.data(),
                     static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
        return fail("CAN_RAW_FILTER");
    }
    const int on = 1;
    if (fd && ::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) < 0) {
        return fail("CAN_RAW_FD_FRAMES");
    }
    if (::setsockopt(s, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) < 0) {
        return fail("SO_TIMESTAMPNS");
    }
    if (::setsockopt(s, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) < 0) {
        return fail("SO_RXQ_OVFL");
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(::if_nametoindex(interface.c_str()));
    if (addr.can_ifindex == 0) return fail("if_nametoindex");
    if (::bind(s, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
        return fail("bind (is it a CAN interface?)");
    }
    return sock;
}

CanSocket::CanSocket(CanSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      kernel_drops_(other.kernel_drops_),
      last_error_(other.last_error_) {}

CanSocket& CanSocket::operator=(CanSocket&& other) noexcept {
    if (this != &other) {
        if (fd_ >= 0) ::close(fd_);
        fd_ = std::exchange(other.fd_, -1);
        kernel_drops_ = other.kernel_drops_;
        last_error_ = other.last_error_;
    }
    return *this;
}

CanSocket::~CanSocket() {
    if (fd_ >= 0) ::close(fd_);
}

Expected<bool> CanSocket::receive(CanFrame* frame) {
    canfd_frame raw{};
    iovec iov{&raw, sizeof(raw)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return false;
        last_error_ = errno;
        return Error{"CAN: recvmsg: " + errno_text(last_error_)};
    }
    if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
        return Error{"CAN: recvmsg returned " + std::to_string(n) + " bytes, not a CAN frame"};
    }
    *frame = CanFrame{};
    frame->fd = n == static_cast<ssize_t>(CANFD_MTU);
    if ((raw.can_id & (CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) {
        frame->id = kInvalidCanId;
    } else if ((raw.can_id & CAN_EFF_FLAG) != 0) {
        frame->extended = true;
        frame->id = raw.can_id & CAN_EFF_MASK;
    } else {
        frame->id = raw.can_id & CAN_SFF_MASK;
    }
    const int max_len = frame->fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
    frame->len = raw.len > max_len ? static_cast<std::uint8_t>(max_len) : raw.len;
    std::memcpy(frame->data.data(), raw.data, frame->len);

    bool stamped = false;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts{};
            std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
            frame->stamp_ns = std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
            stamped = true;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
            std::memcpy(&kernel_drops_, CMSG_DATA(c), sizeof(kernel_drops_));
        }
    }
    if (!stamped) {
        // SO_TIMESTAMPNS was accepted at open, so this does not happen; the read time is the
        // next best stamp on the same clock.
        timespec ts{};
        ::clock_gettime(CLOCK_REALTIME, &ts);
        frame->stamp_ns = std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
    }
    return true;
}

Status CanSocket::send(const CanFrame& frame) {
    canfd_frame raw{};
    raw.can_id =
        frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
    const int max_len = frame.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
    if (frame.len > max_len) {
        return Error{"CAN: " + std::to_string(frame.len) + " data bytes do not fit a " +
                     (frame.fd ? "CAN FD" : "classic CAN") + " frame"};
    }
    raw.len = frame.len;
    std::memcpy(raw.data, frame.data.data(), frame.len);
    const std::size_t size = frame.fd ? CANFD_MTU : CAN_MTU;
    const ssize_t n = ::write(fd_, &raw, size);
    if (n != static_cast<ssize_t>(size)) {
        last_error_ = n < 0 ? errno : EIO;
        return Error{"CAN: write: " +
                     (n < 0 ? errno_text(last_error_) : std::string("short write"))};
    }
    return Ok{};
}

// --- IMU reader -------------------------------------------------------------------------------

CanImuReader::CanImuReader(CanSocket socket, const ImuFrameMap& map, int stop_fd)
    : socket_(std::move(socket)), decoder_(map), stop_fd_(stop_fd) {}

CanImuReader::~CanImuReader() { ::close(stop_fd_); }

Expected<std::unique_ptr<CanImuReader>> CanImuReader::open(const CanConfig& config) {
    auto map = make_imu_frame_map(config);
    if (!map) return Error{map.error()};
    std::vector<CanFilterId> ids = {{map->accel_id, map->extended}};
    if (!map->combined) ids.push_back({map->gyro_id, map->extended});
    auto socket = CanSocket::open(config.interface, ids, map->fd);
    if (!socket) return Error{socket.error()};
    auto stop_fd = make_stop_fd();
    if (!stop_fd) return Error{stop_fd.error()};
    return std::unique_ptr<CanImuReader>(
        new CanImuReader(std::move(socket).value(), *map, *stop_fd));
}

void CanImuReader::publish_stats() {
    pub_frames_.store(frames_, std::memory_order_relaxed);
    pub_samples_.store(decoder_.samples(), std::memory_order_relaxed);
    for (int i = 0; i < kNumCanRejects; ++i) {
        pub_rejects_[i].store(decoder_.rejects().count[i], std::memory_order_relaxed);
    }
    pub_drops_.store(socket_.kernel_drops(), std::memory_order_relaxed);
    pub_read_errors_.store(read_errors_, std::memory_order_relaxed);
}

Status CanImuReader::run(const Sink& sink, const RejectSink& on_reject) {
    pollfd fds[2] = {{socket_.native_handle(), POLLIN, 0}, {stop_fd_, POLLIN, 0}};
    for (;;) {
        const int n = ::poll(fds, 2, -1);
        if (n < 0) {
            if (errno == EINTR) continue;
            return Error{"CAN: poll: " + errno_text(errno)};
        }
        if ((fds[1].revents & POLLIN) != 0) return Ok{};
        // Drain what is queued; each frame is decoded and, once a sample is whole, handed over.
        for (;;) {
            CanFrame frame;
            const auto got = socket_.receive(&frame);
            if (!got) {
                if (!transient(socket_.last_error())) return Error{got.error()};
                ++read_errors_;
                publish_stats();
                // Wait out a downed interface without spinning; a stop still ends it at once.
                pollfd stop{stop_fd_, POLLIN, 0};
                if (::poll(&stop, 1, kRetryAfterErrorMs) > 0) return Ok{};
                break;
            }
            if (!*got) break;
            ++frames_;
            core::ImuSample sample;
            const std::uint64_t rejected_before = decoder_.rejects().total();
            if (decoder_.push(frame, &sample) == ImuFrameDecoder::Result::kSample) sink(sample);
            const std::uint64_t rejected = decoder_.rejects().total() - rejected_before;
            if (rejected > 0 && on_reject) on_reject(rejected);
            publish_stats();
        }
    }
}

void CanImuReader::request_stop() { signal_stop(stop_fd_); }

CanReaderStats CanImuReader::stats() const {
    CanReaderStats s;
    s.frames = pub_frames_.load(std::memory_order_relaxed);
    s.samples = pub_samples_.load(std::memory_order_relaxed);
    for (int i = 0; i < kNumCanRejects; ++i) {
        s.rejects.count[i] = pub_rejects_[i].load(std::memory_order_relaxed);
    }
    s.kernel_drops = pub_drops_.load(std::memory_order_relaxed);
    s.read_errors = pub_read_errors_.load(std::memory_order_relaxed);
    return s;
}

// --- heartbeat sender -------------------------------------------------------------------------

CanHeartbeatSender::CanHeartbeatSender(CanSocket socket, const HeartbeatMap& map, double rate_hz,
                                       int stop_fd)
    : socket_(std::move(socket)), map_(map), rate_hz_(rate_hz), stop_fd_(stop_fd) {}

CanHeartbeatSender::~CanHeartbeatSender() { ::close(stop_fd_); }

Expected<std::unique_ptr<CanHeartbeatSender>> CanHeartbeatSender::open(const CanConfig& config) {
    auto map = make_heartbeat_map(config);
    if (!map) return Error{map.error()};
    auto socket = CanSocket::open(config.interface, {}, false);
    if (!socket) return Error{socket.error()};
    auto stop_fd = make_stop_fd();
    if (!stop_fd) return Error{stop_fd.error()};
    return std::unique_ptr<CanHeartbeatSender>(new CanHeartbeatSender(
        std::move(socket).value(), *map, config.heartbeat.rate_hz, *stop_fd));
}

void CanHeartbeatSender::set_status(HeartbeatLevel level, int layout, double correction_gap_s,
                                    std::uint64_t resets) {
    const std::uint64_t word = std::uint64_t{static_cast<std::uint8_t>(level)} |
                               std::uint64_t{static_cast<std::uint8_t>(layout)} << 8 |
                               std::uint64_t{heartbeat_gap_ms(correction_gap_s)} << 16 |
                               std::uint64_t{heartbeat_resets(resets)} << 32;
    status_.store(word, std::memory_order_relaxed);
}

Status CanHeartbeatSender::run() {
    const int timer = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
    if (timer < 0) return Error{"CAN heartbeat: timerfd_create: " + errno_text(errno)};
    const auto period_ns = static_cast<long long>(std::llround(1e9 / rate_hz_));
    itimerspec spec{};
    spec.it_interval.tv_sec = static_cast<time_t>(period_ns / 1000000000);
    spec.it_interval.tv_nsec = static_cast<long>(period_ns % 1000000000);
    spec.it_value = spec.it_interval;
    if (::timerfd_settime(timer, 0, &spec, nullptr) < 0) {
        const int err = errno;
        ::close(timer);
        return Error{"CAN heartbeat: timerfd_settime: " + errno_text(err)};
    }
    const auto send_one = [&] {
        const std::uint64_t word = status_.load(std::memory_order_relaxed);
        Heartbeat hb;
        hb.level = static_cast<HeartbeatLevel>(word & 0xFFU);
        hb.layout = static_cast<std::uint8_t>((word >> 8) & 0xFFU);
        hb.gap_ms = static_cast<std::uint16_t>((word >> 16) & 0xFFFFU);
        hb.resets = static_cast<std::uint16_t>((word >> 32) & 0xFFFFU);
        hb.counter = counter_;
        if (socket_.send(encode_heartbeat(map_, hb))) {
            ++counter_;
            sent_.fetch_add(1, std::memory_order_relaxed);
        } else {
            send_errors_.fetch_add(1, std::memory_order_relaxed);
        }
    };
    if (!stop_requested(stop_fd_)) send_one();  // the first beat at start, then on the timer
    pollfd fds[2] = {{timer, POLLIN, 0}, {stop_fd_, POLLIN, 0}};
    for (;;) {
        const int n = ::poll(fds, 2, -1);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(timer);
            return Error{"CAN heartbeat: poll: " + errno_text(err)};
        }
        if ((fds[1].revents & POLLIN) != 0) break;
        std::uint64_t expirations = 0;
        if (::read(timer, &expirations, sizeof(expirations)) == sizeof(expirations)) {
            // Late (a stalled thread): one frame now, not a burst of the missed ones.
            send_one();
        }
    }
    ::close(timer);
    return Ok{};
}

void CanHeartbeatSender::request_stop() { signal_stop(stop_fd_); }

}  // namespace plumb::io
