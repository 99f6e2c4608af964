// Logger: records posted from a real-time thread reach the file with a syslog priority prefix,
// repeats of one call site inside the window are counted and reported, a full record ring drops
// and counts instead of blocking, and the level filters.
#include "plumb/service/log.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "support/bench_files.hpp"

namespace plumb::service {
namespace {

using plumb::bench::test::slurp;

int count(const std::string& text, const std::string& part) {
    int n = 0;
    for (std::size_t p = text.find(part); p != std::string::npos; p = text.find(part, p + 1)) ++n;
    return n;
}

TEST(Logger, QueueRecordsRepeatsAndLevels) {
    const std::string path = "/tmp/plumb_log_test_" + std::to_string(getpid()) + ".log";
    std::remove(path.c_str());
    LoggerOptions o;
    o.level = LogLevel::kInfo;
    o.repeat_period_s = 60.0;
    o.file_path = path;
    LogQueue queue(64);
    {
        Logger logger(o);
        logger.attach(&queue);
        logger.start();
        std::thread rt([&] {
            queue.post(LogLevel::kInfo, "initialised at t=%.1f s", 1.5);
            for (int i = 0; i < 10; ++i) queue.post(LogLevel::kWarn, "scan %d rejected", i);
            queue.post(LogLevel::kDebug, "below the level %d", 1);
        });
        rt.join();
        logger.log(LogLevel::kError, "direct line");
        logger.stop();
        EXPECT_EQ(logger.suppressed_total(), 9U);
    }
    const std::string text = slurp(path);
    EXPECT_EQ(count(text, "<6>initialised at t=1.5 s"), 1) << text;
    EXPECT_EQ(count(text, "<4>scan 0 rejected"), 1) << text;  // first of the call site only
    EXPECT_EQ(count(text, "rejected"), 1) << text;
    EXPECT_EQ(count(text, "below the level"), 0) << text;
    EXPECT_EQ(count(text, "<3>direct line"), 1) << text;
    std::remove(path.c_str());
}

TEST(Logger, RepeatCountIsReportedAfterTheWindow) {
    const std::string path = "/tmp/plumb_log_test2_" + std::to_string(getpid()) + ".log";
    std::remove(path.c_str());
    LoggerOptions o;
    o.repeat_period_s = 0.05;
    o.file_path = path;
    {
        Logger logger(o);
        for (int i = 0; i < 4; ++i) logger.log(LogLevel::kWarn, "imu ring full");
        std::this_thread::sleep_for(std::chrono::milliseconds(80));
        logger.log(LogLevel::kWarn, "imu ring full");
        logger.flush();
    }
    const std::string text = slurp(path);
    EXPECT_EQ(count(text, "imu ring full"), 2) << text;
    EXPECT_EQ(count(text, "(3 similar suppressed)"), 1) << text;
    std::remove(path.c_str());
}

TEST(LogQueue, FullRingDropsAndCountsWithoutBlocking) {
    LogQueue queue(4);  // no logger attached: nothing drains it
    for (int i = 0; i < 10; ++i) queue.post(LogLevel::kWarn, "record %d", i);
    EXPECT_EQ(queue.dropped(), 6U);
}

TEST(LogLevel, Names) {
    LogLevel l = LogLevel::kInfo;
    EXPECT_TRUE(parse_log_level("debug", &l));
    EXPECT_EQ(l, LogLevel::kDebug);
    EXPECT_TRUE(parse_log_level("off", &l));
    EXPECT_EQ(l, LogLevel::kOff);
    EXPECT_FALSE(parse_log_level("loud", &l));
}

}  // namespace
}  // namespace plumb::service
