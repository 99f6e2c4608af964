// The Slurm path without Slurm: the plan's absolute paths, the sbatch scripts (array and serial),
// job index lists, the array task (job.json, per-attempt logs, first error lines, the timing
// lock), gather into jobs.csv and what a resubmission would run. slurm_cluster_test.sh runs the
// same against real slurmctld and slurmd.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "plumb/bench/csv.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/bench/study.hpp"
#include "support/bench_files.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::write_file;

class StudySlurmTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = test::fresh_temp_dir("plumb_study_slurm_" + std::string(info->name()));
        old_cwd_ = fs::current_path();
        fs::current_path(dir_);  // the campaign's relative paths are from here
        write_file(dir_ + "/a.bag", "x");
        write_file(dir_ + "/b.bag", "x");
        write_file(dir_ + "/a.gt.tum", "x");
        write_file(dir_ + "/c.yaml", "x");
        for (const char* v : {"SLURM_ARRAY_JOB_ID", "SLURM_ARRAY_TASK_ID", "SLURM_JOB_ID",
                              "SLURM_RESTART_COUNT", "SLURMD_NODENAME"}) {
            ::unsetenv(v);
        }
    }
    void TearDown() override {
        fs::current_path(old_cwd_);
        if (!HasFailure()) test::remove_dir(dir_);
    }

    // Relative paths throughout: 2 sequences x 2 layouts = 4 jobs.
    static std::string campaign_text(const std::string& extra = "") {
        return "name: t\noutput: results\nsequences:\n"
               "  - {name: a, bag: a.bag, gt: a.gt.tum, config: c.yaml}\n"
               "  - {name: b, bag: b.bag, config: c.yaml}\n"
               "layouts: [online, fix_g]\nworkers: 2\n" +
               extra;
    }

    StudyPlan plan(const std::string& extra = "", const SlurmOptions& o = {}) {
        write_file(dir_ + "/t.yaml", campaign_text(extra));
        auto c = load_campaign("t.yaml");
        EXPECT_TRUE(c.ok()) << c.error();
        auto jobs = expand_campaign(*c);
        EXPECT_TRUE(jobs.ok()) << jobs.error();
        auto p = make_study_plan(*c, *jobs, fake_binary(), o);
        EXPECT_TRUE(p.ok()) << p.error();
        return *p;
    }

    // A stand-in for `plumb replay`: a manifest into --out, unless --out names b's online job
    // and the file FAIL exists, then an error line and exit 3. Sleeps SLEEP_S first if set.
    std::string fake_binary() const {
        const std::string path = dir_ + "/fake_replay.sh";
        write_file(path,
                   "#!/bin/sh\n"
                   "out=''\n"
                   "while [ $# -gt 0 ]; do [ \"$1\" = --out ] && out=$2; shift; done\n"
                   "[ -n \"$SLEEP_S\" ] && sleep \"$SLEEP_S\"\n"
                   "echo progress line\n"
                   "case $out in *b__clean__online*) if [ -f " +
                       dir_ +
                       "/FAIL ]; then echo 'plumb replay: error: cannot read bag' >&2; "
                       "echo later line; exit 3; fi;; esac\n"
                       "mkdir -p \"$out\"\n"
                       "echo '{\"layout\": \"online\", \"outcome\": \"ok\"}' > "
                       "\"$out/manifest.json\"\n");
        fs::permissions(path, fs::perms::owner_all);
        return path;
    }

    std::string dir_;
    fs::path old_cwd_;
};

TEST_F(StudySlurmTest, PlanHoldsAbsolutePathsAndReadsBack) {
    const StudyPlan p = plan();
    ASSERT_EQ(p.jobs.size(), 4u);
    EXPECT_EQ(p.root, dir_);
    EXPECT_EQ(p.results, dir_ + "/results");
    const StudyJob& j = p.jobs[0];  // a, online
    EXPECT_EQ(j.id, "a__clean__online__r0");
    const std::vector<std::string> want = {
        "replay",        dir_ + "/a.bag", "--config",        dir_ + "/c.yaml",
        "--layout",      "online",        "--out",           dir_ + "/results/a__clean__online__r0",
        "--no-progress", "--gt",          dir_ + "/a.gt.tum"};
    EXPECT_EQ(j.args, want);
    EXPECT_EQ(p.jobs[1].args[1], dir_ + "/b.bag");

    ASSERT_TRUE(write_study_plan(p).ok());
    EXPECT_TRUE(fs::is_directory(dir_ + "/results/slurm"));  // the log folder, before sbatch
    EXPECT_EQ(slurp(dir_ + "/results/campaign.yaml"), campaign_text());
    auto back = read_study_plan(dir_ + "/results");
    ASSERT_TRUE(back.ok()) << back.error();
    ASSERT_EQ(back->jobs.size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(back->jobs[i].id, p.jobs[i].id);
        EXPECT_EQ(back->jobs[i].index, i);
        EXPECT_EQ(back->jobs[i].args, p.jobs[i].args);
        EXPECT_EQ(back->jobs[i].out_dir, p.jobs[i].out_dir);
        EXPECT_EQ(back->jobs[i].sequence.gt, p.jobs[i].sequence.gt);
    }
    EXPECT_EQ(back->binary, p.binary);
    EXPECT_FALSE(back->serial);

    auto none = read_study_plan(dir_ + "/nothing");
    ASSERT_FALSE(none.ok());
    EXPECT_NE(none.error().find("--slurm"), std::string::npos) << none.error();
}

TEST_F(StudySlurmTest, ArrayScriptHasChdirLogsThrottleAndOptions) {
    SlurmOptions o;
    o.partition = "cpu";
    o.account = "lab";
    o.time = "30:00";
    o.mem = "2G";
    o.workers = 3;
    const StudyPlan p = plan("", o);
    const std::string s = slurm_script(p, {0, 1, 3});
    EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
    EXPECT_NE(s.find("#SBATCH --chdir=" + dir_ + "\n"), std::string::npos) << s;
    EXPECT_NE(s.find("#SBATCH --array=0-1,3%3\n"), std::string::npos) << s;
    EXPECT_NE(s.find("#SBATCH --output=" + dir_ + "/results/slurm/%A_%a.log\n"), std::string::npos);
    EXPECT_NE(s.find("#SBATCH --cpus-per-task=1\n"), std::string::npos);
    EXPECT_NE(s.find("#SBATCH --partition=cpu\n"), std::string::npos);
    EXPECT_NE(s.find("#SBATCH --account=lab\n"), std::string::npos);
    EXPECT_NE(s.find("#SBATCH --time=30:00\n"), std::string::npos);
    EXPECT_NE(s.find("#SBATCH --mem=2G\n"), std::string::npos);
    EXPECT_NE(
        s.find("exec " + p.binary + " study task " + dir_ + "/results \"$SLURM_ARRAY_TASK_ID\"\n"),
        std::string::npos)
        << s;
    EXPECT_EQ(s.find("--exclusive"), std::string::npos);
    // Without --workers the campaign's own throttle.
    const std::string d = slurm_script(plan(), {0, 1, 2, 3});
    EXPECT_NE(d.find("#SBATCH --array=0-3%2\n"), std::string::npos) << d;
    EXPECT_EQ(d.find("--partition"), std::string::npos);
}

TEST_F(StudySlurmTest, SerialScriptIsOneExclusiveNodeRunningTheJobsInOrder) {
    const StudyPlan p = plan("mode: serial\n");
    EXPECT_TRUE(p.serial);
    const std::string s = slurm_script(p, {0, 1, 2, 3});
    EXPECT_EQ(s.find("--array"), std::string::npos) << s;
    EXPECT_NE(s.find("#SBATCH --nodes=1\n#SBATCH --ntasks=1\n#SBATCH --exclusive\n"),
              std::string::npos)
        << s;
    EXPECT_NE(s.find("#SBATCH --output=" + dir_ + "/results/slurm/%j.log\n"), std::string::npos);
    EXPECT_NE(s.find(" study task " + dir_ + "/results 0-3\n"), std::string::npos) << s;
}

TEST_F(StudySlurmTest, PathsWithSpacesAreRefusedForSbatchLines) {
    write_file(dir_ + "/t.yaml",
               "name: t\noutput: 'my results'\nsequences:\n"
               "  - {name: a, bag: a.bag, config: c.yaml}\nlayouts: [online]\n");
    auto c = load_campaign("t.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    auto jobs = expand_campaign(*c);
    ASSERT_TRUE(jobs.ok());
    auto p = make_study_plan(*c, *jobs, "/bin/true", {});
    ASSERT_FALSE(p.ok());
    EXPECT_NE(p.error().find("my results' holds spaces"), std::string::npos) << p.error();
}

TEST_F(StudySlurmTest, IndexRangesRoundTripAndRejectNonsense) {
    EXPECT_EQ(index_ranges({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
    EXPECT_EQ(index_ranges({4}), "4");
    auto back = parse_index_ranges("0-2,5,7-8", 9);
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(*back, (std::vector<std::size_t>{0, 1, 2, 5, 7, 8}));
    for (const char* bad : {"", "3-1", "9", "a", "2,1", "1,1", "-2", "1-"}) {
        EXPECT_FALSE(parse_index_ranges(bad, 9).ok()) << "'" << bad << "'";
    }
}

// The array task: a failing job keeps its log and first error line; gather writes jobs.csv and
// leaves the reason in the admission; the next attempt logs beside the first and completes it.
TEST_F(StudySlurmTest, TaskRecordsAttemptsAndGatherFeedsTheAdmission) {
    const StudyPlan p = plan();
    ASSERT_TRUE(write_study_plan(p).ok());
    write_file(dir_ + "/FAIL", "");
    ::setenv("SLURM_ARRAY_JOB_ID", "41", 1);
    ::setenv("SLURM_ARRAY_TASK_ID", "1", 1);
    ::setenv("SLURMD_NODENAME", "node7", 1);
    auto run = run_study_tasks(p, {0, 1, 2, 3}, /*quiet=*/true);
    ASSERT_TRUE(run.ok()) << run.error();
    EXPECT_EQ(run->ran, 3u);
    EXPECT_EQ(run->failed, 1u);
    const std::string b = dir_ + "/results/b__clean__online__r0";
    auto job = parse_json(slurp(b + "/job.json"));
    ASSERT_TRUE(job.ok()) << job.error();
    EXPECT_EQ(job->find("status")->string, "failed");
    EXPECT_EQ(job->find("exit_code")->number, 3);
    EXPECT_EQ(job->find("host")->string, "node7");
    EXPECT_EQ(job->find("attempt")->string, "slurm-41_1");
    EXPECT_EQ(job->find("first_error")->string, "plumb replay: error: cannot read bag");
    EXPECT_EQ(job->find("pid"), nullptr);  // only while running
    EXPECT_TRUE(fs::exists(b + "/replay.slurm-41_1.log"));
    EXPECT_EQ(unfinished_jobs(p), (std::vector<std::size_t>{1}));

    auto g = gather_study(p);
    ASSERT_TRUE(g.ok()) << g.error();
    EXPECT_EQ(g->done, 3u);
    EXPECT_EQ(g->failed, 1u);
    EXPECT_EQ(g->missing, 0u);
    auto rows = read_jobs_csv(dir_ + "/results/jobs.csv");
    ASSERT_TRUE(rows.ok()) << rows.error();
    ASSERT_EQ(rows->size(), 4u);
    EXPECT_EQ((*rows)[0].status, "ran");
    EXPECT_EQ((*rows)[1].status, "failed");
    EXPECT_EQ((*rows)[1].exit_code, 3);
    EXPECT_EQ((*rows)[0].outcome, "ok");
    EXPECT_TRUE((*rows)[0].sleep_known);
    auto adm = admit_campaign(Campaign{}, dir_ + "/results");
    ASSERT_TRUE(adm.ok()) << adm.error();
    ASSERT_EQ(adm->runs.size(), 4u);
    ASSERT_FALSE(adm->runs[1].reasons.empty());
    EXPECT_EQ(adm->runs[1].reasons[0],
              "no manifest (job failed: plumb replay: error: cannot read bag)");
    auto rt = runtime_audit(dir_ + "/results");
    ASSERT_TRUE(rt.ok()) << rt.error();
    EXPECT_EQ(rt->hosts, (std::vector<std::string>{"node7"}));

    // The second attempt: a new log beside the first, and the job done.
    fs::remove(dir_ + "/FAIL");
    ::setenv("SLURM_ARRAY_JOB_ID", "42", 1);
    auto again = run_study_tasks(p, unfinished_jobs(p), /*quiet=*/true);
    ASSERT_TRUE(again.ok()) << again.error();
    EXPECT_EQ(again->ran, 1u);
    EXPECT_TRUE(fs::exists(b + "/replay.slurm-41_1.log"));
    EXPECT_TRUE(fs::exists(b + "/replay.slurm-42_1.log"));
    EXPECT_NE(slurp(b + "/replay.slurm-41_1.log").find("error: cannot read bag"),
              std::string::npos);
    EXPECT_TRUE(unfinished_jobs(p).empty());
    // Done jobs are skipped, not re-run.
    auto third = run_study_tasks(p, {0, 1}, /*quiet=*/true);
    ASSERT_TRUE(third.ok());
    EXPECT_EQ(third->skipped, 2u);
    EXPECT_EQ(third->ran, 0u);
    g = gather_study(p);
    ASSERT_TRUE(g.ok());
    EXPECT_EQ(g->done, 4u);
    rows = read_jobs_csv(dir_ + "/results/jobs.csv");
    ASSERT_TRUE(rows.ok());
    EXPECT_EQ((*rows)[1].status, "ran");
}

// A task that died with its job (scancel, node lost) leaves "running": gather calls it failed
// with the array log's error line, and a job never started is missing.
TEST_F(StudySlurmTest, GatherExplainsInterruptedAndNeverStartedJobs) {
    const StudyPlan p = plan();
    ASSERT_TRUE(write_study_plan(p).ok());
    const StudyJob& j = p.jobs[2];
    write_file(j.out_dir + "/job.json",
               "{\"id\": \"" + j.id +
                   "\", \"status\": \"running\", \"host\": \"node3\", \"attempt\": "
                   "\"slurm-9_2\", \"pid\": 1234}\n");
    write_file(dir_ + "/results/slurm/9_2.log",
               "a__clean__fix_g__r0: running on node3\n"
               "slurmstepd: error: *** JOB 11 ON node3 CANCELLED AT 2026-01-01T00:00:00 ***\n");
    auto g = gather_study(p);
    ASSERT_TRUE(g.ok()) << g.error();
    EXPECT_EQ(g->done, 0u);
    EXPECT_EQ(g->failed, 1u);
    EXPECT_EQ(g->missing, 3u);
    EXPECT_EQ(g->jobs[2].status, "failed");
    EXPECT_EQ(g->jobs[2].first_error,
              "interrupted while running on node3: slurmstepd: error: *** JOB 11 ON node3 "
              "CANCELLED AT 2026-01-01T00:00:00 ***");
    EXPECT_EQ(g->jobs[0].status, "missing");
    auto adm = admit_campaign(Campaign{}, dir_ + "/results");
    ASSERT_TRUE(adm.ok()) << adm.error();
    EXPECT_NE(adm->runs[2].reasons[0].find("(job failed: interrupted while running on node3"),
              std::string::npos)
        << adm->runs[2].reasons[0];
    EXPECT_EQ(adm->runs[0].reasons[0], "no manifest (job missing)");
}

// A serial plan's task waits for the timing lock before any replay starts.
TEST_F(StudySlurmTest, SerialTaskWaitsForTheTimingLock) {
    const std::string lock = dir_ + "/timing.lock";
    const StudyPlan p = plan("mode: serial\nlock: " + lock + "\n");
    ASSERT_TRUE(write_study_plan(p).ok());
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::flock(fd, LOCK_EX), 0);
    io::Expected<StudyTaskSummary> run = io::Error{"not run"};
    std::thread task([&] { run = run_study_tasks(p, {0, 1, 2, 3}, /*quiet=*/true); });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    EXPECT_FALSE(fs::exists(p.jobs[0].out_dir + "/job.json")) << "a job ran under a held lock";
    ::close(fd);  // releases the lock
    task.join();
    ASSERT_TRUE(run.ok()) << run.error();
    EXPECT_EQ(run->ran, 4u);
}

TEST_F(StudySlurmTest, AtomicWriteReplacesWholeFilesAndLeavesNoTemporaries) {
    const std::string path = dir_ + "/m.json";
    write_file(path, "old old old");
    ASSERT_TRUE(write_text_atomic(path, "new"));
    EXPECT_EQ(slurp(path), "new");
    EXPECT_FALSE(write_text_atomic(dir_ + "/no/such/dir/m.json", "x"));
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir_)) {
        files += 1;
        EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
    }
    EXPECT_GT(files, 1u);
}

}  // namespace
}  // namespace plumb::bench
