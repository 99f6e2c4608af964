// DDS Security pieces that need no peer: the enclave file check (and the config key that uses
// it) and the reading of Cyclone's refusal warnings. The lines below are what Cyclone 0.10.2 on
// Debian 12 logged in plumbd_security_test's scenarios (its header stripped, as the sink gets
// them); the end-to-end cases are in tests/service/plumbd_security_test.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "plumb/io/config.hpp"
#include "plumb/io/dds.hpp"

namespace {

using plumb::io::DdsRefusal;
using plumb::io::DdsSecurityEvent;

struct TempDir {
    TempDir() : path("/tmp/dds_security_test_" + std::to_string(getpid())) {
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~TempDir() { std::filesystem::remove_all(path); }
    std::string path;
};

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::vector<DdsSecurityEvent> take() {
    std::vector<DdsSecurityEvent> events;
    plumb::io::take_dds_security_events(&events);
    return events;
}

TEST(DdsEnclave, EveryFileMustBeThereReadableAndNotEmpty) {
    TempDir t;
    const std::string e = t.path + "/enclave";
    EXPECT_NE(plumb::io::check_dds_enclave(e).error().find(e + ": error: not a directory"),
              std::string::npos);
    std::filesystem::create_directories(e);
    for (const char* f : plumb::io::kDdsEnclaveFiles) write(e + "/" + f, "x");
    EXPECT_TRUE(plumb::io::check_dds_enclave(e));
    std::filesystem::remove(e + "/governance.p7s");
    EXPECT_EQ(
        plumb::io::check_dds_enclave(e).error().rfind(e + "/governance.p7s: error: missing", 0), 0U)
        << plumb::io::check_dds_enclave(e).error();
    write(e + "/governance.p7s", "");
    EXPECT_NE(plumb::io::check_dds_enclave(e).error().find("governance.p7s: error: empty"),
              std::string::npos);
}

TEST(DdsEnclave, ConfigKeyIsCheckedBeforeAnythingStarts) {
    TempDir t;
    const std::string cfg = t.path + "/c.yaml";
    write(cfg, "dds:\n    security:\n        enclave: " + t.path + "/nowhere\n");
    const auto loaded = plumb::io::load_config(cfg);
    ASSERT_FALSE(loaded);
    EXPECT_NE(loaded.error().find("dds.security.enclave"), std::string::npos) << loaded.error();
    EXPECT_NE(loaded.error().find(t.path + "/nowhere: error: not a directory"), std::string::npos)
        << loaded.error();
}

TEST(DdsRefusalLog, ForeignPermissionsAreNamedByGuid) {
    take();
    const auto before = plumb::io::dds_security_stats();
    plumb::io::note_dds_log_line_for_test(
        "fsm: Could not get remote participant ff258d7d:e0a0e258:cdf23a81:1c1 permissions from "
        "plugin: Failed to parse PKCS7 SMIME document: C0F642EA727F0000:error:10800075:PKCS7 "
        "routines:PKCS7_verify:certificate verify error:../crypto/pkcs7/pk7_smime.c:292:Verify "
        "error: self-signed certificate\n(code: 127)");
    const auto events = take();
    ASSERT_EQ(events.size(), 1U);
    EXPECT_EQ(events[0].reason, DdsRefusal::kInvalidPermissions);
    EXPECT_EQ(events[0].remote, "ff258d7d:e0a0e258:cdf23a81:1c1");
    EXPECT_EQ(events[0].detail.find('\n'), std::string::npos);  // one log line
    const auto after = plumb::io::dds_security_stats();
    EXPECT_EQ(after.refused, before.refused + 1);
    EXPECT_EQ(after.by_reason[static_cast<int>(DdsRefusal::kInvalidPermissions)],
              before.by_reason[static_cast<int>(DdsRefusal::kInvalidPermissions)] + 1);
}

TEST(DdsRefusalLog, UntrustedAndExpiredIdentitiesAreNamedBySubject) {
    take();
    plumb::io::note_dds_log_line_for_test(
        "fsm: Begin handshake reply failed: Certificate not valid: error: unable to get local "
        "issuer certificate; subject: /CN=foreign_ca/O=plumb(code: 200)");
    plumb::io::note_dds_log_line_for_test(
        "fsm: Begin handshake reply failed: Certificate not valid: error: certificate has "
        "expired; subject: /CN=old/O=plumb(code: 200)");
    const auto events = take();
    ASSERT_EQ(events.size(), 2U);
    EXPECT_EQ(events[0].reason, DdsRefusal::kUntrustedIdentity);
    EXPECT_EQ(events[0].remote, "/CN=foreign_ca/O=plumb");
    EXPECT_EQ(events[1].reason, DdsRefusal::kExpiredIdentity);
    EXPECT_EQ(events[1].remote, "/CN=old/O=plumb");
}

TEST(DdsRefusalLog, OwnCredentialsAndOtherWarningsAreNotRefusals) {
    take();
    const auto before = plumb::io::dds_security_stats();
    // Our own expired certificate: the participant is not created, nobody was refused.
    plumb::io::note_dds_log_line_for_test(
        "plumb: Error occurred while validating local permission: Certificate not valid: error: "
        "certificate has expired; subject: /CN=expired/O=plumb(code: 200)");
    plumb::io::note_dds_log_line_for_test(
        "dq.builtin: malformed packet received from vendor 1.16 state parse:info_ts");
    EXPECT_TRUE(take().empty());
    EXPECT_EQ(plumb::io::dds_security_stats().refused, before.refused);
}

TEST(DdsRefusalLog, KeepsTheNewest64) {
    take();
    for (int i = 0; i < 100; ++i) {
        plumb::io::note_dds_log_line_for_test("fsm: Could not get remote participant 1:2:3:" +
                                              std::to_string(i) + " permissions from plugin: x");
    }
    const auto events = take();
    ASSERT_EQ(events.size(), 64U);
    EXPECT_EQ(events.front().remote, "1:2:3:36");
    EXPECT_EQ(events.back().remote, "1:2:3:99");
}

}  // namespace
