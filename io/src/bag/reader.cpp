// BagReader and BagCursor: opening a bag (after the structure check) and time-ordered passes over
// its messages.
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdint>
#include <exception>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "detail.hpp"
#include "plumb/io/bag.hpp"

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
};

struct BagCursor::Impl {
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
    if (!impl_ || !impl_->view) return 0;
    try {
        return impl_->view->size();
    } catch (const std::exception&) {
        return 0;
    }
}

bool BagCursor::next(BagMessage* out) {
    if (!impl_ || impl_->done) return false;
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
            }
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
