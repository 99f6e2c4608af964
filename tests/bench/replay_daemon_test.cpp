// One driver: the daemon's pipeline (reader -> rings -> estimator thread -> publisher) and
// `plumb replay` (source -> driver -> files) give the same results from the same events, with
// no network in between:
// - the same trajectory, line for line as replay writes it (trajectory.tum);
// - under a dropout window (plumbd's --dropout, the replay's stream modifier) the same
//   correction-gap accounting scan by scan (scans.csv gap_s) and the same removed scans.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/bench/replay.hpp"
#include "plumb/io/modifiers.hpp"
#include "plumb/io/trajectory_io.hpp"
#include "plumb/service/pipeline.hpp"
#include "support/service_recording.hpp"

namespace plumb::bench {
namespace {

using test_support::Recording;

// The recording as a recorded stream (bag order), raw scans: replay preprocesses them.
class RecordingSource final : public io::Source {
  public:
    explicit RecordingSource(const Recording& rec) : rec_(rec) {}
    bool next(io::SourceEvent* ev) override {
        if (i_ >= rec_.order.size()) return false;
        const auto& e = rec_.order[i_++];
        ev->scan_preprocessed = false;
        if (e.is_scan) {
            ev->kind = io::EventKind::kScan;
            ev->scan = rec_.scans[e.index];
        } else {
            ev->kind = io::EventKind::kImu;
            ev->imu = rec_.imu[e.index];
        }
        return true;
    }
    const io::Diagnostics& diagnostics() const override { return diag_; }
    std::string describe() const override { return "synthetic recording"; }

  private:
    const Recording& rec_;
    std::size_t i_ = 0;
    io::Diagnostics diag_;
};

struct Row {
    std::string tum;  // the pose as replay writes it
    double gap_s;
};

class RowSink final : public service::OutputSink {
  public:
    void publish(const service::OutputRecord& r, const service::PublishInfo&) override {
        if (r.heartbeat) return;
        io::StampedPose p;
        p.stamp_s = r.stamp_s;
        p.pos_m = r.pos_world_m;
        p.q = r.q_world_imu;
        rows.push_back({io::tum_line(p), r.correction_gap_s});
    }
    std::vector<Row> rows;
};

std::vector<Row> run_daemon(const io::PlumbConfig& config, const Recording& rec,
                            const io::ModifierSpec& mods,
                            std::vector<io::ModifierReport>* reports) {
    service::Pipeline p(config);
    p.set_modifiers(mods);
    RowSink sink;
    p.add_sink(&sink);
    test_support::run_through(p, rec);
    *reports = p.modifier_reports();
    return sink.rows;
}

std::vector<Row> run_replay_rows(const io::PlumbConfig& config, const Recording& rec,
                                 const io::ModifierSpec& mods, const std::string& out,
                                 std::vector<io::ModifierReport>* reports) {
    RecordingSource src(rec);
    io::ModifierChain chain(src, mods);
    ReplayOptions opt;
    opt.out_dir = out;
    opt.progress = false;
    opt.timing = false;
    opt.modifiers = &chain;
    auto summary = run_replay(chain, config, opt);
    EXPECT_TRUE(summary.ok());
    *reports = chain.reports();
    std::vector<Row> rows;
    std::ifstream traj(out + "/trajectory.tum");
    std::ifstream csv(out + "/scans.csv");
    std::string line, row;
    std::getline(traj, line);  // comment
    std::getline(csv, row);    // header
    while (std::getline(traj, line) && std::getline(csv, row)) {
        // scans.csv: stamp_s,status,points_in,points_down,effective,iterations,converged,dim,gap_s
        std::stringstream ss(row);
        std::string field;
        for (int i = 0; i < 9; ++i) std::getline(ss, field, ',');
        rows.push_back({line + "\n", std::stod(field)});
    }
    return rows;
}

void expect_same(const std::vector<Row>& daemon, const std::vector<Row>& replay) {
    ASSERT_EQ(daemon.size(), replay.size());
    for (std::size_t i = 0; i < daemon.size(); ++i) {
        EXPECT_EQ(daemon[i].tum, replay[i].tum) << "scan " << i;
        // scans.csv prints gap_s with %.6f.
        EXPECT_NEAR(daemon[i].gap_s, replay[i].gap_s, 5e-7) << "scan " << i;
    }
}

std::string out_dir(const char* name) {
    const auto d =
        std::filesystem::temp_directory_path() / ("plumb_replay_daemon_" + std::string(name));
    std::filesystem::remove_all(d);
    return d.string();
}

TEST(ReplayDaemon, SameTrajectoryFromTheSameEvents) {
    const io::PlumbConfig config = test_support::rig_config();
    const Recording rec = test_support::make_recording(8.0);
    std::vector<io::ModifierReport> rd, rr;
    const auto daemon = run_daemon(config, rec, io::ModifierSpec{}, &rd);
    const auto replay = run_replay_rows(config, rec, io::ModifierSpec{}, out_dir("plain"), &rr);
    ASSERT_GE(replay.size(), 70U);
    expect_same(daemon, replay);
}

TEST(ReplayDaemon, DropoutGivesTheSameGapAccounting) {
    const io::PlumbConfig config = test_support::rig_config();
    const Recording rec = test_support::make_recording(12.0);
    io::ModifierSpec mods;
    mods.dropout_enabled = true;
    mods.dropout = {1.5, 5.0, 3.0, false};  // 1.5 s without scans at 3 s and at 8 s
    std::vector<io::ModifierReport> rd, rr;
    const auto daemon = run_daemon(config, rec, mods, &rd);
    const auto replay = run_replay_rows(config, rec, mods, out_dir("dropout"), &rr);
    expect_same(daemon, replay);
    ASSERT_EQ(rd.size(), 1U);
    ASSERT_EQ(rr.size(), 1U);
    EXPECT_EQ(rd[0].scans_removed, rr[0].scans_removed);
    EXPECT_EQ(rd[0].scans_removed, 30U);  // 2 windows x 15 scans at 10 Hz
    // The windows show as correction gaps of about 1.6 s (1.5 s plus one scan period).
    int long_gaps = 0;
    for (const Row& r : replay) long_gaps += r.gap_s > 1.55 && r.gap_s < 1.65 ? 1 : 0;
    EXPECT_EQ(long_gaps, 2);
}

}  // namespace
}  // namespace plumb::bench
