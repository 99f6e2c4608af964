// The bytes plumb's writers put on the wire equal ROS 2's CDR for the same message, built here
// by hand from the ROS 2 .msg definitions (field order, types, XCDR1 alignment: each primitive
// aligned to its size, counted from the start of the body after the 4-byte encapsulation
// header; strings as uint32 length including the NUL, then the bytes and the NUL; sequences as
// uint32 count then the elements). A field out of order or of the wrong width changes bytes.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "common/netns.hpp"
#include "plumb/io/dds.hpp"

namespace plumb::io {
namespace {

// Little-endian XCDR1 writer for the expected bytes.
class Cdr {
  public:
    Cdr() : bytes_{0x00, 0x01, 0x00, 0x00} {}  // encapsulation CDR_LE, no options

    Cdr& u8(std::uint8_t v) { return raw(&v, 1); }
    Cdr& boolean(bool v) { return u8(v ? 1 : 0); }
    Cdr& u32(std::uint32_t v) { return raw(&v, 4); }
    Cdr& i32(std::int32_t v) { return raw(&v, 4); }
    Cdr& u64(std::uint64_t v) { return raw(&v, 8); }
    Cdr& f32(float v) { return raw(&v, 4); }
    Cdr& f64(double v) { return raw(&v, 8); }
    Cdr& str(const std::string& s) {
        u32(static_cast<std::uint32_t>(s.size() + 1));
        bytes_.insert(bytes_.end(), s.begin(), s.end());
        bytes_.push_back(0);
        return *this;
    }
    Cdr& header(std::int32_t sec, std::uint32_t nanosec, const std::string& frame) {
        return i32(sec).u32(nanosec).str(frame);
    }
    Cdr& f64s(const double* v, int n) {
        for (int i = 0; i < n; ++i) f64(v[i]);
        return *this;
    }
    // The body ends padded to 4 bytes, as DDSI carries it.
    std::vector<std::uint8_t> done() const {
        std::vector<std::uint8_t> b = bytes_;
        while ((b.size() - 4) % 4 != 0) b.push_back(0);
        return b;
    }

  private:
    Cdr& raw(const void* p, std::size_t n) {
        while ((bytes_.size() - 4) % n != 0) bytes_.push_back(0);
        const auto* c = static_cast<const std::uint8_t*>(p);
        bytes_.insert(bytes_.end(), c, c + n);
        return *this;
    }
    std::vector<std::uint8_t> bytes_;
};

class WireTest : public ::testing::Test {
  protected:
    void SetUp() override {
        DdsConfig cfg;
        cfg.config_xml = test::loopback_dds_xml();
        auto p = DdsParticipant::create(cfg);
        ASSERT_TRUE(p.ok()) << p.error();
        participant_ = std::make_unique<DdsParticipant>(std::move(p).value());
    }

    // The serialised sample with the encapsulation's options bytes (padding bookkeeping, not
    // data) cleared and the body padded to 4 bytes, so it compares with Cdr::done.
    template <class Msg>
    std::vector<std::uint8_t> serialize(const Msg& msg) {
        auto bytes = dds_serialize(*participant_, msg);
        EXPECT_TRUE(bytes.ok()) << bytes.error();
        if (!bytes) return {};
        std::vector<std::uint8_t> b = std::move(bytes).value();
        EXPECT_GE(b.size(), 4U);
        if (b.size() >= 4) {
            EXPECT_EQ(b[0], 0x00);
            EXPECT_EQ(b[1], 0x01) << "not plain little-endian CDR (XCDR1)";
            b[2] = 0;
            b[3] = 0;
        }
        while ((b.size() - 4) % 4 != 0) b.push_back(0);
        return b;
    }

    std::unique_ptr<DdsParticipant> participant_;
};

TEST_F(WireTest, ImuIsRos2Cdr) {
    ImuMsg m;
    m.header.stamp_ns = 1700000000LL * 1000000000LL + 123456789;
    m.header.frame_id = "imu";  // 4 bytes with NUL: the quaternion then needs 4 bytes of padding
    m.orientation = Eigen::Quaterniond(0.9, 0.1, 0.2, 0.3);
    m.angular_velocity_radps = Eigen::Vector3d(1, 2, 3);
    m.linear_acceleration_mps2 = Eigen::Vector3d(4, 5, 6);
    for (int i = 0; i < 9; ++i) {
        m.orientation_covariance[i] = i;
        m.angular_velocity_covariance[i] = 10 + i;
        m.linear_acceleration_covariance[i] = 20 + i;
    }
    Cdr e;
    e.header(1700000000, 123456789, "imu");
    e.f64(0.1).f64(0.2).f64(0.3).f64(0.9);  // geometry_msgs/Quaternion is x y z w
    e.f64s(m.orientation_covariance.data(), 9);
    e.f64(1).f64(2).f64(3);
    e.f64s(m.angular_velocity_covariance.data(), 9);
    e.f64(4).f64(5).f64(6);
    e.f64s(m.linear_acceleration_covariance.data(), 9);
    EXPECT_EQ(serialize(m), e.done());
}

TEST_F(WireTest, PointCloud2IsRos2Cdr) {
    PointCloud2Msg m;
    m.header.stamp_ns = 5000000007;
    m.header.frame_id = "velodyne";
    m.height = 1;
    m.width = 2;
    m.fields = {{"x", 0, 7, 1}, {"ring", 4, 4, 1}};
    m.is_bigendian = false;
    m.point_step = 6;
    m.row_step = 12;
    m.data = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    m.is_dense = true;
    Cdr e;
    e.header(5, 7, "velodyne").u32(1).u32(2);
    e.u32(2);  // fields
    e.str("x").u32(0).u8(7).u32(1);
    e.str("ring").u32(4).u8(4).u32(1);
    e.boolean(false).u32(6).u32(12);
    e.u32(12);
    for (std::uint8_t b : m.data) e.u8(b);
    e.boolean(true);
    EXPECT_EQ(serialize(m), e.done());
}

TEST_F(WireTest, LivoxCustomMsgIsLivoxRos2DriverCdr) {
    LivoxCustomMsg m;
    m.header.stamp_ns = 2000000000;
    m.header.frame_id = "livox";  // 6 bytes: timebase needs padding to 8
    m.timebase_ns = 2000000000ULL;
    m.point_num = 1;
    m.lidar_id = 9;
    m.rsvd = {1, 2, 3};
    m.points = {{500, 1.0F, 2.0F, 3.0F, 40, 0x10, 2}};
    Cdr e;
    e.header(2, 0, "livox").u64(2000000000ULL).u32(1).u8(9).u8(1).u8(2).u8(3);
    e.u32(1).u32(500).f32(1.0F).f32(2.0F).f32(3.0F).u8(40).u8(0x10).u8(2);
    EXPECT_EQ(serialize(m), e.done());
}

TEST_F(WireTest, OdometryIsRos2Cdr) {
    OdometryMsg m;
    m.header.stamp_ns = 3000000000;
    m.header.frame_id = "odom";
    m.child_frame_id = "imu_link";
    m.position_m = Eigen::Vector3d(1, 2, 3);
    m.orientation = Eigen::Quaterniond(1, 0, 0, 0);
    m.linear_velocity_mps = Eigen::Vector3d(4, 5, 6);
    m.angular_velocity_radps = Eigen::Vector3d(7, 8, 9);
    for (int i = 0; i < 36; ++i) {
        m.pose_covariance[i] = 0.5 * i;
        m.twist_covariance[i] = -0.25 * i;
    }
    Cdr e;
    e.header(3, 0, "odom").str("imu_link");
    e.f64(1).f64(2).f64(3).f64(0).f64(0).f64(0).f64(1);
    e.f64s(m.pose_covariance.data(), 36);
    e.f64(4).f64(5).f64(6).f64(7).f64(8).f64(9);
    e.f64s(m.twist_covariance.data(), 36);
    EXPECT_EQ(serialize(m), e.done());
}

TEST_F(WireTest, TfMessageIsRos2Cdr) {
    TransformSample t;
    t.stamp_ns = 4000000001;
    t.parent_frame_id = "odom";
    t.child_frame_id = "imu_link";
    t.translation_m = Eigen::Vector3d(1, 2, 3);
    t.rotation = Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5);
    Cdr e;
    e.u32(1).header(4, 1, "odom").str("imu_link");
    e.f64(1).f64(2).f64(3).f64(0.5).f64(0.5).f64(0.5).f64(0.5);
    EXPECT_EQ(serialize(t), e.done());
}

// DdsDeserializer reads the hand-built ROS 2 bytes back into the plain types, refuses CDR that
// is cut short or lies about a length (Cyclone's validation), and applies the reader's limits.
class DeserializerTest : public WireTest {};

TEST_F(DeserializerTest, ReadsRos2CdrAndRefusesDamage) {
    auto imu_reader = DdsDeserializer<ImuMsg>::create(*participant_);
    ASSERT_TRUE(imu_reader.ok()) << imu_reader.error();
    Cdr e;
    e.header(1700000000, 123456789, "imu");
    e.f64(0.1).f64(0.2).f64(0.3).f64(0.9);
    const double cov[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    e.f64s(cov, 9).f64(1).f64(2).f64(3).f64s(cov, 9).f64(4).f64(5).f64(6).f64s(cov, 9);
    const std::vector<std::uint8_t> bytes = e.done();
    auto imu = imu_reader->decode(bytes.data(), bytes.size());
    ASSERT_TRUE(imu.ok()) << imu.error();
    EXPECT_EQ(imu->header.stamp_ns, 1700000000LL * 1000000000LL + 123456789);
    EXPECT_EQ(imu->header.frame_id, "imu");
    EXPECT_EQ(imu->angular_velocity_radps, Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(imu->linear_acceleration_mps2, Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(imu->linear_acceleration_covariance[8], 9.0);
    // Cut inside the last covariance: not a whole sample.
    auto cut = imu_reader->decode(bytes.data(), bytes.size() - 16);
    ASSERT_FALSE(cut.ok());
    EXPECT_NE(cut.error().find("Cyclone refused"), std::string::npos) << cut.error();
    // The same decoder keeps working after a refusal.
    EXPECT_TRUE(imu_reader->decode(bytes.data(), bytes.size()).ok());
    // Only plain CDR goes on to Cyclone: the same body under XCDR2 (0x0006/0x0007), a
    // parameter list (0x0002/0x0003) or a header that is no CDR at all is refused by name.
    // Cyclone 0.10.2 accepts an XCDR2 header and then reads past the sample (the fuzz
    // regression dds/cyclone_xcdr2_imu_overread).
    for (const std::uint16_t id : {0x0007, 0x0006, 0x0003, 0x0002, 0x0101, 0xffff}) {
        std::vector<std::uint8_t> other = bytes;
        other[0] = static_cast<std::uint8_t>(id >> 8);
        other[1] = static_cast<std::uint8_t>(id & 0xff);
        auto refused = imu_reader->decode(other.data(), other.size());
        ASSERT_FALSE(refused.ok()) << "encapsulation " << id;
        EXPECT_NE(refused.error().find("is not plain CDR"), std::string::npos) << refused.error();
    }
    EXPECT_FALSE(imu_reader->decode(bytes.data(), 3).ok());
    std::vector<std::uint8_t> big_endian = bytes;
    big_endian[1] = 0x00;  // CDR_BE passes the header check; the body is then Cyclone's to judge
    auto be = imu_reader->decode(big_endian.data(), big_endian.size());
    if (!be.ok()) {
        EXPECT_EQ(be.error().find("is not plain CDR"), std::string::npos) << be.error();
    }

    auto cloud_reader = DdsDeserializer<PointCloud2Msg>::create(*participant_);
    ASSERT_TRUE(cloud_reader.ok()) << cloud_reader.error();
    Cdr c;
    c.header(5, 7, "velodyne").u32(1).u32(2).u32(1).str("x").u32(0).u8(7).u32(1);
    c.boolean(false).u32(4).u32(8).u32(8);
    for (std::uint8_t b = 1; b <= 8; ++b) c.u8(b);
    c.boolean(true);
    const std::vector<std::uint8_t> cloud_bytes = c.done();
    auto cloud = cloud_reader->decode(cloud_bytes.data(), cloud_bytes.size());
    ASSERT_TRUE(cloud.ok()) << cloud.error();
    EXPECT_EQ(cloud->width, 2U);
    ASSERT_EQ(cloud->fields.size(), 1U);
    EXPECT_EQ(cloud->fields[0].name, "x");
    EXPECT_EQ(cloud->data.size(), 8U);
    EXPECT_EQ(cloud->data[7], 8);
    // A data length that claims more bytes than the sample has.
    std::vector<std::uint8_t> lying = cloud_bytes;
    const std::size_t data_len_at = cloud_bytes.size() - 4 - 8 - 4;  // before data, is_dense, pad
    ASSERT_EQ(lying[data_len_at], 8);
    lying[data_len_at] = 200;
    EXPECT_FALSE(cloud_reader->decode(lying.data(), lying.size()).ok());
    // The reader's capacity limit applies: two points with room for one.
    DdsReaderLimits limits;
    limits.max_points = 1;
    auto over = cloud_reader->decode(cloud_bytes.data(), cloud_bytes.size(), limits);
    ASSERT_FALSE(over.ok());
    EXPECT_NE(over.error().find("cloud_over_capacity"), std::string::npos) << over.error();
}

}  // namespace
}  // namespace plumb::io
