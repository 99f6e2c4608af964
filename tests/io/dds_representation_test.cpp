// plumb's readers accept plain CDR (XCDR1) only. A writer that offers only XCDR2 (a raw Cyclone
// writer here, as another DDS vendor's or a hostile peer's could) does not match them: Cyclone
// reports the data representation as the incompatible QoS and no sample reaches plumb, while the
// same writer with XCDR1 feeds the reader. This keeps senders of XCDR2 away from Cyclone 0.10.2's
// XCDR2 sample path, which reads past a crafted sample (tests/fuzz/regressions/dds/). A writer
// that announces XCDR1 and then sends XCDR2 bytes anyway (a lying or hostile peer) is matched,
// but its samples are refused by their encapsulation header, counted, and never deserialised.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <fstream>
#include <iterator>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "common/netns.hpp"
#include "plumb/io/dds.hpp"
#include "sensor_msgs.h"

namespace plumb::io {
namespace {

class Collector {
  public:
    DdsReader<ImuMsg>::Callback callback() {
        return [this](const ImuMsg& m) {
            const std::lock_guard<std::mutex> lock(mutex_);
            got_.push_back(m);
            cv_.notify_all();
        };
    }
    bool wait_for(std::size_t n, double timeout_s) {
        std::unique_lock<std::mutex> lock(mutex_);
        return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                            [&] { return got_.size() >= n; });
    }
    std::vector<ImuMsg> samples() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return got_;
    }

  private:
    std::mutex mutex_;
    std::condition_variable cv_;
    std::vector<ImuMsg> got_;
};

dds_entity_t raw_writer(dds_entity_t participant, dds_entity_t topic,
                        dds_data_representation_id_t representation) {
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_data_representation(q, 1, &representation);
    const dds_entity_t w = dds_create_writer(participant, topic, q, nullptr);
    dds_delete_qos(q);
    return w;
}

int matched(dds_entity_t writer) {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(writer, &s) == DDS_RETCODE_OK
               ? static_cast<int>(s.current_count)
               : -1;
}

int write_imu(dds_entity_t writer, double gyr_x_radps) {
    sensor_msgs_msg_dds__Imu_ m{};
    char frame[] = "imu";
    m.header.frame_id = frame;
    m.orientation.w = 1.0;
    m.angular_velocity.x = gyr_x_radps;
    m.linear_acceleration.z = 9.81;
    return dds_write(writer, &m);
}

// plumb's IMU reader on `topic_name` (reliable, loopback) and a raw Cyclone participant with the
// same topic in the same domain, as a foreign writer would have.
class DdsDataRepresentation : public ::testing::Test {
  protected:
    void open(const std::string& topic_name) {
        cfg.config_xml = test::loopback_dds_xml();
        cfg.input_best_effort = false;
        auto p = DdsParticipant::create(cfg);
        ASSERT_TRUE(p.ok()) << p.error();
        sub.emplace(std::move(*p));
        auto r = DdsReader<ImuMsg>::create(*sub, topic_name, dds_imu_qos(cfg), got.callback());
        ASSERT_TRUE(r.ok()) << r.error();
        reader.emplace(std::move(*r));
        // The raw participant joins the domain the DdsParticipant created (loopback XML).
        pp = dds_create_participant(static_cast<dds_domainid_t>(cfg.domain_id), nullptr, nullptr);
        ASSERT_GT(pp, 0) << dds_strretcode(pp);
        topic = dds_create_topic(pp, &sensor_msgs_msg_dds__Imu__desc, topic_name.c_str(), nullptr,
                                 nullptr);
        ASSERT_GT(topic, 0) << dds_strretcode(topic);
    }
    void TearDown() override {
        if (pp > 0) dds_delete(pp);
    }

    DdsConfig cfg;
    std::optional<DdsParticipant> sub;
    Collector got;
    std::optional<DdsReader<ImuMsg>> reader;
    dds_entity_t pp = 0;
    dds_entity_t topic = 0;
};

TEST_F(DdsDataRepresentation, AWriterOfferingOnlyXcdr2IsNotMatchedAndFeedsNothing) {
    ASSERT_NO_FATAL_FAILURE(open("rt/imu/representation"));
    const dds_entity_t xcdr2 = raw_writer(pp, topic, DDS_DATA_REPRESENTATION_XCDR2);
    const dds_entity_t xcdr1 = raw_writer(pp, topic, DDS_DATA_REPRESENTATION_XCDR1);
    ASSERT_GT(xcdr2, 0) << dds_strretcode(xcdr2);
    ASSERT_GT(xcdr1, 0) << dds_strretcode(xcdr1);

    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (matched(xcdr1) < 1 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(matched(xcdr1), 1) << "the XCDR1 writer never matched plumb's reader";
    EXPECT_EQ(matched(xcdr2), 0);
    dds_offered_incompatible_qos_status_t inc{};
    ASSERT_EQ(dds_get_offered_incompatible_qos_status(xcdr2, &inc), DDS_RETCODE_OK);
    EXPECT_GE(inc.total_count, 1U);
    EXPECT_EQ(inc.last_policy_id,
              static_cast<dds_qos_policy_id_t>(DDS_DATA_REPRESENTATION_QOS_POLICY_ID));

    // Ten samples from the XCDR2 writer, then one from the XCDR1 writer: only the last arrives.
    for (int i = 0; i < 10; ++i) ASSERT_EQ(write_imu(xcdr2, 2.0), DDS_RETCODE_OK);
    ASSERT_EQ(write_imu(xcdr1, 1.0), DDS_RETCODE_OK);
    ASSERT_TRUE(got.wait_for(1, 10.0));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const std::vector<ImuMsg> s = got.samples();
    ASSERT_EQ(s.size(), 1U);
    EXPECT_EQ(s[0].angular_velocity_radps.x(), 1.0);
    EXPECT_EQ(s[0].header.frame_id, "imu");
}

// The fuzz finding's bytes, written by a matched XCDR1 writer as raw serialised data.
TEST_F(DdsDataRepresentation, Xcdr2BytesFromAWriterThatAnnouncedXcdr1AreRefusedAndCounted) {
    std::ifstream in(
        std::string(PLUMB_SOURCE_DIR) + "/tests/fuzz/regressions/dds/cyclone_xcdr2_imu_overread",
        std::ios::binary);
    ASSERT_TRUE(in) << "regression input missing";
    const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
    // The fuzz target's input is one type-selector byte, then the wire bytes.
    ASSERT_GT(file.size(), 5U);
    std::vector<std::uint8_t> payload(file.begin() + 1, file.end());
    ASSERT_EQ(payload[0], 0x00);
    ASSERT_EQ(payload[1], 0x07);  // XCDR2 little endian

    ASSERT_NO_FATAL_FAILURE(open("rt/imu/lying_writer"));
    const dds_entity_t liar = raw_writer(pp, topic, DDS_DATA_REPRESENTATION_XCDR1);
    ASSERT_GT(liar, 0) << dds_strretcode(liar);
    // The writer's own reader gives the topic's serialised type (the serdata of a good sample).
    const dds_entity_t own = dds_create_reader(pp, topic, nullptr, nullptr);
    ASSERT_GT(own, 0) << dds_strretcode(own);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (matched(liar) < 2 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(matched(liar), 2) << "the writer never matched plumb's reader and its own";
    ASSERT_EQ(write_imu(liar, 1.0), DDS_RETCODE_OK);
    ASSERT_TRUE(got.wait_for(1, 10.0));
    ddsi_serdata* good = nullptr;
    dds_sample_info_t info;
    for (int i = 0; i < 500 && good == nullptr; ++i) {
        if (dds_takecdr(own, &good, 1, &info, DDS_ANY_STATE) != 1) {
            good = nullptr;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
    }
    ASSERT_NE(good, nullptr);

    ddsrt_iovec_t iov;
    iov.iov_base = payload.data();
    iov.iov_len = static_cast<ddsrt_iov_len_t>(payload.size());
    for (int i = 0; i < 3; ++i) {
        ddsi_serdata* bad =
            ddsi_serdata_from_ser_iov(good->type, SDK_DATA, 1, &iov, payload.size());
        ASSERT_NE(bad, nullptr) << "Cyclone refused the bytes on the writer side";
        ASSERT_EQ(dds_writecdr(liar, bad), DDS_RETCODE_OK);  // takes the reference
    }
    ddsi_serdata_unref(good);
    ASSERT_EQ(write_imu(liar, 3.0), DDS_RETCODE_OK);
    ASSERT_TRUE(got.wait_for(2, 10.0));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));

    const std::vector<ImuMsg> s = got.samples();
    ASSERT_EQ(s.size(), 2U);
    EXPECT_EQ(s[0].angular_velocity_radps.x(), 1.0);
    EXPECT_EQ(s[1].angular_velocity_radps.x(), 3.0);
    const DdsReaderStats st = reader->stats();
    EXPECT_EQ(st.received, 5U);
    EXPECT_EQ(st.delivered, 2U);
    EXPECT_EQ(st.dropped, 3U);
    ASSERT_EQ(st.rejected.count("encapsulation"), 1U);
    EXPECT_EQ(st.rejected.at("encapsulation"), 3U);
    EXPECT_NE(st.last_rejection.find("encapsulation 0x0007"), std::string::npos)
        << st.last_rejection;
}

}  // namespace
}  // namespace plumb::io
