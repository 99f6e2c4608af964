// Logging for the daemon (spdlog). Real-time threads never call spdlog: they post fixed-size
// records into a LogQueue (an SpscRing; a full ring drops the record and counts it) and the
// logger thread formats and writes them. Other threads call Logger::log directly. Identical
// messages within log_repeat_period_s are counted, not written, and the count is reported with
// the next one written. Lines are plain with a syslog "<N>" priority prefix when stderr is not
// a terminal (journald reads the prefix as the priority), coloured with a time stamp otherwise.
#pragma once

#include <atomic>
#include <cstdarg>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "plumb/io/expected.hpp"
#include "plumb/io/service_config.hpp"
#include "plumb/service/doorbell.hpp"
#include "plumb/service/spsc_ring.hpp"

namespace spdlog {
class logger;
}

namespace plumb::service {

enum class LogLevel : std::uint8_t { kTrace = 0, kDebug, kInfo, kWarn, kError, kOff };
// "trace" .. "off"; false when unknown.
bool parse_log_level(std::string_view name, LogLevel* out) noexcept;

struct LogRecord {
    LogLevel level = LogLevel::kInfo;
    const char* format = nullptr;  // static format string: the key for repeat suppression
    char text[232] = {};
};

// Producer side for one real-time thread. post() formats with vsnprintf into a ring slot; it
// never allocates or blocks.
class LogQueue {
  public:
    explicit LogQueue(std::size_t capacity) : ring_(capacity) {}
    // `format` must be a string literal (its address is the repeat key).
    void post(LogLevel level, const char* format, ...) noexcept
        __attribute__((format(printf, 3, 4)));
    std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

  private:
    friend class Logger;
    SpscRing<LogRecord> ring_;
    Doorbell* bell_ = nullptr;  // set by Logger::attach
    std::atomic<LogLevel> min_level_{LogLevel::kInfo};
    std::atomic<std::uint64_t> dropped_{0};
};

struct LoggerOptions {
    LogLevel level = LogLevel::kInfo;
    double repeat_period_s = 5.0;
    // Where lines go: stderr (default) or a file (tests); plain lines unless stderr is a tty.
    std::string file_path;
    bool force_plain = false;
};

class Logger {
  public:
    explicit Logger(const LoggerOptions& options);
    ~Logger();
    Logger(const Logger&) = delete;
    Logger& operator=(const Logger&) = delete;

    static LoggerOptions options_from(const io::ServiceConfig& config);

    // Before start(): the logger thread drains `queue`.
    void attach(LogQueue* queue);
    void start();
    // Drains every attached queue, flushes and joins the thread.
    void stop();

    // Any thread that may block briefly (main, publisher, readers that are not real-time).
    void log(LogLevel level, std::string_view message);
    bool enabled(LogLevel level) const noexcept { return level >= options_.level; }
    std::uint64_t suppressed_total() const noexcept {
        return suppressed_total_.load(std::memory_order_relaxed);
    }
    void flush();

  private:
    void run();
    void drain();
    // Rate limit, then write; `key` identifies repeats.
    void write(LogLevel level, std::string_view key, std::string_view message);

    LoggerOptions options_;
    bool plain_ = true;
    std::shared_ptr<spdlog::logger> sink_;
    std::vector<LogQueue*> queues_;
    Doorbell bell_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
    std::mutex mutex_;  // the repeat table and the writes
    struct Repeat {
        std::int64_t window_start_ns = 0;
        std::uint64_t suppressed = 0;
    };
    std::unordered_map<std::string, Repeat> repeats_;
    std::atomic<std::uint64_t> suppressed_total_{0};
};

}  // namespace plumb::service
