// The health monitor in replay on simulated bags: a burst of corrupted IMU and a 30 s LiDAR
// absence (the dropout modifier) are each detected with their reason, counted once, give outcome
// R without an accuracy value, and healthy corrections follow; the matched switch leaves the
// history before it byte-identical; modifiers and events land in the manifest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "plumb/bench/json.hpp"
#include "plumb/bench/replay.hpp"
#include "plumb/bench/write_bag.hpp"
#include "plumb/io/bag_source.hpp"
#include "plumb/io/config.hpp"
#include "plumb/io/modifiers.hpp"
#include "support/bench_files.hpp"
#include "support/bench_sim_bag.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using test::slurp;

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream ss(text);
    std::string line;
    while (std::getline(ss, line)) out.push_back(line);
    return out;
}

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) out.push_back(cell);
    return out;
}

// Adds a 2000 m/s^2 spike to the accelerometer for 0.1 s from `at_s` after the first IMU.
class CorruptImu final : public io::Source {
  public:
    CorruptImu(io::Source& inner, double at_s) : inner_(inner), at_s_(at_s) {}
    bool next(io::SourceEvent* e) override {
        if (!inner_.next(e)) return false;
        if (e->kind == io::EventKind::kImu) {
            if (!have_t0_) {
                have_t0_ = true;
                t0_ = e->imu.stamp_s;
            }
            const double u = e->imu.stamp_s - t0_;
            if (u >= at_s_ && u < at_s_ + 0.1) {
                e->imu.acc_mps2.x() += 2000.0;
                ++corrupted;
            }
        }
        return true;
    }
    const io::Diagnostics& diagnostics() const override { return inner_.diagnostics(); }
    std::string describe() const override { return inner_.describe() + " + corrupt imu"; }
    int corrupted = 0;

  private:
    io::Source& inner_;
    double at_s_;
    bool have_t0_ = false;
    double t0_ = 0.0;
};

class HealthReplay : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        const test::SimulatedBag s = test::simulated_bag("plumb_health_replay", "hall50.bag",
                                                         sim::test::hall_walk_spec(50.0, 5));
        dir_ = s.dir;
        bag_ = s.bag;
        gt_ = s.gt;
    }
    static void TearDownTestSuite() { test::remove_dir(dir_); }

    static io::PlumbConfig config() {
        auto c = io::load_config(std::string(PLUMB_SOURCE_DIR) + "/config/vlp16.yaml");
        EXPECT_TRUE(c.ok()) << c.error();
        return *c;
    }

    // Replays with `wrap` around the bag source (may return the source itself).
    template <class Wrap>
    static ReplaySummary replay(const std::string& out, const io::PlumbConfig& c, Wrap wrap) {
        auto source = io::BagSource::open(bag_, c);
        EXPECT_TRUE(source.ok()) << source.error();
        ReplayOptions opt;
        opt.input_path = bag_;
        opt.out_dir = dir_ + "/" + out;
        opt.gt_path = gt_;
        opt.progress = false;
        opt.timing = false;
        return wrap(**source, &opt);
    }

    static ReplaySummary plain(const std::string& out, const io::PlumbConfig& c) {
        return replay(out, c, [&](io::Source& s, ReplayOptions* opt) {
            auto r = run_replay(s, c, *opt);
            EXPECT_TRUE(r.ok()) << r.error();
            return *r;
        });
    }

    static std::string dir_, bag_, gt_;
};
std::string HealthReplay::dir_, HealthReplay::bag_, HealthReplay::gt_;

// Status column of scans.csv rows whose stamp is after `after_s` past the first row.
std::vector<std::vector<std::string>> rows_after(const std::string& csv, double after_s) {
    const auto all = lines(csv);
    std::vector<std::vector<std::string>> out;
    const double t0 = std::stod(split(all.at(1))[0]);
    for (std::size_t i = 1; i < all.size(); ++i) {
        auto cells = split(all[i]);
        if (std::stod(cells[0]) - t0 > after_s) out.push_back(cells);
    }
    return out;
}

// scans.csv ends with level, resets, switched, current_gap_s, nis, dir_before_deg,
// dir_after_deg: `level` is this many columns from the end.
constexpr std::size_t kLevelFromEnd = 7;

TEST_F(HealthReplay, CleanRunIsOkWithHealthColumnsAndAccounting) {
    const ReplaySummary s = plain("clean", config());
    EXPECT_EQ(s.outcome, "ok");
    EXPECT_EQ(s.resets, 0U);
    EXPECT_TRUE(s.has_eval);
    EXPECT_FALSE(s.arc_warning);
    const std::string csv = slurp(dir_ + "/clean/scans.csv");
    const auto header = split(lines(csv)[0]);
    ASSERT_GE(header.size(), 7U);
    const std::vector<std::string> tail(header.end() - 7, header.end());
    EXPECT_EQ(tail, (std::vector<std::string>{"level", "resets", "switched", "current_gap_s", "nis",
                                              "dir_before_deg", "dir_after_deg"}));
    auto json = parse_json(slurp(dir_ + "/clean/manifest.json"));
    ASSERT_TRUE(json.ok()) << json.error();
    const JsonValue* h = json->find("health");
    ASSERT_NE(h, nullptr);
    EXPECT_EQ(h->find("resets")->number, 0.0);
    const JsonValue* c = h->find("corrections");
    EXPECT_EQ(c->find("accepted")->number, static_cast<double>(s.corrected));
    EXPECT_EQ(c->find("rejections")->find("no_map")->number, 1.0);
    EXPECT_EQ(json->find("modifiers")->array.size(), 0U);
}

TEST_F(HealthReplay, CorruptedImuBurstResetsOnceForSpeedThenTracks) {
    const io::PlumbConfig c = config();
    int corrupted = 0;
    const ReplaySummary s = replay("burst", c, [&](io::Source& src, ReplayOptions* opt) {
        CorruptImu bad(src, 12.0);
        auto r = run_replay(bad, c, *opt);
        EXPECT_TRUE(r.ok()) << r.error();
        corrupted = bad.corrupted;
        return *r;
    });
    EXPECT_EQ(corrupted, 20);  // 0.1 s at 200 Hz
    EXPECT_EQ(s.outcome, "R");
    EXPECT_EQ(s.resets, 1U);
    EXPECT_FALSE(s.has_eval);  // a stability outcome has no accuracy value
    auto json = parse_json(slurp(dir_ + "/burst/manifest.json"));
    ASSERT_TRUE(json.ok()) << json.error();
    EXPECT_EQ(json->find("eval"), nullptr);
    const JsonValue* h = json->find("health");
    EXPECT_EQ(h->find("resets_by_reason")->find("speed")->number, 1.0);
    ASSERT_EQ(h->find("reset_events")->array.size(), 1U);
    EXPECT_EQ(h->find("reset_events")->array[0].find("reason")->string, "speed");
    // After the map is rebuilt, every scan is an accepted correction at level OK.
    const auto after = rows_after(slurp(dir_ + "/burst/scans.csv"), 14.0);
    ASSERT_GT(after.size(), 300U);
    for (const auto& row : after) {
        EXPECT_EQ(row[1], "corrected") << row[0];
        EXPECT_EQ(row[row.size() - kLevelFromEnd], "OK") << row[0];
        EXPECT_EQ(row[row.size() - kLevelFromEnd + 1], "1") << row[0];  // resets so far
    }
}

TEST_F(HealthReplay, ThirtySecondLidarAbsenceResetsOnceForTheGapThenTracks) {
    const io::PlumbConfig c = config();
    const ReplaySummary s = replay("absence", c, [&](io::Source& src, ReplayOptions* opt) {
        io::ModifierSpec m;
        m.dropout_enabled = true;
        m.dropout.gap_s = 30.0;
        m.dropout.period_s = 1000.0;
        m.dropout.offset_s = 10.0;
        io::ModifierChain chain(src, m);
        opt->modifiers = &chain;
        auto r = run_replay(chain, c, *opt);
        EXPECT_TRUE(r.ok()) << r.error();
        return *r;
    });
    EXPECT_EQ(s.outcome, "R");
    EXPECT_EQ(s.resets, 1U);
    EXPECT_NEAR(s.longest_gap_s, 30.1, 0.15);
    auto json = parse_json(slurp(dir_ + "/absence/manifest.json"));
    ASSERT_TRUE(json.ok()) << json.error();
    const JsonValue* h = json->find("health");
    EXPECT_EQ(h->find("resets_by_reason")->find("correction_gap")->number, 1.0);
    const JsonValue& mod = json->find("modifiers")->array.at(0);
    EXPECT_EQ(mod.find("name")->string, "dropout");
    EXPECT_EQ(mod.find("scans_removed")->number, 300.0);
    // No IMU was refused during the absence (the ring propagates instead).
    EXPECT_EQ(json->find("rejections")->find("imu_buffer_full"), nullptr);
    const auto after = rows_after(slurp(dir_ + "/absence/scans.csv"), 40.3);
    ASSERT_GT(after.size(), 80U);
    for (const auto& row : after) {
        EXPECT_EQ(row[1], "corrected") << row[0];
        EXPECT_EQ(row[row.size() - kLevelFromEnd], "OK") << row[0];
    }
}

TEST_F(HealthReplay, MatchedSwitchKeepsTheHistoryBeforeItByteIdentical) {
    const io::PlumbConfig online_cfg = config();
    io::PlumbConfig sw = online_cfg;
    sw.health.switch_trigger = "at_time_s";
    sw.health.switch_at_time_s = 20.0;
    const ReplaySummary a = plain("sw_online", online_cfg);
    const ReplaySummary b = plain("sw_switched", sw);
    EXPECT_EQ(b.outcome, "ok");
    ASSERT_TRUE(b.switched);
    EXPECT_TRUE(b.has_eval);
    const auto ta = lines(slurp(dir_ + "/sw_online/trajectory.tum"));
    const auto tb = lines(slurp(dir_ + "/sw_switched/trajectory.tum"));
    const auto ca = lines(slurp(dir_ + "/sw_online/scans.csv"));
    const auto cb = lines(slurp(dir_ + "/sw_switched/scans.csv"));
    ASSERT_EQ(ta.size(), tb.size());
    ASSERT_EQ(ca.size(), cb.size());
    std::size_t first_switched = 0;
    for (std::size_t i = 1; i < cb.size(); ++i) {
        if (split(cb[i])[split(cb[i]).size() - kLevelFromEnd + 2] == "1") {
            first_switched = i;
            break;
        }
    }
    ASSERT_GT(first_switched, 100U);
    for (std::size_t i = 1; i < first_switched; ++i) {
        ASSERT_EQ(ca[i], cb[i]) << "scans.csv row " << i;
        ASSERT_EQ(ta[i], tb[i]) << "trajectory line " << i;  // line 0 is the header comment
    }
    EXPECT_NE(ca.back(), cb.back());
    // dim 21 and g constant (bit-exact as printed) from the switch on.
    const auto g_at = [](const std::string& row) {
        const auto c = split(row);
        return c[24] + "," + c[25] + "," + c[26];
    };
    const std::string g_fixed = g_at(cb[first_switched]);
    for (std::size_t i = first_switched; i < cb.size(); ++i) {
        EXPECT_EQ(split(cb[i])[7], "21") << i;
        EXPECT_EQ(g_at(cb[i]), g_fixed) << i;
    }
    auto json = parse_json(slurp(dir_ + "/sw_switched/manifest.json"));
    ASSERT_TRUE(json.ok());
    const JsonValue& e = json->find("health")->find("switch_events")->array.at(0);
    EXPECT_TRUE(e.find("accepted")->boolean);
    EXPECT_EQ(e.find("layout_before")->string, "online");
    EXPECT_EQ(e.find("layout_after")->string, "fix_g");
    EXPECT_GT(e.find("min_eigenvalue")->number, 0.0);
    EXPECT_NEAR(e.find("since_start_s")->number, 20.0, 0.1);
    EXPECT_EQ(json->find("dim")->number, 21.0);
    // Same history, same geometry: accuracy stays comparable.
    EXPECT_LT(b.ate_rmse_m, 2.0 * a.ate_rmse_m + 0.02);
}

TEST_F(HealthReplay, WeakGeometryModifiersAreCountedInTheManifest) {
    const io::PlumbConfig c = config();
    const ReplaySummary s = replay("weak", c, [&](io::Source& src, ReplayOptions* opt) {
        io::ModifierSpec m;
        m.range_cap_m = 20.0;
        m.fov_half_deg = 60.0;
        io::ModifierChain chain(src, m);
        opt->modifiers = &chain;
        auto r = run_replay(chain, c, *opt);
        EXPECT_TRUE(r.ok()) << r.error();
        return *r;
    });
    EXPECT_EQ(s.resets, 0U);
    auto json = parse_json(slurp(dir_ + "/weak/manifest.json"));
    ASSERT_TRUE(json.ok());
    const auto& mods = json->find("modifiers")->array;
    ASSERT_EQ(mods.size(), 2U);
    EXPECT_EQ(mods[0].find("name")->string, "range_cap");
    EXPECT_EQ(mods[1].find("name")->string, "fov");
    EXPECT_EQ(mods[0].find("scans_seen")->number, 500.0);
    EXPECT_GT(mods[1].find("points_removed")->number, mods[1].find("points_seen")->number * 0.5);
    EXPECT_NE(json->find("source")->string.find("fov +-60 deg"), std::string::npos);
}

TEST(ArcCheck, RatioOutsideTheBandIsAWarning) {
    EXPECT_TRUE(arc_ratio_ok(100.0, 100.0));
    EXPECT_TRUE(arc_ratio_ok(60.0, 100.0));
    EXPECT_TRUE(arc_ratio_ok(160.0, 100.0));
    EXPECT_FALSE(arc_ratio_ok(59.0, 100.0));
    EXPECT_FALSE(arc_ratio_ok(161.0, 100.0));
    EXPECT_TRUE(arc_ratio_ok(5.0, 0.0));
}

}  // namespace
}  // namespace plumb::bench
