// The campaign report on synthetic results directories: the nominal factorial, the
// correction-regime boundary (where equivalence breaks per gap length and sequence class), the
// direction-factor table, R outcomes kept, per-pose APE and gravity traces with LiDAR gaps,
// the plots, the admission's perturbation-aware initial-direction audit and the shipped
// campaign files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "plumb/bench/eval.hpp"
#include "plumb/bench/study.hpp"
#include "plumb/io/sim/simulator.hpp"
#include "plumb/io/trajectory_io.hpp"
#include "support/bench_files.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::write_file;

constexpr double kPi = 3.14159265358979323846;

std::string num(double x) {
    char b[64];
    std::snprintf(b, sizeof(b), "%.9g", x);
    return b;
}

// A circle of radius 10 m at 2 m/s, 10 Hz for 40 s: the 30 m prefix ends at 15 s.
io::Trajectory circle_gt() {
    io::Trajectory t;
    for (int k = 0; k <= 400; ++k) {
        io::StampedPose p;
        p.stamp_s = 100.0 + 0.1 * k;
        const double a = 0.2 * 0.1 * k;
        p.pos_m = Eigen::Vector3d(10.0 * std::cos(a), 10.0 * std::sin(a), 0.0);
        t.push_back(p);
    }
    return t;
}

// The estimate follows GT exactly until 20 s, then drifts up at rate_mps.
io::Trajectory drifting(const io::Trajectory& gt, double rate_mps) {
    io::Trajectory est = gt;
    for (auto& p : est) {
        const double t = p.stamp_s - 100.0;
        if (t > 20.0) p.pos_m.z() += rate_mps * (t - 20.0);
    }
    return est;
}

class ReportTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = (fs::temp_directory_path() / ("plumb_report_test_" + std::string(info->name()) +
                                             "_" + std::to_string(::getpid())))
                   .string();
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        write_file(dir_ + "/cfg.yaml", "estimator:\n    gravity_mps2: 9.81\n");
        ASSERT_TRUE(io::write_tum(dir_ + "/gt.tum", circle_gt()).ok());
    }
    // PLUMB_KEEP_TEST_OUTPUT=1 keeps the directory, to look at the report and its plots.
    void TearDown() override {
        if (!HasFailure() && std::getenv("PLUMB_KEEP_TEST_OUTPUT") == nullptr) fs::remove_all(dir_);
    }

  public:
    // One synthetic run (study_runs() builds them outside the fixture).
    struct Run {
        std::string sequence, modifier, layout;
        std::string outcome = "ok";
        double ate_m = 1.0;
        double gravity_drift_deg = 0.0;  // g turns by this much over the run (scans.csv)
        bool dropout_3 = false;          // scans missing in [20, 23) s
        std::string dropout_params;      // the manifest's dropout modifier, or none
        std::string command;             // job.json
        std::string g0 = "[0, 0, -9.81]";
    };

  protected:
    // One results directory as the runner leaves it: campaign.yaml, jobs.csv, and per run
    // manifest.json, job.json, trajectory.tum, scans.csv.
    void make(const std::string& campaign_yaml, const std::vector<Run>& runs) {
        const std::string r = dir_ + "/results";
        write_file(r + "/campaign.yaml", campaign_yaml);
        std::string jobs =
            "id,sequence,modifier,layout,repeat,status,exit_code,wall_s,sleep_growth_s,outcome,"
            "dir\n";
        const io::Trajectory gt = circle_gt();
        for (const Run& run : runs) {
            const std::string id = run.sequence + "__" + run.modifier + "__" + run.layout + "__r0";
            jobs += id + "," + run.sequence + "," + run.modifier + "," + run.layout +
                    ",0,ran,0,1.0,0.0001," + run.outcome + "," + id + "\n";
            const std::string eval = run.outcome == "R"
                                         ? ""
                                         : ", \"eval\": {\"gt\": \"" + dir_ +
                                               "/gt.tum\", \"ate_rmse_m\": " + num(run.ate_m) +
                                               ", \"rmse_z_m\": " + num(0.3 * run.ate_m) + "}";
            write_file(r + "/" + id + "/manifest.json",
                       "{\"binary_hash\": \"b\", \"config\": \"" + dir_ +
                           "/cfg.yaml\", \"config_hash\": \"c\", \"input\": \"" + run.sequence +
                           ".bag\", \"input_hash\": \"" + run.sequence + "\", \"sequence\": \"" +
                           run.sequence + "\", \"layout\": \"" + run.layout +
                           "\", \"outcome\": \"" + run.outcome +
                           "\", \"counts\": {\"imu_events\": 8000, \"scan_events\": 400}, "
                           "\"init\": {\"gravity0_imu_mps2\": " +
                           run.g0 + "}, \"final_state\": {\"gravity_mps2\": [0, 0, -9.81]}" + eval +
                           (run.dropout_params.empty()
                                ? std::string()
                                : ", \"modifiers\": [{\"name\": \"dropout\", \"params\": \"" +
                                      run.dropout_params + "\", \"scans_removed\": 30}]") +
                           "}\n");
            write_file(r + "/" + id + "/job.json", "{\"command\": \"" + run.command + "\"}");
            ASSERT_TRUE(io::write_tum(r + "/" + id + "/trajectory.tum",
                                      drifting(gt, run.layout == "online" ? 0.01 : 0.1))
                            .ok());
            std::string scans = "stamp_s,status,g_x_mps2,g_y_mps2,g_z_mps2\n";
            for (int k = 0; k <= 400; ++k) {
                const double t = 0.1 * k;
                if (run.dropout_3 && t >= 20.0 - 1e-9 && t < 23.0 - 1e-9) continue;
                const double a = run.gravity_drift_deg * kPi / 180.0 * (k / 400.0);
                scans += num(100.0 + t) + ",corrected," + num(9.81 * std::sin(a)) + ",0," +
                         num(-9.81 * std::cos(a)) + "\n";
            }
            write_file(r + "/" + id + "/scans.csv", scans);
        }
        write_file(r + "/jobs.csv", jobs);
    }

    std::string dir_;
};

// Log ratios fix_g/online per sequence and modifier: clean and 1 s gaps 0.006/0.004 (mean
// 0.005), 3 s gaps 0.45/0.35 (mean 0.4: +49.18%); the direction factor at 2 deg adds -0.1 and
// the small pattern again.
std::vector<ReportTest::Run> study_runs() {
    const std::map<std::string, double> online = {
        {"vehicle_a", 1.0}, {"vehicle_b", 2.0}, {"handheld_a", 1.5}, {"handheld_b", 0.5}};
    const std::map<std::string, double> small = {
        {"vehicle_a", 0.006}, {"vehicle_b", 0.004}, {"handheld_a", 0.006}, {"handheld_b", 0.004}};
    const std::map<std::string, double> gap3 = {
        {"vehicle_a", 0.45}, {"vehicle_b", 0.35}, {"handheld_a", 0.45}, {"handheld_b", 0.35}};
    std::vector<ReportTest::Run> runs;
    for (const char* layout : {"online", "fix_g"}) {
        const bool fix = std::string(layout) == "fix_g";
        for (const auto& [seq, base] : online) {
            for (const char* mod : {"clean", "dropout_1_20", "dropout_3_20", "dirfac_2_3_20"}) {
                ReportTest::Run r;
                r.sequence = seq;
                r.modifier = mod;
                r.layout = layout;
                const std::string m = mod;
                double d = 0.0;
                if (fix) d = m == "clean" || m == "dropout_1_20" ? small.at(seq) : gap3.at(seq);
                if (m == "dirfac_2_3_20") d += -0.1 + small.at(seq);
                r.ate_m = base * std::exp(d);
                r.dropout_3 = m == "dropout_3_20" || m == "dirfac_2_3_20";
                // dropout_3_20 reports its windows; dirfac_2_3_20 leaves them to the scan gaps.
                if (m == "dropout_3_20") r.dropout_params = "3/20@20";
                r.gravity_drift_deg = fix ? 0.0 : 0.5;
                // A reset under 3 s gaps: counted, never dropped, no accuracy value.
                if (fix && seq == "handheld_b" && m == "dropout_3_20") r.outcome = "R";
                runs.push_back(r);
            }
        }
    }
    return runs;
}

const char* kStudyCampaign =
    "name: synthetic\n"
    "output: results\n"
    "sequences:\n"
    "  - {name: vehicle_a, bag: a.bag, config: cfg.yaml}\n"
    "layouts: [online, fix_g]\n"
    "modifiers:\n"
    "  clean: \"\"\n"
    "  dropout_1_20: \"--dropout 1/20\"\n"
    "  dropout_3_20: \"--dropout 3/20\"\n"
    "  dirfac_2_3_20: \"--dropout 3/20 --set estimator.direction_factor.enabled=true --set "
    "estimator.direction_factor.sigma_deg=2\"\n";

TEST_F(ReportTest, StudyTablesBoundaryDirectionFactorAndOutcomes) {
    make(kStudyCampaign, study_runs());
    ReportOptions opt;
    opt.plots = false;
    auto rep = write_report(dir_ + "/results", opt);
    ASSERT_TRUE(rep.ok()) << rep.error();
    EXPECT_EQ(rep->markdown_path, dir_ + "/results/report/report.md");
    const std::string md = slurp(rep->markdown_path);

    // (a) the nominal cell: log ratios 0.006/0.004, mean 0.005, 90% CI t(0.95, 3) sd/sqrt(4).
    EXPECT_NE(
        md.find(
            "## Nominal factorial: continuous correction, modifier `clean` (no stream modifier)"),
        std::string::npos)
        << md;
    const double half = 2.353363 * (0.002 / std::sqrt(3.0)) / 2.0;
    char row[160];
    std::snprintf(row, sizeof(row),
                  "| fix_g | ATE | 5%% | 4 | +0.50%% | [%+.2f%%, %+.2f%%] | <1e-4 | equivalent |",
                  100 * (std::exp(0.005 - half) - 1), 100 * (std::exp(0.005 + half) - 1));
    EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
    EXPECT_NE(md.find("| fix_g | RMSE_z | 2% | 4 | +0.50%"), std::string::npos) << md;

    // (b) the boundary: all sequences, G = 3 s: mean log ratio of 0.45, 0.35, 0.45 (handheld_b
    // reset under fix_g): 0.41667 -> +51.69%; vehicle only: 0.4 -> +49.18%; handheld: n = 1.
    EXPECT_NE(md.find("| fix_g | all | 3 | dropout_3_20 | 3 | +51.69% |"), std::string::npos) << md;
    EXPECT_NE(md.find("| fix_g | vehicle | 3 | dropout_3_20 | 2 | +49.18% |"), std::string::npos)
        << md;
    EXPECT_NE(md.find("| fix_g | handheld | 3 | dropout_3_20 | 1 | +56.83% | - | - | n=1, no test"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("| fix_g | all | 0 | clean | 4 | +0.50%"), std::string::npos) << md;
    // The reset is shown in both tables that use the cell.
    EXPECT_NE(md.find("| fix_g: R 1, ok 3; online: ok 4 |"), std::string::npos) << md;
    EXPECT_NE(md.find("| factor: ok 4; reference: R 1, ok 3 |"), std::string::npos) << md;
    EXPECT_NE(md.find("- fix_g vs online, all sequences: equivalent (TOST 5%) on ATE and RMSE_z "
                      "up to G = 1 s; breaks at G = 3 s (ATE and RMSE_z)"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("- fix_g vs online, handheld sequences: equivalent (TOST 5%) on ATE and "
                      "RMSE_z up to G = 1 s; breaks at G = 3 s (ATE and RMSE_z)"),
              std::string::npos)
        << md;

    // (c) the direction factor against dropout_3_20 within each layout: online -0.1 + 0.005
    // (4 pairs, -9.06%); fix_g loses handheld_b to the reset (3 pairs: mean -0.1 + 0.016 / 3,
    // -9.03%).
    EXPECT_NE(md.find("| 2 | online | dirfac_2_3_20 | dropout_3_20 | 4 | -9.06% |"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("| 2 | fix_g | dirfac_2_3_20 | dropout_3_20 | 3 | -9.03% |"),
              std::string::npos)
        << md;

    // Traces: the R run has no APE and says why; gaps are where the scans are missing.
    EXPECT_NE(md.find("handheld_b__dropout_3_20__fix_g__r0 (R): outcome R (reset): no accuracy "
                      "value"),
              std::string::npos)
        << md;
    const std::string gaps = slurp(dir_ + "/results/report/gaps.csv");
    EXPECT_NE(gaps.find("vehicle_a__dropout_3_20__online__r0,120.000000,123.000000,dropout\n"),
              std::string::npos)
        << gaps;
    EXPECT_NE(gaps.find("vehicle_a__dirfac_2_3_20__online__r0,119.900000,123.000000,gap\n"),
              std::string::npos)
        << gaps;
    EXPECT_EQ(gaps.find("__clean__"), std::string::npos) << gaps;
    // APE: identity alignment on the first 15 s, then the fix_g estimate climbs 0.1 m/s.
    std::ifstream ape(dir_ + "/results/report/ape/vehicle_a__clean__fix_g__r0.csv");
    std::string line;
    ASSERT_TRUE(std::getline(ape, line));
    EXPECT_EQ(line, "t_s,ape_m,err_z_m");
    int rows = 0;
    double at_30 = -1.0, z_at_30 = 0.0;
    while (std::getline(ape, line)) {
        ++rows;
        double t = 0, e = 0, z = 0;
        ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &e, &z), 3) << line;
        if (std::fabs(t - 130.0) < 1e-6) {
            at_30 = e;
            z_at_30 = z;
        }
    }
    EXPECT_EQ(rows, 401);
    EXPECT_NEAR(at_30, 1.0, 1e-4);
    EXPECT_NEAR(z_at_30, 1.0, 1e-4);
    // Gravity: online turns by 0.5 deg over the run, fixed stays at 0.
    const std::string g_online =
        slurp(dir_ + "/results/report/gravity/vehicle_a__clean__online__r0.csv");
    EXPECT_NE(g_online.find("140.000000,0.500000"), std::string::npos) << g_online.substr(0, 200);
    const std::string g_fix =
        slurp(dir_ + "/results/report/gravity/vehicle_a__clean__fix_g__r0.csv");
    EXPECT_NE(g_fix.find("140.000000,0.000000"), std::string::npos);
    // The effects the plot draws: the 5% rows with CIs.
    const std::string effects = slurp(dir_ + "/results/report/effects.csv");
    EXPECT_NE(effects.find("clean,fix_g vs online,ATE,4,0.5013,"), std::string::npos) << effects;
    EXPECT_NE(effects.find("direction factor vs none,sigma 2 deg / online,ATE,4,-9.0627,"),
              std::string::npos)
        << effects;
}

TEST_F(ReportTest, MissingDataGivesLinesNotACrash) {
    // One layout, no dropouts, no factor, no timing, no campaign copy, a run without scans.
    const std::string r = dir_ + "/results";
    std::vector<Run> runs(1);
    runs[0].sequence = "s";
    runs[0].modifier = "range_20";
    runs[0].layout = "online";
    make(
        "name: bare\noutput: results\nsequences:\n  - {name: s, bag: s.bag, config: c.yaml}\n"
        "layouts: [online]\nmodifiers:\n  range_20: \"--range-cap 20\"\n",
        runs);
    fs::remove(r + "/campaign.yaml");
    fs::remove(r + "/s__range_20__online__r0/scans.csv");
    ReportOptions opt;
    opt.plots = false;
    opt.markdown_path = dir_ + "/out/bare.md";
    auto rep = write_report(r, opt);
    ASSERT_TRUE(rep.ok()) << rep.error();
    EXPECT_EQ(rep->markdown_path, dir_ + "/out/bare.md");
    EXPECT_TRUE(fs::is_regular_file(dir_ + "/out/bare_files/runs.csv"));
    const std::string md = slurp(rep->markdown_path);
    for (const char* line :
         {"no `clean` modifier): no nominal table.", "One layout only: no layout comparison.",
          "No dropout modifiers (`--dropout G/P`) in this campaign: no boundary table.",
          "No modifier enables the direction factor", "## Runtime\n\nNo run gave timing",
          "s__range_20__online__r0 (ok): no scans.csv"}) {
        EXPECT_NE(md.find(line), std::string::npos) << line << "\n" << md;
    }
    // A missing results directory is an error, not a crash.
    auto none = write_report(dir_ + "/nothing", opt);
    ASSERT_FALSE(none.ok());
    EXPECT_NE(none.error().find("jobs.csv"), std::string::npos) << none.error();
}

TEST_F(ReportTest, PlotsAreWrittenAndNonTrivial) {
    const std::string probe = std::string(PLUMB_PYTHON) + " -c 'import matplotlib' 2>/dev/null";
    if (std::system(probe.c_str()) != 0) {
        GTEST_SKIP() << PLUMB_PYTHON << " has no matplotlib (apt install python3-matplotlib)";
    }
    make(kStudyCampaign, study_runs());
    ReportOptions opt;
    opt.script = std::string(PLUMB_SOURCE_DIR) + "/bench/scripts/report.py";
    auto rep = write_report(dir_ + "/results", opt);
    ASSERT_TRUE(rep.ok()) << rep.error();
    EXPECT_TRUE(rep->plot_message.empty()) << rep->plot_message;
    std::vector<std::string> names;
    for (const auto& p : rep->plots) names.push_back(fs::path(p).filename().string());
    const std::vector<std::string> want = {"ape_clean.png",
                                           "ape_dirfac_2_3_20.png",
                                           "ape_dropout_1_20.png",
                                           "ape_dropout_3_20.png",
                                           "ate_ratios.png",
                                           "effects.png",
                                           "gravity_clean.png",
                                           "gravity_dirfac_2_3_20.png",
                                           "gravity_dropout_1_20.png",
                                           "gravity_dropout_3_20.png"};
    EXPECT_EQ(names, want);
    for (const auto& p : rep->plots) {
        // A PNG with drawn content: the signature, and more than an empty canvas compresses to.
        const std::string bytes = slurp(p);
        EXPECT_EQ(bytes.substr(1, 3), "PNG") << p;
        EXPECT_GT(bytes.size(), 15000u) << p;
    }
    const std::string md = slurp(rep->markdown_path);
    EXPECT_NE(md.find("![paired effects with 90% CIs (5% margin shaded)](effects.png)"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("(ape_dropout_3_20.png)"), std::string::npos);
}

// The runtime campaign's shape: serial A/B pairs in alternating order (r0: A B, r1: B A); the
// report shows each pair in the order it ran, the per-layout medians and the shares.
TEST_F(ReportTest, RuntimeTablesKeepTheSerialOrderOfEachPair) {
    const std::string r = dir_ + "/rt";
    std::string jobs =
        "id,sequence,modifier,layout,repeat,status,exit_code,wall_s,sleep_growth_s,outcome,dir\n";
    const std::vector<std::pair<const char*, int>> order = {
        {"online", 0}, {"fix_g", 0}, {"fix_g", 1}, {"online", 1}};
    for (const auto& [layout, repeat] : order) {
        const std::string id = std::string("s__clean__") + layout + "__r" + std::to_string(repeat);
        jobs += id + ",s,clean," + layout + "," + std::to_string(repeat) + ",ran,0,1.0,0.0,ok," +
                id + "\n";
        const bool fix = std::string(layout) == "fix_g";
        std::string csv = "stamp_s,status,core_ms,match_ms,jacobian_ms,algebra_ms\n";
        for (int k = 0; k < 120; ++k) {
            // Warm-up scans (the first 100) are slow and must not count.
            const double core = k < 100 ? 80.0 : 10.0 + repeat;
            const double algebra = k < 100 ? 5.0 : (fix ? 0.37 : 0.40);
            csv += std::to_string(k) + ".0,corrected," + num(core) + "," + num(0.88 * core) +
                   ",0.2," + num(algebra) + "\n";
        }
        write_file(r + "/" + id + "/scans.csv", csv);
    }
    write_file(r + "/jobs.csv", jobs);
    auto rt = runtime_audit(r);
    ASSERT_TRUE(rt.ok()) << rt.error();
    ASSERT_EQ(rt->pairs.size(), 2u);
    EXPECT_EQ(rt->pairs[0].first_layout, "online");
    EXPECT_EQ(rt->pairs[1].first_layout, "fix_g");
    EXPECT_EQ(rt->pairs_a_first, 1u);
    EXPECT_EQ(rt->pairs_b_first, 1u);
    EXPECT_NEAR(rt->pairs[1].a_core_ms, 11.0, 1e-12);
    EXPECT_NEAR(rt->pairs[1].b_algebra_ms, 0.37, 1e-12);

    ReportOptions opt;
    opt.plots = false;
    auto rep = write_report(r, opt);
    ASSERT_TRUE(rep.ok()) << rep.error();
    const std::string md = slurp(rep->markdown_path);
    for (const char* line :
         {"(order as run: A first in 1, B first in 1)",
          "| s | clean | 1 | fix_g | 11.000 | 11.000 | +0.000 | 0.400 | 0.370 | -0.030 |",
          "| online | 2 | 10.500 | 0.400 | 88.0% | 3.8% |",
          "median algebra difference -0.030 ms (-7.50%)"}) {
        EXPECT_NE(md.find(line), std::string::npos) << line << "\n" << md;
    }
}

TEST_F(ReportTest, InitialDirectionAuditComparesRunsWithTheSamePerturbation) {
    const char* campaign =
        "name: tilt\noutput: results\nsequences:\n  - {name: s, bag: s.bag, config: c.yaml}\n"
        "layouts: [online, fix_g]\nmodifiers:\n  clean: \"\"\n"
        "  tilt_1: \"--set estimator.init.gravity_error_deg=1\"\n";
    // g0 tilted by 1 deg in both layouts of tilt_1: a deliberate perturbation, not a failure.
    const std::string tilted =
        "[" + num(9.81 * std::sin(kPi / 180)) + ", 0, " + num(-9.81 * std::cos(kPi / 180)) + "]";
    std::vector<Run> runs;
    for (const char* layout : {"online", "fix_g"}) {
        for (const char* mod : {"clean", "tilt_1"}) {
            Run r;
            r.sequence = "s";
            r.modifier = mod;
            r.layout = layout;
            if (std::string(mod) == "tilt_1") {
                r.g0 = tilted;
                r.command = "plumb replay s.bag --set estimator.init.gravity_error_deg=1";
            }
            runs.push_back(r);
        }
    }
    make(campaign, runs);
    Campaign c;
    auto adm = admit_campaign(c, dir_ + "/results");
    ASSERT_TRUE(adm.ok()) << adm.error();
    const AdmissionCheck* g0 = nullptr;
    for (const auto& ch : adm->checks) {
        if (ch.name == "gravity0_direction") g0 = &ch;
    }
    ASSERT_NE(g0, nullptr);
    EXPECT_EQ(g0->status, "pass") << g0->detail;
    EXPECT_NE(g0->detail.find("2 paired set(s), max 0.0000 deg"), std::string::npos) << g0->detail;
    EXPECT_NE(g0->detail.find("s/tilt_1/r0 [init gravity_error_deg=1] online~fix_g 0.0000 deg"),
              std::string::npos)
        << g0->detail;
    EXPECT_NE(g0->detail.find("s/clean/r0 [init none]"), std::string::npos) << g0->detail;

    // One layout missing the tilt inside the set: that is a failure, named.
    runs[3].g0 = "[0, 0, -9.81]";  // fix_g, tilt_1
    make(campaign, runs);
    adm = admit_campaign(c, dir_ + "/results");
    ASSERT_TRUE(adm.ok()) << adm.error();
    for (const auto& ch : adm->checks) {
        if (ch.name != "gravity0_direction") continue;
        EXPECT_EQ(ch.status, "fail");
        EXPECT_NE(ch.detail.find("s/tilt_1/r0 [init gravity_error_deg=1] 1.000 deg"),
                  std::string::npos)
            << ch.detail;
    }
}

TEST_F(ReportTest, ApeCsvHasOneRowPerAssociatedPose) {
    const io::Trajectory gt = circle_gt();
    const EvalResult r = evaluate(gt, drifting(gt, 0.05), EvalOptions{});
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_TRUE(write_ape_csv(dir_ + "/ape.csv", r).ok());
    std::ifstream in(dir_ + "/ape.csv");
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "t_s,ape_m,err_z_m");
    double sum_sq = 0.0, sum_sq_z = 0.0;
    std::size_t n = 0;
    while (std::getline(in, line)) {
        double t = 0, e = 0, z = 0;
        ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &e, &z), 3);
        EXPECT_NEAR(t, gt[n].stamp_s, 1e-9);
        sum_sq += e * e;
        sum_sq_z += z * z;
        ++n;
    }
    ASSERT_EQ(n, r.pairs);
    // The rows reproduce the metrics (to the printed 1e-6 m).
    EXPECT_NEAR(std::sqrt(sum_sq / n), r.ate_rmse_m, 1e-6);
    EXPECT_NEAR(std::sqrt(sum_sq_z / n), r.rmse_z_m, 1e-6);
    EvalResult bad = r;
    bad.status = EvalStatus::kTooFewPairs;
    bad.message = "only 2 associated poses";
    auto refused = write_ape_csv(dir_ + "/bad.csv", bad);
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.error().find("only 2 associated poses"), std::string::npos);
    EXPECT_FALSE(write_ape_csv(dir_ + "/no/such/dir/ape.csv", r).ok());
}

TEST_F(ReportTest, PlumbEvalWritesApeOutAndPlumbReportRuns) {
    const std::string plumb = std::string(PLUMB_BINARY_DIR) + "/bench/plumb";
    if (!fs::exists(plumb)) GTEST_SKIP() << plumb << " is not built (cmake --build --target plumb)";
    ASSERT_TRUE(io::write_tum(dir_ + "/est.tum", drifting(circle_gt(), 0.05)).ok());
    const std::string cmd = plumb + " eval --gt " + dir_ + "/gt.tum --est " + dir_ +
                            "/est.tum --ape-out " + dir_ + "/ape.csv > " + dir_ + "/eval.txt";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir_ + "/eval.txt");
    const std::string ape = slurp(dir_ + "/ape.csv");
    EXPECT_EQ(ape.rfind("t_s,ape_m,err_z_m\n100.000000000,", 0), 0u) << ape.substr(0, 100);
    EXPECT_NE(slurp(dir_ + "/eval.txt").find("per-pose errors"), std::string::npos);

    make(kStudyCampaign, study_runs());
    const std::string rep = plumb + " report " + dir_ + "/results --no-plots --out " + dir_ +
                            "/r.md > " + dir_ + "/report.txt 2>&1";
    ASSERT_EQ(std::system(rep.c_str()), 0) << slurp(dir_ + "/report.txt");
    EXPECT_NE(slurp(dir_ + "/r.md").find("## Correction-regime boundary"), std::string::npos);
    // The alias writes the same tables.
    const std::string alias = plumb + " study report " + dir_ + "/results --no-plots --out " +
                              dir_ + "/alias > " + dir_ + "/alias.txt 2>&1";
    ASSERT_EQ(std::system(alias.c_str()), 0) << slurp(dir_ + "/alias.txt");
    EXPECT_EQ(slurp(dir_ + "/alias/report.md"), slurp(dir_ + "/r.md"));
    const std::string usage = plumb + " report > /dev/null 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(usage.c_str())), 2);
}

// Every shipped campaign parses; keys another part of the tree has not added yet are the only
// acceptable parse failure, and each expands on a stand-in of the simulated core suite.
TEST_F(ReportTest, ShippedCampaignFilesParseAndExpandOnTheCoreSuite) {
    const std::string suite = dir_ + "/suite";
    std::string csv = "name,bag,gt,lidar,config,duration_s\n";
    for (const auto& e : sim::core_suite(1)) {
        csv += e.name + "," + e.name + ".bag," + e.name + ".gt.tum,x," + dir_ + "/cfg.yaml,1\n";
        write_file(suite + "/" + e.name + ".bag", "x");
        write_file(suite + "/" + e.name + ".gt.tum", "x");
    }
    write_file(suite + "/suite.csv", csv);
    const std::map<std::string, std::size_t> want_jobs = {{"factorial", 14 * 4},
                                                          {"dropout", 14 * 5 * 2},
                                                          {"range_fov", 14 * 3 * 2},
                                                          {"matched_switch", 14 * 6},
                                                          {"runtime", 2 * 2 * 4},
                                                          {"direction_factor", 2 * 4 * 2},
                                                          {"init_error", 2 * 7 * 2},
                                                          {"imu_weighting", 2 * 8 * 2},
                                                          {"dynamic_starts", 3 * 4 * 4},
                                                          {"lio_sam_transfer", 14 * 4 * 2},
                                                          {"direction_factor_smoother", 2 * 4 * 2}};
    std::size_t seen = 0;
    for (const auto& entry :
         fs::directory_iterator(std::string(PLUMB_SOURCE_DIR) + "/bench/campaigns")) {
        if (entry.path().extension() != ".yaml") continue;
        const std::string path = entry.path().string();
        const std::string text = slurp(path);
        EXPECT_EQ(text.rfind("# ", 0), 0u) << path << ": starts with a header comment";
        EXPECT_NE(text.find("plumb study bench/campaigns/" + entry.path().filename().string()),
                  std::string::npos)
            << path << ": the header names the command";
        auto strict = load_campaign(path);
        if (!strict.ok()) {
            // Only the overrides announced for the direction factor, the init perturbation and
            // the IMU weighting may still be missing from the schema.
            const std::string& e = strict.error();
            const bool pending = e.find(": not a config key") != std::string::npos &&
                                 (e.find("estimator.direction_factor.") != std::string::npos ||
                                  e.find("estimator.init.gravity_error") != std::string::npos ||
                                  e.find("estimator.init.coupled_bias_acc") != std::string::npos ||
                                  e.find("estimator.noise.") != std::string::npos);
            EXPECT_TRUE(pending) << e;
        }
        auto c = load_campaign(path, /*check_config_keys=*/false);
        ASSERT_TRUE(c.ok()) << c.error();
        c->suite = suite;
        auto jobs = expand_campaign(*c);
        ASSERT_TRUE(jobs.ok()) << path << ": " << jobs.error();
        ASSERT_EQ(want_jobs.count(c->name), 1u) << c->name;
        EXPECT_EQ(jobs->size(), want_jobs.at(c->name)) << c->name;
        ++seen;
    }
    EXPECT_EQ(seen, want_jobs.size());
}

}  // namespace
}  // namespace plumb::bench
