// BagWriter: typed writes through librosbag-storage.
#include <rosbag/bag.h>
#include <std_msgs/String.h>

#include <cstdint>
#include <exception>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "detail.hpp"
#include "livox_msg.hpp"
#include "plumb/io/bag.hpp"
#include "ros_convert.hpp"

namespace plumb::io {

using bag_detail::describe_exception;
using bag_detail::ros_time;
using bag_detail::to_ros;
using bag_detail::to_string_time;

struct BagWriter::Impl {
    std::string path;
    rosbag::Bag bag;
    bool open = false;
};

BagWriter::BagWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagWriter::BagWriter(BagWriter&&) noexcept = default;
BagWriter& BagWriter::operator=(BagWriter&&) noexcept = default;
BagWriter::~BagWriter() {
    if (impl_) (void)close();
}

Expected<BagWriter> BagWriter::open(const std::string& path, BagCompression c) {
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    try {
        impl->bag.open(path, rosbag::bagmode::Write);
        switch (c) {
            case BagCompression::kNone:
                impl->bag.setCompression(rosbag::compression::Uncompressed);
                break;
            case BagCompression::kBz2:
                impl->bag.setCompression(rosbag::compression::BZ2);
                break;
            case BagCompression::kLz4:
                impl->bag.setCompression(rosbag::compression::LZ4);
                break;
        }
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': cannot create: " + describe_exception(e)};
    }
    impl->open = true;
    return BagWriter(std::move(impl));
}

namespace {

// Refuses what rosbag would throw on: a closed writer or a record time that is not positive.
Status check_writable(bool open, const std::string& path, const std::string& topic,
                      std::int64_t stamp_ns) {
    if (!open) return Error{"bag '" + path + "': write to " + topic + " after close()"};
    if (stamp_ns <= 0) {
        return Error{"bag '" + path + "': " + topic + " @ t=" + to_string_time(stamp_ns) +
                     " s: a record time must be positive (ROS1 bags cannot hold time 0)"};
    }
    return Ok{};
}

template <class RosMsg>
Status write_ros(rosbag::Bag* bag, const std::string& path, const std::string& topic,
                 std::int64_t stamp_ns, const RosMsg& msg) {
    try {
        bag->write(topic, ros_time(stamp_ns), msg);
    } catch (const std::exception& e) {
        return Error{"bag '" + path + "': writing " + topic + " @ t=" + to_string_time(stamp_ns) +
                     " s failed: " + describe_exception(e)};
    }
    return Ok{};
}

// Each typed write checks first, so no ROS copy is built for a message that is refused.
struct WriteTarget {
    rosbag::Bag* bag;
    bool open;
    const std::string& path;
};

template <class MakeMsg>
Status write_checked(const WriteTarget& target, const std::string& topic, std::int64_t stamp_ns,
                     MakeMsg make_msg) {
    Status status = check_writable(target.open, target.path, topic, stamp_ns);
    if (!status) return status;
    return write_ros(target.bag, target.path, topic, stamp_ns, make_msg());
}

// A message with a header: recorded at record_time_ns when given, else at its header stamp.
// The Livox message is its own ROS type (livox_msg.hpp); the others are converted first.
template <class Msg>
Status write_stamped(const WriteTarget& w, const std::string& topic, const Msg& m,
                     std::int64_t record_time_ns) {
    const std::int64_t stamp_ns = record_time_ns > 0 ? record_time_ns : m.header.stamp_ns;
    if constexpr (std::is_same_v<Msg, LivoxCustomMsg>) {
        return write_checked(w, topic, stamp_ns, [&]() -> const LivoxCustomMsg& { return m; });
    } else {
        return write_checked(w, topic, stamp_ns, [&] { return to_ros(m); });
    }
}

}  // namespace

Status BagWriter::write(const std::string& topic, const PointCloud2Msg& m,
                        std::int64_t record_time_ns) {
    return write_stamped({&impl_->bag, impl_->open, impl_->path}, topic, m, record_time_ns);
}
Status BagWriter::write(const std::string& topic, const LivoxCustomMsg& m,
                        std::int64_t record_time_ns) {
    return write_stamped({&impl_->bag, impl_->open, impl_->path}, topic, m, record_time_ns);
}
Status BagWriter::write(const std::string& topic, const ImuMsg& m, std::int64_t record_time_ns) {
    return write_stamped({&impl_->bag, impl_->open, impl_->path}, topic, m, record_time_ns);
}
Status BagWriter::write(const std::string& topic, const PoseStampedMsg& m,
                        std::int64_t record_time_ns) {
    return write_stamped({&impl_->bag, impl_->open, impl_->path}, topic, m, record_time_ns);
}
Status BagWriter::write(const std::string& topic, const OdometryMsg& m,
                        std::int64_t record_time_ns) {
    return write_stamped({&impl_->bag, impl_->open, impl_->path}, topic, m, record_time_ns);
}

Status BagWriter::write(const std::string& topic, const std::string& text, std::int64_t time_ns) {
    return write_checked({&impl_->bag, impl_->open, impl_->path}, topic, time_ns, [&] {
        std_msgs::String msg;
        msg.data = text;
        return msg;
    });
}

Status BagWriter::close() {
    if (!impl_ || !impl_->open) return Ok{};
    impl_->open = false;
    try {
        impl_->bag.close();
    } catch (const std::exception& e) {
        return Error{"bag '" + impl_->path + "': closing failed: " + describe_exception(e)};
    }
    return Ok{};
}

}  // namespace plumb::io
