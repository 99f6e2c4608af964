// Shared checks of the config loader, for the tests of every config section: a refusal must name
// the file, the 1-based line (when the file wrote the key), the key path and what was expected;
// a dumped config must read back to itself.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "plumb/io/config.hpp"

namespace plumb::test {

// gmock is not linked: a plain substring check that prints both strings on failure.
inline ::testing::AssertionResult contains(const std::string& text, const std::string& part) {
    if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "\"" << part << "\" not in \"" << text << "\"";
}

// Parses `yaml` as `origin` and expects "origin[:line]: error: [key: ]..." holding `fragment`.
// line <= 0: a key the file did not write, named without a line. key "": no key is named.
inline void expect_config_error(const std::string& origin, const std::string& yaml,
                                const std::string& key, int line, const std::string& fragment) {
    const auto result = io::parse_config(yaml, origin);
    ASSERT_FALSE(result.ok()) << "accepted:\n" << yaml;
    const std::string& msg = result.error();
    const std::string where = origin + (line > 0 ? ":" + std::to_string(line) : "") +
                              ": error: " + (key.empty() ? "" : key + ": ");
    EXPECT_TRUE(contains(msg, where)) << msg;
    EXPECT_TRUE(contains(msg, fragment)) << msg;
}

// dump_config(c) must read back to a config that dumps the same; the config read back.
inline io::PlumbConfig expect_dump_round_trip(const io::PlumbConfig& c) {
    const auto again = io::parse_config(io::dump_config(c), "dump.yaml");
    EXPECT_TRUE(again.ok()) << again.error();
    if (!again.ok()) return {};
    EXPECT_EQ(io::dump_config(*again), io::dump_config(c));
    return *again;
}

}  // namespace plumb::test
