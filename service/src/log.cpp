#include "plumb/service/log.hpp"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "plumb/io/steady_clock.hpp"

namespace plumb::service {

namespace {

using io::steady_now_ns;

// Per LogLevel, in enum order: spdlog's level and the sd-daemon(3) priority prefix (journald
// strips it and sets the entry's priority).
struct LevelMap {
    LogLevel level;
    spdlog::level::level_enum spdlog_level;
    const char* syslog_prefix;
};
constexpr LevelMap kLevels[] = {
    {LogLevel::kTrace, spdlog::level::trace, "<7>"},
    {LogLevel::kDebug, spdlog::level::debug, "<7>"},
    {LogLevel::kInfo, spdlog::level::info, "<6>"},
    {LogLevel::kWarn, spdlog::level::warn, "<4>"},
    {LogLevel::kError, spdlog::level::err, "<3>"},
    {LogLevel::kOff, spdlog::level::off, "<3>"},
};
static_assert(sizeof(kLevels) / sizeof(kLevels[0]) == static_cast<std::size_t>(LogLevel::kOff) + 1);

const LevelMap& level_map(LogLevel l) {
    const auto i = static_cast<std::size_t>(l);
    return i < sizeof(kLevels) / sizeof(kLevels[0]) ? kLevels[i] : kLevels[2];  // info
}

spdlog::level::level_enum to_spdlog(LogLevel l) { return level_map(l).spdlog_level; }

const char* syslog_prefix(LogLevel l) { return level_map(l).syslog_prefix; }

}  // namespace

bool parse_log_level(std::string_view name, LogLevel* out) noexcept {
    static constexpr std::pair<std::string_view, LogLevel> kNames[] = {
        {"trace", LogLevel::kTrace}, {"debug", LogLevel::kDebug}, {"info", LogLevel::kInfo},
        {"warn", LogLevel::kWarn},   {"error", LogLevel::kError}, {"off", LogLevel::kOff},
    };
    for (const auto& [n, l] : kNames) {
        if (n == name) {
            *out = l;
            return true;
        }
    }
    return false;
}

void LogQueue::post(LogLevel level, const char* format, ...) noexcept {
    if (level < min_level_.load(std::memory_order_relaxed)) return;
    va_list args;
    va_start(args, format);
    const bool pushed = ring_.try_push_with([&](LogRecord& r) {
        r.level = level;
        r.format = format;
        std::vsnprintf(r.text, sizeof(r.text), format, args);
        return true;
    });
    va_end(args);
    if (!pushed) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    if (bell_ != nullptr) bell_->ring();
}

LoggerOptions Logger::options_from(const io::ServiceConfig& config) {
    LoggerOptions o;
    if (!parse_log_level(config.log_level, &o.level)) o.level = LogLevel::kInfo;
    o.repeat_period_s = config.log_repeat_period_s;
    return o;
}

Logger::Logger(const LoggerOptions& options) : options_(options) {
    if (!options_.file_path.empty()) {
        sink_ = std::make_shared<spdlog::logger>(
            "plumbd", std::make_shared<spdlog::sinks::basic_file_sink_mt>(options_.file_path));
        plain_ = true;
    } else {
        sink_ = std::make_shared<spdlog::logger>(
            "plumbd", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
        plain_ = options_.force_plain || isatty(fileno(stderr)) == 0;
    }
    // Plain: journald adds its own time stamp and identifier; the "<N>" prefix is written with
    // the message. Terminal: time, coloured level.
    sink_->set_pattern(plain_ ? "%v" : "%H:%M:%S.%e %^%-5l%$ %v");
    sink_->set_level(to_spdlog(options_.level));
    sink_->flush_on(spdlog::level::warn);
}

Logger::~Logger() { stop(); }

void Logger::attach(LogQueue* queue) {
    queue->bell_ = &bell_;
    queue->min_level_.store(options_.level, std::memory_order_relaxed);
    queues_.push_back(queue);
}

void Logger::start() {
    if (thread_.joinable()) return;
    stop_.store(false);
    thread_ = std::thread([this] { run(); });
}

void Logger::stop() {
    if (!thread_.joinable()) return;
    stop_.store(true);
    bell_.ring();
    thread_.join();
    drain();
    flush();
}

void Logger::flush() { sink_->flush(); }

void Logger::run() {
    while (!stop_.load()) {
        const std::uint32_t seen = bell_.value();
        drain();
        bell_.wait(seen, 0.5);
    }
}

void Logger::drain() {
    for (LogQueue* q : queues_) {
        while (LogRecord* r = q->ring_.front()) {
            // The record's format address is its identity: repeats of one call site are
            // suppressed even when the numbers in them differ.
            char key[32];
            std::snprintf(key, sizeof(key), "%p", static_cast<const void*>(r->format));
            const LogLevel level = r->level;
            const std::string text = r->text;
            q->ring_.pop();
            write(level, key, text);
        }
    }
}

void Logger::log(LogLevel level, std::string_view message) {
    if (!enabled(level)) return;
    write(level, message, message);
}

void Logger::write(LogLevel level, std::string_view key, std::string_view message) {
    if (!enabled(level)) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t now = steady_now_ns();
    const auto period_ns = static_cast<std::int64_t>(options_.repeat_period_s * 1e9);
    std::uint64_t suppressed_before = 0;
    if (period_ns > 0) {
        auto [it, inserted] = repeats_.try_emplace(std::string(key));
        Repeat& rep = it->second;
        if (!inserted && now - rep.window_start_ns < period_ns) {
            ++rep.suppressed;
            suppressed_total_.fetch_add(1, std::memory_order_relaxed);
            return;
        }
        suppressed_before = rep.suppressed;
        rep.window_start_ns = now;
        rep.suppressed = 0;
    }
    std::string line = plain_ ? syslog_prefix(level) : "";
    line.append(message.data(), message.size());
    if (suppressed_before > 0) {
        line += " (" + std::to_string(suppressed_before) + " similar suppressed)";
    }
    sink_->log(to_spdlog(level), "{}", line);
}

}  // namespace plumb::service
