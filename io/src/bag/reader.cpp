// BagReader and BagCursor: opening a bag (after the structure check) and time-ordered passes over
// its messages.
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "detail.hpp"
#include "plumb/io/bag.hpp"
#include "rosbag2.hpp"

namespace plumb::io {
namespace {

using bag_detail::check_bag_structure;
using bag_detail::describe_exception;
using bag_detail::to_string_time;

// A message claiming more than this is a corrupt length field, not data.
constexpr std::uint32_t kMaxMessageBytes = 1U << 30;

}  // namespace

struct BagReader::Impl {
    rosbag::Bag bag;
    std::vector<BagTopicInfo> topics;
    BagStorage storage = BagStorage::kRos1;
    std::unique_ptr<bag_detail::Rosbag2Storage> rosbag2;  // sqlite3 or MCAP
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;
};

namespace {

bool ends_with(const std::string& s, const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

bool starts_with_bytes(const std::string& path, const char* magic, std::size_t n) {
    std::ifstream in(path, std::ios::binary);
    std::string head(n, '\0');
    in.read(head.data(), static_cast<std::streamsize>(n));
    return in.gcount() == static_cast<std::streamsize>(n) &&
           std::memcmp(head.data(), magic, n) == 0;
}

}  // namespace

const char* to_string(BagStorage s) {
    switch (s) {
        case BagStorage::kRos1:
            return "ros1";
        case BagStorage::kSqlite3:
            return "sqlite3";
        case BagStorage::kMcap:
            return "mcap";
    }
    return "?";
}

Expected<BagStorage> detect_bag_storage(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        return Error{"bag '" + path +
                     "': cannot open the file or folder (missing or not readable)"};
    }
    if (S_ISDIR(st.st_mode)) {
        std::ifstream meta(path + "/metadata.yaml");
        if (!meta)
            return Error{"bag '" + path + "': a folder without metadata.yaml is not a rosbag2 bag"};
        std::string line;
        while (std::getline(meta, line)) {
            if (line.find("storage_identifier:") == std::string::npos) continue;
            if (line.find("mcap") != std::string::npos) return BagStorage::kMcap;
            return BagStorage::kSqlite3;
        }
        return BagStorage::kSqlite3;  // the folder reader names what is missing
    }
    if (ends_with(path, ".mcap") || starts_with_bytes(path, "\x89MCAP0\r\n", 8)) {
        return BagStorage::kMcap;
    }
    if (ends_with(path, ".db3") || starts_with_bytes(path, "SQLite format 3", 15)) {
        return BagStorage::kSqlite3;
    }
    return BagStorage::kRos1;
}

struct BagCursor::Impl {
    std::unique_ptr<bag_detail::Rosbag2Pass> rosbag2;  // set for sqlite3 and MCAP
    std::uint64_t rosbag2_size = 0;
    std::shared_ptr<const void> keep_open;  // the reader's state: the bag stays open meanwhile
    std::string path;
    std::vector<std::string> topics;
    std::unique_ptr<rosbag::View> view;
    rosbag::View::iterator it;
    rosbag::View::iterator end;
    bool started = false;
    bool done = false;
    std::uint64_t delivered = 0;
    std::int64_t last_time_ns = 0;
};

BagCursor::BagCursor() = default;
BagCursor::BagCursor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagCursor::BagCursor(BagCursor&&) noexcept = default;
BagCursor& BagCursor::operator=(BagCursor&&) noexcept = default;
BagCursor::~BagCursor() = default;

std::uint64_t BagCursor::size() const {
    if (impl_ && impl_->rosbag2) return impl_->rosbag2_size;
    if (!impl_ || !impl_->view) return 0;
    try {
        return impl_->view->size();
    } catch (const std::exception&) {
        return 0;
    }
}

bool BagCursor::next(BagMessage* out) {
    if (!impl_ || impl_->done) return false;
    if (impl_->rosbag2) {
        std::string error;
        if (!impl_->rosbag2->next(out, &error)) {
            impl_->done = true;
            if (!error.empty()) {
                error_ = "bag '" + impl_->path + "': reading stopped after " +
                         std::to_string(impl_->delivered) + " messages (last record time " +
                         to_string_time(impl_->last_time_ns) + " s): " + error;
            }
            return false;
        }
        ++impl_->delivered;
        impl_->last_time_ns = out->time_ns_;
        return true;
    }
    try {
        if (!impl_->started) {
            impl_->started = true;
            if (!impl_->view) {
                impl_->done = true;
                return false;
            }
            impl_->it = impl_->view->begin();
            impl_->end = impl_->view->end();
        } else {
            ++impl_->it;
        }
        if (impl_->it == impl_->end) {
            impl_->done = true;
            return false;
        }
        const rosbag::MessageInstance& mi = *impl_->it;
        const std::uint32_t size = mi.size();
        if (size > kMaxMessageBytes) {
            throw std::runtime_error("message claims " + std::to_string(size) + " bytes");
        }
        out->topic_ = mi.getTopic();
        out->datatype_ = mi.getDataType();
        out->md5sum_ = mi.getMD5Sum();
        out->time_ns_ = static_cast<std::int64_t>(mi.getTime().toNSec());
        out->raw_.resize(size);
        ros::serialization::OStream stream(out->raw_.data(), size);
        mi.write(stream);
    } catch (const std::exception& e) {
        impl_->done = true;
        error_ = "bag '" + impl_->path + "': reading stopped after " +
                 std::to_string(impl_->delivered) + " messages (last record time " +
                 to_string_time(impl_->last_time_ns) + " s): " + describe_exception(e) +
                 " (truncated or corrupt chunk)";
        return false;
    }
    ++impl_->delivered;
    impl_->last_time_ns = out->time_ns_;
    return true;
}

BagReader::BagReader(std::string path, std::shared_ptr<Impl> impl)
    : path_(std::move(path)), impl_(std::move(impl)) {}
BagReader::BagReader(BagReader&&) noexcept = default;
BagReader& BagReader::operator=(BagReader&&) noexcept = default;
BagReader::~BagReader() = default;

Expected<BagReader> BagReader::open(const std::string& path, bool verify_structure) {
    const auto storage = detect_bag_storage(path);
    if (!storage) return Error{storage.error()};
    if (*storage != BagStorage::kRos1) {
        struct stat st {};
        const bool dir = ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
        auto r2 = dir                             ? bag_detail::open_rosbag2_folder(path)
                  : *storage == BagStorage::kMcap ? bag_detail::open_mcap(path)
                                                  : bag_detail::open_sqlite3(path);
        if (!r2) return Error{r2.error()};
        auto impl = std::make_shared<Impl>();
        impl->rosbag2 = std::move(r2).value();
        impl->storage = impl->rosbag2->storage;
        impl->topics = impl->rosbag2->topics;
        impl->start_ns = impl->rosbag2->start_ns;
        impl->end_ns = impl->rosbag2->end_ns;
        return BagReader(path, std::move(impl));
    }
    if (!std::ifstream(path, std::ios::binary).good()) {
        return Error{"bag '" + path + "': cannot open the file (missing or not readable)"};
    }
    if (verify_structure) {
        const std::string problem = check_bag_structure(path);
        if (!problem.empty()) {
            return Error{"bag '" + path + "': corrupt or truncated: " + problem +
                         " (refused before librosbag reads it)"};
        }
    }
    auto impl = std::make_shared<Impl>();
    try {
        impl->bag.open(path, rosbag::bagmode::Read);
        rosbag::View all(impl->bag);
        std::map<std::string, BagTopicInfo> by_topic;
        for (const rosbag::ConnectionInfo* c : all.getConnections()) {
            auto [it, inserted] = by_topic.try_emplace(c->topic);
            if (inserted) {
                it->second.topic = c->topic;
                it->second.datatype = c->datatype;
                it->second.md5sum = c->md5sum;
                it->second.type = c->datatype;
                it->second.serialization_format = "ros1";
            }
        }
        if (all.size() > 0) {
            impl->start_ns = static_cast<std::int64_t>(all.getBeginTime().toNSec());
            impl->end_ns = static_cast<std::int64_t>(all.getEndTime().toNSec());
        }
        for (auto& [name, info] : by_topic) {
            rosbag::View one(impl->bag, rosbag::TopicQuery(name));
            info.count = one.size();
            impl->topics.push_back(info);
        }
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': not a readable ROS1 bag: " + describe_exception(e) +
                     " (a truncated bag, e.g. a recording that was not closed, has no index; "
                     "`rosbag reindex` can rebuild it)"};
    }
    return BagReader(path, std::move(impl));
}

std::vector<BagTopicInfo> BagReader::topics() const { return impl_->topics; }
BagStorage BagReader::storage() const { return impl_->storage; }
std::int64_t BagReader::start_ns() const { return impl_->start_ns; }
std::int64_t BagReader::end_ns() const { return impl_->end_ns; }

std::optional<BagTopicInfo> BagReader::topic(const std::string& name) const {
    for (const auto& t : impl_->topics) {
        if (t.topic == name) return t;
    }
    return std::nullopt;
}

std::uint64_t BagReader::message_count() const {
    std::uint64_t n = 0;
    for (const auto& t : impl_->topics) n += t.count;
    return n;
}

BagCursor BagReader::read(const std::vector<std::string>& topics) const {
    auto impl = std::make_unique<BagCursor::Impl>();
    impl->keep_open = impl_;
    impl->path = path_;
    impl->topics = topics;
    if (impl_->rosbag2) {
        for (const auto& t : impl_->topics) {
            if (topics.empty() ||
                std::find(topics.begin(), topics.end(), t.topic) != topics.end()) {
                impl->rosbag2_size += t.count;
            }
        }
        impl->rosbag2 = impl_->rosbag2->read(topics);
        return BagCursor(std::move(impl));
    }
    try {
        if (topics.empty()) {
            impl->view = std::make_unique<rosbag::View>(impl_->bag);
        } else {
            impl->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(topics));
        }
    } catch (const std::exception& e) {
        BagCursor failed(std::move(impl));
        failed.error_ = "bag '" + path_ + "': cannot query messages: " + describe_exception(e);
        failed.impl_->done = true;
        return failed;
    }
    return BagCursor(std::move(impl));
}

Status BagReader::visit(const std::vector<std::string>& topics,
                        const std::function<bool(const BagMessage&)>& visitor) const {
    BagCursor cursor = read(topics);
    BagMessage m;
    while (cursor.next(&m)) {
        if (!visitor(m)) return Ok{};
    }
    if (cursor.failed()) return Error{cursor.error()};
    return Ok{};
}

}  // namespace plumb::io
