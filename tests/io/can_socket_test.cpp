// SocketCAN layer on the host, whatever its kernel offers: failures are clear errors naming the
// interface, never a crash. The frame-level behaviour is tested on a real CAN stack in the VM
// (tests/can_vm).
#include "plumb/io/can_socket.hpp"

#include <gtest/gtest.h>

#include <string>

namespace plumb::io {
namespace {

TEST(CanSocket, MissingInterfaceIsAClearError) {
    const auto up = can_interface_up("nocan7");
    ASSERT_FALSE(up.ok());
    EXPECT_NE(up.error().find("no network interface 'nocan7'"), std::string::npos) << up.error();
    const auto s = CanSocket::open("nocan7", {{0x100, false}}, false);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().find("'nocan7'"), std::string::npos) << s.error();
}

TEST(CanSocket, LoopbackIsNotACanInterface) {
    // Without AF_CAN the socket cannot be made; with it, binding to lo fails. Either way an error
    // that names the interface.
    const auto up = can_interface_up("lo");
    ASSERT_TRUE(up.ok()) << up.error();
    EXPECT_TRUE(*up);
    const auto s = CanSocket::open("lo", {}, false);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().find("'lo'"), std::string::npos) << s.error();
}

TEST(CanSocket, ReaderAndSenderRefuseABadMapBeforeTouchingTheBus) {
    CanConfig c;
    c.interface = "nocan7";
    c.imu_map.value_bytes = 3;
    const auto r = CanImuReader::open(c);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().find("can.imu_map.value_bytes"), std::string::npos) << r.error();
    c.imu_map.value_bytes = 2;
    c.heartbeat.rate_hz = 0.0;
    const auto h = CanHeartbeatSender::open(c);
    ASSERT_FALSE(h.ok());
    EXPECT_NE(h.error().find("can.heartbeat.rate"), std::string::npos) << h.error();
    // A valid map then fails on the interface, by name.
    c.heartbeat.rate_hz = 10.0;
    const auto r2 = CanImuReader::open(c);
    ASSERT_FALSE(r2.ok());
    EXPECT_NE(r2.error().find("'nocan7'"), std::string::npos) << r2.error();
}

}  // namespace
}  // namespace plumb::io
