// Campaigns on Slurm: the plan in RESULTS/plan.json, the sbatch script, the array task that runs
// jobs on a node, and gathering the tasks' records into jobs.csv (DESIGN.md §6).
#include "plumb/bench/study/slurm.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "job_process.hpp"
#include "plumb/bench/csv.hpp"
#include "plumb/bench/json.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

std::string absolute_path(const std::string& p) {
    if (p.empty()) return p;
    return fs::absolute(fs::path(p)).lexically_normal().string();
}

// #SBATCH lines are split on whitespace by sbatch, so their paths must not hold any.
bool sbatch_safe(const std::string& s) {
    for (const char c : s) {
        if (c == ' ' || c == '\t' || c == '\n' || c == '\'' || c == '"' || c == '\\') return false;
    }
    return true;
}

std::string str_of(const JsonValue* v) { return v != nullptr && v->is_string() ? v->string : ""; }
double num_of(const JsonValue* v, double fallback = 0.0) {
    return v != nullptr && v->is_number() ? v->number : fallback;
}

std::string plan_json(const StudyPlan& p) {
    JsonWriter j(2);
    j.begin_object();
    j.field("campaign", p.campaign);
    j.field("origin", p.origin);
    j.field("mode", p.serial ? "serial" : "parallel");
    j.field("lock", p.lock_path);
    j.field("workers", p.workers);
    j.field("binary", p.binary);
    j.field("root", p.root);
    j.field("results", p.results);
    j.key("slurm").begin_object();
    j.field("partition", p.slurm.partition);
    j.field("account", p.slurm.account);
    j.field("time", p.slurm.time);
    j.field("mem", p.slurm.mem);
    j.field("cpus_per_task", p.slurm.cpus_per_task);
    j.field("workers", p.slurm.workers);
    j.end_object();
    j.key("jobs").begin_array();
    for (const auto& job : p.jobs) {
        j.begin_object();
        j.field("index", job.index);
        j.field("id", job.id);
        j.field("sequence", job.sequence.name);
        j.field("bag", job.sequence.bag);
        j.field("gt", job.sequence.gt);
        j.field("config", job.sequence.config);
        j.field("modifier", job.modifier);
        j.field("layout", job.layout);
        j.field("repeat", job.repeat);
        j.field("out_dir", job.out_dir);
        j.key("args").begin_array();
        for (const auto& a : job.args) j.value(a);
        j.end_array();
        j.end_object();
    }
    j.end_array();
    j.end_object();
    return j.str();
}

// "slurm-<array job>_<task>" or "slurm-<job>" under Slurm (".r<N>" after a requeue), else
// "local-<pid>": names the attempt's log, so no attempt overwrites another's.
std::string attempt_tag() {
    const char* array_job = std::getenv("SLURM_ARRAY_JOB_ID");
    const char* array_task = std::getenv("SLURM_ARRAY_TASK_ID");
    const char* job = std::getenv("SLURM_JOB_ID");
    std::string tag;
    if (array_job != nullptr && array_task != nullptr) {
        tag = std::string("slurm-") + array_job + "_" + array_task;
    } else if (job != nullptr) {
        tag = std::string("slurm-") + job;
    } else {
        tag = "local-" + std::to_string(::getpid());
    }
    const char* restarts = std::getenv("SLURM_RESTART_COUNT");
    if (restarts != nullptr && std::atoi(restarts) > 0) tag += std::string(".r") + restarts;
    return tag;
}

// The array's own log of an attempt (#SBATCH --output): RESULTS/slurm/<A>_<a>.log or <J>.log.
std::string slurm_log_of(const StudyPlan& plan, const std::string& attempt) {
    if (attempt.rfind("slurm-", 0) != 0) return "";
    std::string name = attempt.substr(6);
    name = name.substr(0, name.find(".r"));
    return (fs::path(plan.results) / "slurm" / (name + ".log")).string();
}

volatile std::sig_atomic_t g_terminated = 0;
extern "C" void on_sigterm(int) { g_terminated = 1; }

}  // namespace

io::Expected<StudyPlan> make_study_plan(const Campaign& campaign, const std::vector<StudyJob>& jobs,
                                        const std::string& binary, const SlurmOptions& slurm) {
    StudyPlan p;
    p.campaign = campaign.name;
    p.origin = absolute_path(campaign.path);
    p.serial = campaign.mode == StudyMode::kSerial;
    p.lock_path = campaign.lock_path;
    p.workers = campaign.workers;
    p.binary = absolute_path(binary);
    p.root = fs::current_path().lexically_normal().string();
    p.results = absolute_path(campaign.output);
    p.slurm = slurm;
    for (const std::string* path : {&p.root, &p.results}) {
        if (!sbatch_safe(*path)) {
            return io::Error{"'" + *path +
                             "' holds spaces or quotes, which #SBATCH lines cannot carry"};
        }
    }
    for (const StudyJob& in : jobs) {
        StudyJob j = in;
        j.sequence.bag = absolute_path(j.sequence.bag);
        j.sequence.config = absolute_path(j.sequence.config);
        j.sequence.gt = absolute_path(j.sequence.gt);
        j.out_dir = absolute_path(j.out_dir);
        // The runner's own flags, as expand_campaign lays them out; the modifiers' follow.
        for (std::size_t k = 0; k + 1 < j.args.size(); ++k) {
            const std::string& flag = j.args[k];
            if (flag == "--config") j.args[k + 1] = j.sequence.config;
            if (flag == "--out") j.args[k + 1] = j.out_dir;
            if (flag == "--gt") j.args[k + 1] = j.sequence.gt;
        }
        if (j.args.size() > 1 && j.args[0] == "replay") j.args[1] = j.sequence.bag;
        p.jobs.push_back(std::move(j));
    }
    return p;
}

io::Status write_study_plan(const StudyPlan& plan) {
    std::error_code ec;
    const fs::path results(plan.results);
    fs::create_directories(results / "slurm", ec);
    if (ec) return io::Error{"cannot create " + (results / "slurm").string() + ": " + ec.message()};
    if (!plan.origin.empty() && fs::is_regular_file(plan.origin, ec) &&
        !fs::equivalent(plan.origin, results / "campaign.yaml", ec)) {
        // The report reads the layouts, modifiers and contrasts from this copy.
        std::string text;
        if (!read_text(plan.origin, &text) ||
            !write_text_atomic((results / "campaign.yaml").string(), text)) {
            return io::Error{"cannot copy the campaign into " + plan.results};
        }
    }
    const std::string path = (results / "plan.json").string();
    if (!write_text_atomic(path, plan_json(plan))) return io::Error{"cannot write " + path};
    return io::Ok{};
}

io::Expected<StudyPlan> read_study_plan(const std::string& results_dir) {
    const std::string path = (fs::path(results_dir) / "plan.json").string();
    std::string text;
    if (!read_text(path, &text)) {
        return io::Error{"cannot open " + path +
                         " (written by plumb study CAMPAIGN --slurm OUT.sh; a local run has none)"};
    }
    auto json = parse_json(text);
    if (!json) return io::Error{path + ": " + json.error()};
    if (!json->is_object()) return io::Error{path + ": not an object"};
    StudyPlan p;
    p.campaign = str_of(json->find("campaign"));
    p.origin = str_of(json->find("origin"));
    p.serial = str_of(json->find("mode")) == "serial";
    p.lock_path = str_of(json->find("lock"));
    p.workers = static_cast<int>(num_of(json->find("workers"), 1));
    p.binary = str_of(json->find("binary"));
    p.root = str_of(json->find("root"));
    p.results = str_of(json->find("results"));
    if (const JsonValue* s = json->find("slurm"); s != nullptr && s->is_object()) {
        p.slurm.partition = str_of(s->find("partition"));
        p.slurm.account = str_of(s->find("account"));
        p.slurm.time = str_of(s->find("time"));
        p.slurm.mem = str_of(s->find("mem"));
        p.slurm.cpus_per_task = static_cast<int>(num_of(s->find("cpus_per_task")));
        p.slurm.workers = static_cast<int>(num_of(s->find("workers")));
    }
    const JsonValue* jobs = json->find("jobs");
    if (p.binary.empty() || p.results.empty() || jobs == nullptr || !jobs->is_array()) {
        return io::Error{path + ": needs binary, results and jobs"};
    }
    for (const auto& v : jobs->array) {
        StudyJob j;
        j.index = static_cast<std::size_t>(num_of(v.find("index"), -1));
        j.id = str_of(v.find("id"));
        j.sequence.name = str_of(v.find("sequence"));
        j.sequence.bag = str_of(v.find("bag"));
        j.sequence.gt = str_of(v.find("gt"));
        j.sequence.config = str_of(v.find("config"));
        j.modifier = str_of(v.find("modifier"));
        j.layout = str_of(v.find("layout"));
        j.repeat = static_cast<int>(num_of(v.find("repeat")));
        j.out_dir = str_of(v.find("out_dir"));
        if (const JsonValue* a = v.find("args"); a != nullptr && a->is_array()) {
            for (const auto& s : a->array) j.args.push_back(s.string);
        }
        if (j.index != p.jobs.size() || j.id.empty() || j.out_dir.empty() || j.args.empty()) {
            return io::Error{path + ": job " + std::to_string(p.jobs.size()) +
                             " is incomplete or out of order"};
        }
        p.jobs.push_back(std::move(j));
    }
    return p;
}

std::vector<std::size_t> unfinished_jobs(const StudyPlan& plan) {
    std::vector<std::size_t> out;
    for (const auto& j : plan.jobs) {
        const std::string outcome = detail::manifest_outcome(j.out_dir);
        if (outcome.empty() || outcome == "unreadable") out.push_back(j.index);
    }
    return out;
}

std::string index_ranges(const std::vector<std::size_t>& indices) {
    std::string s;
    for (std::size_t k = 0; k < indices.size();) {
        std::size_t e = k;
        while (e + 1 < indices.size() && indices[e + 1] == indices[e] + 1) ++e;
        if (!s.empty()) s += ",";
        s += std::to_string(indices[k]);
        if (e > k) s += "-" + std::to_string(indices[e]);
        k = e + 1;
    }
    return s;
}

io::Expected<std::vector<std::size_t>> parse_index_ranges(const std::string& text,
                                                          std::size_t count) {
    std::vector<std::size_t> out;
    std::istringstream in(text);
    std::string part;
    auto number = [&](const std::string& s, std::size_t* v) {
        if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) return false;
        *v = static_cast<std::size_t>(std::strtoull(s.c_str(), nullptr, 10));
        return *v < count;
    };
    while (std::getline(in, part, ',')) {
        const auto dash = part.find('-');
        std::size_t lo = 0, hi = 0;
        const bool ok = dash == std::string::npos
                            ? number(part, &lo) && number(part, &hi)
                            : number(part.substr(0, dash), &lo) &&
                                  number(part.substr(dash + 1), &hi) && lo <= hi;
        if (!ok) {
            return io::Error{"job indices '" + text + "': expected N, N-M, ... below " +
                             std::to_string(count)};
        }
        for (std::size_t i = lo; i <= hi; ++i) {
            if (!out.empty() && i <= out.back()) {
                return io::Error{"job indices '" + text + "' must increase"};
            }
            out.push_back(i);
        }
    }
    if (out.empty()) return io::Error{"no job indices in '" + text + "'"};
    return out;
}

std::string slurm_script(const StudyPlan& plan, const std::vector<std::size_t>& indices) {
    const std::string ranges = index_ranges(indices);
    const int workers = std::max(1, plan.slurm.workers > 0 ? plan.slurm.workers : plan.workers);
    const std::string logs = (fs::path(plan.results) / "slurm").string();
    std::ostringstream s;
    s << "#!/bin/bash\n"
      << "# plumb study " << plan.campaign << ": " << indices.size() << " of " << plan.jobs.size()
      << " jobs (" << ranges << ")"
      << (plan.serial ? ", one exclusive node, in order, under the timing lock"
                      : ", one array task each")
      << ".\n# Written by plumb study --slurm; every path is absolute, so submit from anywhere:"
      << " sbatch THIS.sh\n"
      << "#SBATCH --job-name=plumb-" << plan.campaign << "\n"
      << "#SBATCH --chdir=" << plan.root << "\n";
    if (plan.serial) {
        // Timing: the pairs run back to back on one node nobody else uses.
        s << "#SBATCH --nodes=1\n#SBATCH --ntasks=1\n#SBATCH --exclusive\n"
          << "#SBATCH --output=" << logs << "/%j.log\n";
        if (plan.slurm.cpus_per_task > 0) {
            s << "#SBATCH --cpus-per-task=" << plan.slurm.cpus_per_task << "\n";
        }
    } else {
        s << "#SBATCH --array=" << ranges << "%" << workers << "\n"
          << "#SBATCH --output=" << logs << "/%A_%a.log\n"
          << "#SBATCH --cpus-per-task="
          << (plan.slurm.cpus_per_task > 0 ? plan.slurm.cpus_per_task : 1) << "\n";
    }
    if (!plan.slurm.partition.empty()) s << "#SBATCH --partition=" << plan.slurm.partition << "\n";
    if (!plan.slurm.account.empty()) s << "#SBATCH --account=" << plan.slurm.account << "\n";
    if (!plan.slurm.time.empty()) s << "#SBATCH --time=" << plan.slurm.time << "\n";
    if (!plan.slurm.mem.empty()) s << "#SBATCH --mem=" << plan.slurm.mem << "\n";
    // The task's exit status is the array task's: non-zero when a job failed.
    s << "exec " << shell_quote(plan.binary) << " study task " << shell_quote(plan.results) << " "
      << (plan.serial ? ranges : std::string("\"$SLURM_ARRAY_TASK_ID\"")) << "\n";
    return s.str();
}

io::Expected<StudyTaskSummary> run_study_tasks(const StudyPlan& plan,
                                               const std::vector<std::size_t>& indices,
                                               bool quiet) {
    StudyTaskSummary summary;
    detail::TimingLock lock;
    if (plan.serial) {
        auto st = lock.acquire(plan.lock_path, /*wait=*/true, quiet);
        if (!st) return io::Error{st.error()};
    }
    // scancel, a time limit or preemption sends SIGTERM: record the job as failed, then go.
    struct sigaction sa {};
    sa.sa_handler = on_sigterm;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGTERM, &sa, nullptr);
    const std::string attempt = attempt_tag();
    const std::string host = detail::host_name();
    for (const std::size_t i : indices) {
        if (i >= plan.jobs.size()) return io::Error{"no job " + std::to_string(i) + " in the plan"};
        const StudyJob& job = plan.jobs[i];
        const std::string outcome = detail::manifest_outcome(job.out_dir);
        if (!outcome.empty() && outcome != "unreadable") {
            if (!quiet) std::printf("%s: done (manifest there)\n", job.id.c_str());
            ++summary.skipped;
            continue;
        }
        if (g_terminated) break;
        std::error_code ec;
        fs::create_directories(job.out_dir, ec);
        JobRecord rec;
        rec.id = job.id;
        rec.host = host;
        rec.attempt = attempt;
        rec.log = "replay." + attempt + ".log";
        for (int n = 1; fs::exists(fs::path(job.out_dir) / rec.log, ec); ++n) {
            rec.log = "replay." + attempt + "-" + std::to_string(n) + ".log";
        }
        const std::string log = (fs::path(job.out_dir) / rec.log).string();
        if (!quiet) {
            std::printf("%s: running on %s, log %s\n", job.id.c_str(), host.c_str(), log.c_str());
            std::fflush(stdout);
        }
        const double offset0 = detail::suspend_offset_s();
        const auto start = std::chrono::steady_clock::now();
        const pid_t pid = ec ? -1 : detail::spawn_job(plan.binary, job.args, log);
        int wstatus = 0;
        if (pid > 0) {
            rec.status = "running";
            rec.pid = pid;
            detail::write_job_json(job, rec, plan.binary);
            rec.pid = 0;
            while (::waitpid(pid, &wstatus, 0) < 0) {
                if (errno != EINTR) break;
            }
            rec.exit_code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
        } else {
            rec.exit_code = -1;
        }
        rec.wall_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        rec.sleep_growth_s = detail::suspend_offset_s() - offset0;
        rec.sleep_known = true;
        const std::string done = detail::manifest_outcome(job.out_dir);
        const bool ok = rec.exit_code == 0 && !done.empty() && done != "unreadable";
        rec.status = ok ? "ran" : "failed";
        if (!ok) {
            rec.first_error = g_terminated
                                  ? "terminated by SIGTERM (scancel, time limit or preemption), " +
                                        detail::exit_text(rec.exit_code)
                                  : detail::failure_text(rec.exit_code, log);
        }
        ++(ok ? summary.ran : summary.failed);
        if (!detail::write_job_json(job, rec, plan.binary)) {
            std::fprintf(stderr, "plumb study task: cannot write %s/job.json\n",
                         job.out_dir.c_str());
        }
        if (!quiet) {
            std::printf("%s: %s in %.1f s%s%s\n", job.id.c_str(), rec.status.c_str(), rec.wall_s,
                        ok ? "" : ": ", rec.first_error.c_str());
            std::fflush(stdout);
        }
    }
    return summary;
}

io::Expected<StudyGather> gather_study(const StudyPlan& plan) {
    StudyGather g;
    g.jobs.resize(plan.jobs.size());
    for (std::size_t i = 0; i < plan.jobs.size(); ++i) {
        const StudyJob& job = plan.jobs[i];
        JobRecord& rec = g.jobs[i];
        rec = detail::earlier_record(job);  // wall and sleep from job.json, status "skipped"
        std::string text;
        JsonValue json;
        if (read_text(job.out_dir + "/job.json", &text)) {
            if (auto parsed = parse_json(text); parsed && parsed->is_object()) json = *parsed;
        }
        const std::string status = str_of(json.find("status"));
        rec.exit_code = static_cast<int>(num_of(json.find("exit_code")));
        rec.host = str_of(json.find("host"));
        rec.attempt = str_of(json.find("attempt"));
        rec.log = str_of(json.find("log"));
        const std::string outcome = detail::manifest_outcome(job.out_dir);
        if (!outcome.empty() && outcome != "unreadable") {
            rec.status = status == "ran" ? "ran" : "skipped";
            ++g.done;
            continue;
        }
        if (status.empty()) {
            rec.status = "missing";
            rec.first_error = "never started (pending, cancelled before it ran, or not submitted)";
            ++g.missing;
            continue;
        }
        rec.status = "failed";
        rec.first_error = str_of(json.find("first_error"));
        if (status == "running" || rec.first_error.empty()) {
            // Its task died with it (scancel, kill, node lost): the array's log may say why.
            const std::string from_slurm =
                detail::first_error_line(slurm_log_of(plan, rec.attempt));
            rec.first_error = "interrupted while running on " + rec.host +
                              (from_slurm.empty() ? std::string() : ": " + from_slurm);
            rec.exit_code = -1;
            rec.status = "failed";
            // The admission and the report read the reason from the job's record.
            detail::write_job_json(job, rec, plan.binary);
        }
        ++g.failed;
    }
    auto csv = detail::write_jobs_csv(plan.results, plan.jobs, g.jobs);
    if (!csv) return io::Error{csv.error()};
    return g;
}

}  // namespace plumb::bench
