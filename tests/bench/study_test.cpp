// Campaigns: parsing and validation with file lines, expansion, the runner (resume, serial
// lock), admission on synthetic manifests, and one tiny real campaign. The Slurm path is in
// study_slurm_test.cpp.
#include "plumb/bench/study.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "plumb/bench/json.hpp"
#include "plumb/bench/write_bag.hpp"
#include "support/bench_files.hpp"
#include "support/sim_fixture.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::write_file;

class StudyTest : public ::testing::Test {
  protected:
    void SetUp() override {
        // One directory per test and process: ctest runs tests in parallel processes.
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = (fs::temp_directory_path() / ("plumb_study_test_" + std::string(info->name()) + "_" +
                                             std::to_string(::getpid())))
                   .string();
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        // Existing files for expansion (contents do not matter until something replays them).
        write_file(dir_ + "/a.bag", "x");
        write_file(dir_ + "/b.bag", "x");
        write_file(dir_ + "/a.gt.tum", "x");
        write_file(dir_ + "/c.yaml", "x");
    }
    void TearDown() override {
        if (!HasFailure()) fs::remove_all(dir_);
    }

    // Two sequences, 3 layouts, 2 modifiers, 2 repeats.
    std::string campaign_text(const std::string& extra = "") const {
        return "name: t\n"
               "output: " +
               dir_ +
               "/results\n"
               "sequences:\n"
               "  - {name: a, bag: " +
               dir_ + "/a.bag, gt: " + dir_ + "/a.gt.tum, config: " + dir_ +
               "/c.yaml}\n"
               "  - {name: b, bag: " +
               dir_ + "/b.bag, config: " + dir_ +
               "/c.yaml}\n"
               "layouts: [online, fix_g, fix_ba]\n"
               "modifiers:\n"
               "  clean: \"\"\n"
               "  dropout_3_20: \"--dropout 3/20\"\n"
               "repeats: 2\n"
               "workers: 2\n" +
               extra;
    }

    // A stand-in for `plumb replay`: writes a manifest into its --out directory, so the runner
    // can be tested without running the estimator.
    std::string fake_binary() const {
        const std::string path = dir_ + "/fake_replay.sh";
        write_file(path,
                   "#!/bin/sh\n"
                   "out=''\n"
                   "while [ $# -gt 0 ]; do [ \"$1\" = --out ] && out=$2; shift; done\n"
                   "mkdir -p \"$out\"\n"
                   "echo '{\"layout\": \"online\", \"outcome\": \"ok\", \"input\": \"a.bag\"}' > "
                   "\"$out/manifest.json\"\n");
        fs::permissions(path, fs::perms::owner_all);
        return path;
    }

    std::string dir_;
};

TEST_F(StudyTest, ExpandsLayoutsSequencesModifiersRepeatsInAFixedOrder) {
    auto c = parse_campaign(campaign_text(), "t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok()) << jobs.error();
    ASSERT_EQ(jobs->size(), 3u * 2u * 2u * 2u);
    EXPECT_EQ((*jobs)[0].id, "a__clean__online__r0");
    EXPECT_EQ((*jobs)[1].id, "a__clean__online__r1");
    EXPECT_EQ((*jobs)[2].id, "a__dropout_3_20__online__r0");
    EXPECT_EQ((*jobs)[4].id, "b__clean__online__r0");
    EXPECT_EQ((*jobs)[8].id, "a__clean__fix_g__r0");
    EXPECT_EQ((*jobs)[23].id, "b__dropout_3_20__fix_ba__r1");
    // The command line: the runner's flags, the ground truth where there is one, the modifier.
    const std::vector<std::string> want = {"replay",
                                           dir_ + "/a.bag",
                                           "--config",
                                           dir_ + "/c.yaml",
                                           "--layout",
                                           "online",
                                           "--out",
                                           dir_ + "/results/a__dropout_3_20__online__r0",
                                           "--no-progress",
                                           "--gt",
                                           dir_ + "/a.gt.tum",
                                           "--dropout",
                                           "3/20"};
    EXPECT_EQ((*jobs)[2].args, want);
    EXPECT_EQ(std::count((*jobs)[4].args.begin(), (*jobs)[4].args.end(), "--gt"), 0);
    // Deterministic: the same text gives the same list; ids are unique.
    auto again = expand_campaign(*parse_campaign(campaign_text(), "t.yaml"));
    std::set<std::string> ids;
    for (std::size_t i = 0; i < jobs->size(); ++i) {
        EXPECT_EQ((*jobs)[i].id, (*again)[i].id);
        EXPECT_EQ((*jobs)[i].args, (*again)[i].args);
        ids.insert((*jobs)[i].id);
    }
    EXPECT_EQ(ids.size(), jobs->size());
}

TEST_F(StudyTest, AlternatingOrderReversesTheLayoutsOnOddRepeats) {
    auto c = parse_campaign(campaign_text("order: alternating\nmode: serial\n"), "t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->workers, 1);  // serial forces one worker
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok()) << jobs.error();
    ASSERT_EQ(jobs->size(), 24u);
    const char* want[] = {"a__clean__online__r0",       "a__clean__fix_g__r0",
                          "a__clean__fix_ba__r0",       "a__clean__fix_ba__r1",
                          "a__clean__fix_g__r1",        "a__clean__online__r1",
                          "a__dropout_3_20__online__r0"};
    for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ((*jobs)[i].id, want[i]) << i;
}

TEST_F(StudyTest, ValidationErrorsNameTheFileAndLine) {
    struct Case {
        std::string text;
        std::string expect;
    };
    const std::string head = "name: t\noutput: out\nsequences: [{bag: " + dir_ +
                             "/a.bag, config: " + dir_ + "/c.yaml}]\n";
    const std::vector<Case> cases = {
        {head + "layouts: [online]\nworker: 2\n", "t.yaml:5: error: worker: unknown key"},
        {head + "layouts: [online, fix_q]\n", "t.yaml:4: error: layouts: unknown layout 'fix_q'"},
        {head + "layouts: [online]\nmodifiers:\n  bad: \"--dropout 5/3\"\n",
         "t.yaml:6: error: modifiers.bad: --dropout"},
        {head + "layouts: [online]\nmodifiers:\n  x: \"--layout fix_g\"\n",
         "t.yaml:6: error: modifiers.x: '--layout' is not a campaign replay flag"},
        {head + "layouts: [online]\nrepeats: 0\n", "t.yaml:5: error: repeats: must be in [1"},
        {head + "layouts: [online]\nmode: fast\n", "t.yaml:5: error: mode: parallel or serial"},
        {head + "layouts: [online]\ncontrasts:\n  - {name: c, baseline: clean, treatment: nope}\n",
         "t.yaml:6: error: contrasts.c: no modifier named 'nope'"},
        {"name: t\nlayouts: [online]\n", "error: output: a campaign needs an output directory"},
        {"name: t\noutput: o\nlayouts: [online\n", "t.yaml:4: error: YAML syntax error"},
        {head + "layouts: [online]\nsequences: []\n", "t.yaml:5: error: sequences: duplicate key"},
    };
    for (const auto& k : cases) {
        auto c = parse_campaign(k.text, "t.yaml");
        ASSERT_FALSE(c.ok()) << k.text;
        EXPECT_NE(c.error().find(k.expect), std::string::npos)
            << "got: " << c.error() << "\nwant: " << k.expect;
    }
    // A missing bag is found at expansion, with the sequence named.
    auto c = parse_campaign(
        "name: t\noutput: o\nsequences: [{name: s, bag: /nonexistent.bag, "
        "config: " +
            dir_ + "/c.yaml}]\nlayouts: [online]\n",
        "t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_FALSE(jobs.ok());
    EXPECT_NE(jobs.error().find("sequence s: bag /nonexistent.bag not found"), std::string::npos);
}

TEST_F(StudyTest, ReadsSequencesFromASuiteDirectory) {
    write_file(dir_ + "/suite/suite.csv",
               "name,bag,gt,lidar,config,duration_s\n"
               "s1,s1.bag,s1.gt.tum,vlp16," +
                   dir_ +
                   "/c.yaml,8\n"
                   "s2,s2.bag,s2.gt.tum,vlp16," +
                   dir_ + "/c.yaml,8\n");
    for (const char* f : {"s1.bag", "s1.gt.tum", "s2.bag", "s2.gt.tum"}) {
        write_file(dir_ + "/suite/" + f, "x");
    }
    auto c = parse_campaign("name: t\noutput: o\nsuite: " + dir_ +
                                "/suite\nsuite_sequences: [s2]\nlayouts: [online, fix_g]\n",
                            "t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok()) << jobs.error();
    ASSERT_EQ(jobs->size(), 2u);
    EXPECT_EQ((*jobs)[0].id, "s2__clean__online__r0");
    EXPECT_EQ((*jobs)[0].sequence.bag, dir_ + "/suite/s2.bag");
    EXPECT_EQ((*jobs)[0].sequence.gt, dir_ + "/suite/s2.gt.tum");
    c->suite_filter = {"s9"};
    auto missing = expand_campaign(*c);
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.error().find("'s9' is not in"), std::string::npos) << missing.error();
}

TEST_F(StudyTest, RunnerResumesFromManifestsAndWritesJobsCsv) {
    auto c = parse_campaign(campaign_text(), dir_ + "/t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok()) << jobs.error();
    StudyRunOptions opt;
    opt.binary = fake_binary();
    opt.quiet = true;
    auto first = run_campaign(*c, *jobs, opt);
    ASSERT_TRUE(first.ok()) << first.error();
    EXPECT_EQ(first->ran, 24u);
    EXPECT_EQ(first->skipped, 0u);
    EXPECT_EQ(first->failed, 0u);
    auto second = run_campaign(*c, *jobs, opt);
    ASSERT_TRUE(second.ok()) << second.error();
    EXPECT_EQ(second->ran, 0u);
    EXPECT_EQ(second->skipped, 24u);
    // An interrupted job (no manifest) runs again; the others stay.
    fs::remove(dir_ + "/results/b__clean__fix_g__r1/manifest.json");
    auto third = run_campaign(*c, *jobs, opt);
    ASSERT_TRUE(third.ok()) << third.error();
    EXPECT_EQ(third->ran, 1u);
    EXPECT_EQ(third->skipped, 23u);
    auto rows = read_jobs_csv(dir_ + "/results/jobs.csv");
    ASSERT_TRUE(rows.ok()) << rows.error();
    ASSERT_EQ(rows->size(), 24u);
    std::size_t ran = 0;
    for (const auto& r : *rows) {
        ran += r.status == "ran" ? 1 : 0;
        EXPECT_EQ(r.outcome, "ok");
        // Skipped jobs keep the sleep measurement their first run recorded in job.json.
        EXPECT_TRUE(r.sleep_known) << r.id;
        EXPECT_LT(r.sleep_growth_s, 1.0);
    }
    EXPECT_EQ(ran, 1u);
    EXPECT_TRUE(fs::exists(dir_ + "/results/b__clean__fix_g__r1/replay.log"));

    // A failing job is counted, not fatal.
    write_file(opt.binary, "#!/bin/sh\nexit 3\n");
    fs::remove(dir_ + "/results/a__clean__online__r0/manifest.json");
    auto fourth = run_campaign(*c, *jobs, opt);
    ASSERT_TRUE(fourth.ok()) << fourth.error();
    EXPECT_EQ(fourth->failed, 1u);
    EXPECT_EQ(fourth->jobs[0].exit_code, 3);
}

TEST_F(StudyTest, SerialCampaignRefusesAHeldTimingLock) {
    const std::string lock = dir_ + "/timing.lock";
    auto c = parse_campaign(campaign_text("mode: serial\nlock: " + lock + "\n"), "t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok());
    // Another timing campaign holds it (a separate open file description conflicts even in the
    // same process).
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
    StudyRunOptions opt;
    opt.binary = fake_binary();
    opt.quiet = true;
    opt.lock_wait = false;
    auto held = run_campaign(*c, *jobs, opt);
    ASSERT_FALSE(held.ok());
    EXPECT_NE(held.error().find("timing lock " + lock + " is held"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir_ + "/results/a__clean__online__r0/manifest.json"));
    ::close(fd);
    auto free = run_campaign(*c, *jobs, opt);
    ASSERT_TRUE(free.ok()) << free.error();
    EXPECT_EQ(free->ran, 24u);
}

// Runtime audit on hand-made scans.csv files: the first 100 scans are left out, medians and
// shares come from the rest, and the pair's difference is B - A of the run medians.
TEST_F(StudyTest, RuntimeAuditSkipsWarmUpAndPairsSerialRuns) {
    std::string jobs =
        "id,sequence,modifier,layout,repeat,status,exit_code,wall_s,sleep_growth_s,outcome,dir\n";
    for (const char* layout : {"online", "fix_g"}) {
        const std::string id = std::string("s__clean__") + layout + "__r0";
        jobs += id + ",s,clean," + layout + ",0,ran,0,1.0,0.0,ok," + id + "\n";
        std::string csv = "stamp_s,status,core_ms,match_ms,jacobian_ms,algebra_ms\n";
        const double algebra = std::string(layout) == "online" ? 0.40 : 0.37;
        for (int k = 0; k < 151; ++k) {
            // Warm-up scans are slow (50 ms); a rejected scan carries no correction timing.
            const bool warm = k < 100;
            const char* status = k == 120 ? "rejected" : "corrected";
            const double core = warm ? 50.0 : 10.0 + 0.01 * (k - 100);
            char line[160];
            std::snprintf(line, sizeof(line), "%d.0,%s,%.4f,%.4f,0.2000,%.4f\n", k, status, core,
                          0.88 * core, algebra);
            csv += line;
        }
        write_file(dir_ + "/rt/" + id + "/scans.csv", csv);
    }
    write_file(dir_ + "/rt/jobs.csv", jobs);
    auto rt = runtime_audit(dir_ + "/rt");
    ASSERT_TRUE(rt.ok()) << rt.error();
    EXPECT_EQ(rt->layout_a, "online");
    EXPECT_EQ(rt->layout_b, "fix_g");
    ASSERT_EQ(rt->runs.size(), 2u);
    const RunTiming& a = rt->runs[0];
    EXPECT_EQ(a.scans, 50u);                      // rows 100..150 less the rejected one
    EXPECT_NEAR(a.core_ms_median, 10.255, 1e-9);  // median of 10.00..10.50 without 10.20
    EXPECT_NEAR(a.match_share, 0.88, 1e-4);
    EXPECT_NEAR(a.algebra_ms_median, 0.40, 1e-12);
    ASSERT_EQ(rt->pairs.size(), 1u);
    EXPECT_NEAR(rt->algebra_diff_median_ms, -0.03, 1e-9);
    EXPECT_NEAR(rt->algebra_diff_median_pct, -7.5, 1e-6);
    EXPECT_NEAR(rt->core_diff_median_ms, 0.0, 1e-12);
}

// Synthetic results: one paired set (seq s, clean, r0) under two layouts, written by hand.
class AdmissionTest : public StudyTest {
  protected:
    struct Fake {
        std::string layout = "online";
        std::string outcome = "ok";
        std::string binary_hash = "b1";
        int scan_events = 80;
        std::string sleep = "0.000100";
        std::string g0 = "[0, 0, -9.809]";
        std::string g_final = "[0, 0, -9.809]";
    };
    void make(const std::vector<Fake>& runs) {
        write_file(dir_ + "/cfg.yaml", "estimator:\n    gravity_mps2: 9.809\n");
        std::string csv =
            "id,sequence,modifier,layout,repeat,status,exit_code,wall_s,sleep_growth_s,outcome,"
            "dir\n";
        for (const auto& f : runs) {
            const std::string id = "s__clean__" + f.layout + "__r0";
            csv += id + ",s,clean," + f.layout + ",0,ran,0,1.0," + f.sleep + "," + f.outcome + "," +
                   id + "\n";
            std::string eval = f.outcome == "R" ? ""
                                                : ",\n\"eval\": {\"ate_rmse_m\": 0.5, "
                                                  "\"rmse_z_m\": 0.1}";
            write_file(dir_ + "/r/" + id + "/manifest.json",
                       "{\"binary_hash\": \"" + f.binary_hash + "\", \"config\": \"" + dir_ +
                           "/cfg.yaml\", \"config_hash\": \"c1\", \"input\": \"s.bag\", "
                           "\"input_hash\": \"i1\", \"layout\": \"" +
                           f.layout + "\", \"outcome\": \"" + f.outcome +
                           "\", \"counts\": {\"imu_events\": 1600, "
                           "\"scan_events\": " +
                           std::to_string(f.scan_events) + "}, \"init\": {\"gravity0_imu_mps2\": " +
                           f.g0 + "}, \"final_state\": {\"gravity_mps2\": " + f.g_final +
                           "}, \"modifiers\": []" + eval + "}\n");
        }
        write_file(dir_ + "/r/jobs.csv", csv);
    }
    const AdmissionCheck* find(const Admission& a, const std::string& name) {
        for (const auto& c : a.checks) {
            if (c.name == name) return &c;
        }
        return nullptr;
    }
    Admission admit(const std::vector<Fake>& runs) {
        make(runs);
        Campaign c;
        auto a = admit_campaign(c, dir_ + "/r");
        EXPECT_TRUE(a.ok()) << a.error();
        return a.ok() ? *a : Admission{};
    }
};

TEST_F(AdmissionTest, CleanPairIsAdmittedAndResetOutcomeIsKept) {
    Fake online;
    Fake fix_g;
    fix_g.layout = "fix_g";
    fix_g.outcome = "R";
    const Admission a = admit({online, fix_g});
    EXPECT_TRUE(a.admitted);
    for (const char* name : {"binary_hash", "config_hash", "frame_counts", "host_sleep",
                             "gravity_norm", "gravity0_direction"}) {
        ASSERT_NE(find(a, name), nullptr) << name;
        EXPECT_EQ(find(a, name)->status, "pass") << name << ": " << find(a, name)->detail;
    }
    // No scans.csv in the synthetic runs: nothing to audit the removed states on.
    EXPECT_EQ(find(a, "removed_states")->status, "not audited");
    ASSERT_EQ(a.runs.size(), 2u);
    EXPECT_EQ(a.runs[1].outcome, "R");
    EXPECT_TRUE(a.runs[1].admitted);  // a reset is a result, not an invalid run
    EXPECT_EQ(a.outcomes.at("R"), 1u);
    EXPECT_EQ(a.outcomes.at("ok"), 1u);
    const std::string json = admission_json(a);
    EXPECT_NE(json.find("\"R\": 1"), std::string::npos) << json;
}

TEST_F(AdmissionTest, HashMismatchFailsTheCampaign) {
    Fake a1, a2;
    a2.layout = "fix_g";
    a2.binary_hash = "b2";
    const Admission a = admit({a1, a2});
    EXPECT_FALSE(a.admitted);
    EXPECT_EQ(find(a, "binary_hash")->status, "fail");
    EXPECT_FALSE(a.runs[0].admitted);
    EXPECT_FALSE(a.runs[1].admitted);
}

TEST_F(AdmissionTest, FrameCountMismatchInAPairedSetFails) {
    Fake a1, a2;
    a2.layout = "fix_g";
    a2.scan_events = 79;
    const Admission a = admit({a1, a2});
    EXPECT_FALSE(a.admitted);
    EXPECT_EQ(find(a, "frame_counts")->status, "fail");
    EXPECT_NE(find(a, "frame_counts")->detail.find("s/clean/r0"), std::string::npos);
}

TEST_F(AdmissionTest, HostSleepOverTheLimitIsDetected) {
    Fake a1, a2;
    a2.layout = "fix_g";
    a2.sleep = "1.500000";  // the host slept 1.5 s during this job
    const Admission a = admit({a1, a2});
    EXPECT_FALSE(a.admitted);
    EXPECT_EQ(find(a, "host_sleep")->status, "fail");
    EXPECT_TRUE(a.runs[0].admitted);
    EXPECT_FALSE(a.runs[1].admitted);
    EXPECT_NE(a.runs[1].reasons[0].find("host slept 1.500 s"), std::string::npos);
}

TEST_F(AdmissionTest, GravityNormAndInitialDirectionAreAudited) {
    Fake a1, a2;
    a2.layout = "fix_g";
    a2.g_final = "[0, 0, -9.8115]";      // 2.5e-3 off the configured 9.809
    a2.g0 = "[0.0342367, 0, -9.80894]";  // tilted by 0.2 deg
    const Admission a = admit({a1, a2});
    EXPECT_EQ(find(a, "gravity_norm")->status, "fail");
    EXPECT_EQ(find(a, "gravity0_direction")->status, "fail");
    EXPECT_NE(find(a, "gravity0_direction")->detail.find("0.200 deg"), std::string::npos)
        << find(a, "gravity0_direction")->detail;
}

// The real thing: 2 layouts x 1 simulated 8 s sequence through `plumb replay` subprocesses with
// 2 workers, admission, runtime audit and report.
TEST_F(StudyTest, TinyRealCampaignEndToEnd) {
    const std::string plumb = std::string(PLUMB_BINARY_DIR) + "/bench/plumb";
    if (!fs::exists(plumb)) GTEST_SKIP() << plumb << " is not built (cmake --build --target plumb)";
    auto simulated = simulate_to_bag(sim::test::hall_walk_spec(8.0, 1), dir_ + "/hall.bag");
    ASSERT_TRUE(simulated.ok()) << simulated.error();
    const std::string text = "name: tiny\noutput: " + dir_ +
                             "/results\nsequences:\n  - {name: hall"
                             ", bag: " +
                             dir_ + "/hall.bag, gt: " + dir_ +
                             "/hall.gt.tum, config: " + PLUMB_SOURCE_DIR +
                             "/config/vlp16.yaml}\nlayouts: [online, fix_g]\n"
                             "workers: 2\n";
    write_file(dir_ + "/tiny.yaml", text);
    auto c = load_campaign(dir_ + "/tiny.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok()) << jobs.error();
    StudyRunOptions opt;
    opt.binary = plumb;
    opt.quiet = true;
    const auto t0 = std::chrono::steady_clock::now();
    auto run = run_campaign(*c, *jobs, opt);
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(run.ok()) << run.error();
    EXPECT_EQ(run->ran, 2u) << slurp(dir_ + "/results/hall__clean__online__r0/replay.log");
    EXPECT_EQ(run->failed, 0u);
    std::printf("tiny campaign: 2 jobs with 2 workers in %.2f s\n", wall_s);

    auto adm = admit_campaign(*c, c->output);
    ASSERT_TRUE(adm.ok()) << adm.error();
    EXPECT_TRUE(adm->admitted) << admission_json(*adm);
    for (const auto& ch : adm->checks) {
        EXPECT_EQ(ch.status, "pass") << ch.name << ": " << ch.detail;
    }
    ASSERT_EQ(adm->runs.size(), 2u);
    for (const auto& r : adm->runs) {
        EXPECT_EQ(r.outcome, "ok") << r.id;
        ASSERT_TRUE(r.has_eval) << r.id;
        EXPECT_GT(r.ate_rmse_m, 0.0);
        EXPECT_LT(r.ate_rmse_m, 0.5) << r.id;  // a few cm on 7 m of walk in a hall
    }
    // Same stream, same start: the paired runs initialised gravity identically.
    auto m0 = parse_json(slurp(dir_ + "/results/hall__clean__online__r0/manifest.json"));
    auto m1 = parse_json(slurp(dir_ + "/results/hall__clean__fix_g__r0/manifest.json"));
    ASSERT_TRUE(m0.ok() && m1.ok());
    EXPECT_EQ(m0->find("counts")->find("scan_events")->number,
              m1->find("counts")->find("scan_events")->number);

    ReportOptions ro;
    ro.script = std::string(PLUMB_SOURCE_DIR) + "/bench/scripts/report.py";
    auto rep = write_report(c->output, ro);
    ASSERT_TRUE(rep.ok()) << rep.error();
    const std::string md = slurp(rep->markdown_path);
    EXPECT_NE(md.find("## Admission: admitted"), std::string::npos) << md;
    EXPECT_NE(md.find("| online | 1 | 1 | 0 | 0 | 0 | 0 |"), std::string::npos) << md;
    EXPECT_NE(md.find("| fix_g | ATE | 5% | 1 |"), std::string::npos) << md;
    const std::string ratios = slurp(c->output + "/report/ate_ratios.csv");
    EXPECT_NE(ratios.find("clean,fix_g,hall,"), std::string::npos) << ratios;
    // One sequence: no CI to draw (effects.png) and no timing (runtime_shares.png).
    std::vector<std::string> plots;
    for (const auto& p : rep->plots) plots.push_back(fs::path(p).filename().string());
    EXPECT_EQ(plots,
              (std::vector<std::string>{"ape_clean.png", "ate_ratios.png", "gravity_clean.png"}));
    EXPECT_TRUE(rep->plot_message.empty()) << rep->plot_message;
    // Without site packages Debian's python has no matplotlib: a message, tables still written.
    ro.python = std::string(PLUMB_PYTHON) + " -S";
    ro.out_dir = c->output + "/report_nompl";
    auto bare = write_report(c->output, ro);
    ASSERT_TRUE(bare.ok()) << bare.error();
    EXPECT_NE(bare->plot_message.find("matplotlib is missing"), std::string::npos)
        << bare->plot_message;
    EXPECT_NE(slurp(bare->markdown_path).find("| fix_g | ATE | 5% | 1 |"), std::string::npos);
    // 80 scans: fewer than the 100 the runtime audit skips, so it says so rather than guessing.
    auto rt = runtime_audit(c->output);
    ASSERT_TRUE(rt.ok()) << rt.error();
    EXPECT_TRUE(rt->runs.empty());
    ASSERT_EQ(rt->skipped.size(), 2u);
    EXPECT_NE(rt->skipped[0].find("no corrected scans after the first 100"), std::string::npos);
}

}  // namespace
}  // namespace plumb::bench
