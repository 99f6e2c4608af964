// The campaign runner: one `plumb replay` child process per job (fork/exec), N at a time, or
// one at a time under an exclusive flock for timing; resume by manifest; jobs.csv at the end.
#include "plumb/bench/study/run.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "job_process.hpp"
#include "plumb/bench/csv.hpp"
#include "plumb/bench/json.hpp"

namespace plumb::bench {
namespace {

namespace fs = std::filesystem;

double clock_s(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string csv_cell(const std::string& s) {
    return s.find_first_of(",\"\n") == std::string::npos ? s : "\"" + s + "\"";
}

}  // namespace

namespace detail {

// CLOCK_BOOTTIME counts suspended time, CLOCK_MONOTONIC does not: their difference grows
// exactly by the time the host slept.
double suspend_offset_s() { return clock_s(CLOCK_BOOTTIME) - clock_s(CLOCK_MONOTONIC); }

std::string self_binary() {
    std::error_code ec;
    const fs::path p = fs::read_symlink("/proc/self/exe", ec);
    return ec ? std::string("/proc/self/exe") : p.string();
}

// The child: stdout and stderr into the job's log, then exec. Only async-signal-safe calls
// between fork and exec.
pid_t spawn_job(const std::string& binary, const std::vector<std::string>& args,
                const std::string& log_path, bool append) {
    std::vector<std::string> argv_s;
    argv_s.push_back(binary);
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int log = ::open(log_path.c_str(),
                           O_WRONLY | O_CREAT | (append ? O_APPEND : O_TRUNC) | O_CLOEXEC, 0644);
    if (log < 0) return -1;
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(log, STDOUT_FILENO);
        ::dup2(log, STDERR_FILENO);
        const int devnull = ::open("/dev/null", O_RDONLY);
        if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
        ::execv(binary.c_str(), argv.data());
        const char msg[] = "plumb study: exec failed\n";
        (void)!::write(STDERR_FILENO, msg, sizeof(msg) - 1);
        ::_exit(127);
    }
    ::close(log);
    return pid;
}

bool write_job_json(const StudyJob& job, const JobRecord& rec, const std::string& binary) {
    JsonWriter j(2);
    j.begin_object();
    j.field("id", job.id);
    j.field("index", job.index);
    j.field("sequence", job.sequence.name);
    j.field("modifier", job.modifier);
    j.field("layout", job.layout);
    j.field("repeat", job.repeat);
    j.field("command", job_command_line(binary, job));
    j.field("status", rec.status);
    j.field("exit_code", rec.exit_code);
    j.field("wall_s", rec.wall_s);
    j.field("sleep_growth_s", rec.sleep_growth_s);
    j.field("host", rec.host);
    if (!rec.attempt.empty()) j.field("attempt", rec.attempt);
    if (!rec.log.empty()) j.field("log", rec.log);
    if (rec.pid > 0) j.field("pid", rec.pid);
    if (!rec.first_error.empty()) j.field("first_error", rec.first_error);
    j.end_object();
    return write_text_atomic(job.out_dir + "/job.json", j.str());
}

// An earlier invocation's record of a job now skipped, so jobs.csv keeps its sleep check.
JobRecord earlier_record(const StudyJob& job) {
    JobRecord rec;
    rec.id = job.id;
    rec.status = "skipped";
    std::ifstream in(job.out_dir + "/job.json");
    if (!in) return rec;
    std::ostringstream text;
    text << in.rdbuf();
    auto json = parse_json(text.str());
    if (!json || !json->is_object()) return rec;
    const JsonValue* wall = json->find("wall_s");
    const JsonValue* sleep = json->find("sleep_growth_s");
    if (wall != nullptr && wall->is_number()) rec.wall_s = wall->number;
    if (sleep != nullptr && sleep->is_number()) {
        rec.sleep_growth_s = sleep->number;
        rec.sleep_known = true;
    }
    return rec;
}

std::string manifest_outcome(const std::string& dir) {
    std::ifstream in(dir + "/manifest.json");
    if (!in) return "";
    std::ostringstream text;
    text << in.rdbuf();
    auto json = parse_json(text.str());
    if (!json || !json->is_object()) return "unreadable";
    const JsonValue* o = json->find("outcome");
    return o != nullptr && o->is_string() ? o->string : "unreadable";
}

std::string host_name() {
    if (const char* node = std::getenv("SLURMD_NODENAME"); node != nullptr && *node != '\0') {
        return node;
    }
    char buf[256] = {};
    if (::gethostname(buf, sizeof(buf) - 1) != 0) return "";
    return buf;
}

std::string first_error_line(const std::string& log_path) {
    std::ifstream in(log_path);
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::string lower = line;
        for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (lower.find("error") != std::string::npos) return line;
    }
    return "";
}

std::string exit_text(int exit_code) {
    if (exit_code > 128) return "killed by signal " + std::to_string(exit_code - 128);
    if (exit_code < 0) return "could not start";
    return "exit " + std::to_string(exit_code);
}

std::string failure_text(int exit_code, const std::string& log_path) {
    const std::string line = first_error_line(log_path);
    return line.empty() ? exit_text(exit_code) : line;
}

io::Status write_jobs_csv(const std::string& results_dir, const std::vector<StudyJob>& jobs,
                          const std::vector<JobRecord>& records) {
    const std::string csv_path = (fs::path(results_dir) / "jobs.csv").string();
    std::ostringstream csv;
    csv << "id,sequence,modifier,layout,repeat,status,exit_code,wall_s,sleep_growth_s,outcome,"
           "dir\n";
    for (std::size_t i = 0; i < jobs.size(); ++i) {
        const StudyJob& j = jobs[i];
        const JobRecord& r = records[i];
        char nums[96];
        std::snprintf(nums, sizeof(nums), "%d,%.3f,", r.exit_code, r.wall_s);
        std::string sleep = "";
        if (r.sleep_known) {
            char b[32];
            std::snprintf(b, sizeof(b), "%.6f", r.sleep_growth_s);
            sleep = b;
        }
        csv << csv_cell(j.id) << "," << csv_cell(j.sequence.name) << "," << csv_cell(j.modifier)
            << "," << j.layout << "," << j.repeat << "," << r.status << "," << nums << sleep << ","
            << manifest_outcome(j.out_dir) << "," << csv_cell(j.id) << "\n";
    }
    if (!write_text_atomic(csv_path, csv.str())) return io::Error{"cannot write " + csv_path};
    return io::Ok{};
}

TimingLock::~TimingLock() {
    if (fd_ >= 0) ::close(fd_);  // closing the descriptor releases the flock
}

io::Status TimingLock::acquire(const std::string& path, bool wait, bool quiet) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd_ < 0) return io::Error{"cannot open lock " + path + ": " + std::strerror(errno)};
    if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return io::Ok{};
    if (errno != EWOULDBLOCK) return io::Error{"cannot lock " + path + ": " + std::strerror(errno)};
    if (!wait) {
        return io::Error{"timing lock " + path +
                         " is held by another serial campaign (runs must not overlap)"};
    }
    if (!quiet) std::printf("waiting for timing lock %s ...\n", path.c_str());
    std::fflush(stdout);
    while (::flock(fd_, LOCK_EX) != 0) {
        if (errno != EINTR) return io::Error{"cannot lock " + path + ": " + std::strerror(errno)};
    }
    return io::Ok{};
}

}  // namespace detail

using detail::suspend_offset_s;

io::Expected<StudyRunSummary> run_campaign(const Campaign& campaign,
                                           const std::vector<StudyJob>& jobs,
                                           const StudyRunOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string binary = options.binary.empty() ? detail::self_binary() : options.binary;
    const int workers = campaign.mode == StudyMode::kSerial
                            ? 1
                            : std::max(1, options.workers > 0 ? options.workers : campaign.workers);
    StudyRunSummary summary;
    summary.jobs.resize(jobs.size());
    if (options.dry_run) {
        for (std::size_t i = 0; i < jobs.size(); ++i) {
            summary.jobs[i].id = jobs[i].id;
            const bool done = fs::exists(jobs[i].out_dir + "/manifest.json");
            summary.jobs[i].status = done ? "skipped" : "dry-run";
            if (!options.quiet) {
                std::printf("%s %s\n", done ? "[done]" : "[todo]",
                            job_command_line(binary, jobs[i]).c_str());
            }
        }
        return summary;
    }
    std::error_code ec;
    fs::create_directories(campaign.output, ec);
    if (ec) return io::Error{"cannot create " + campaign.output + ": " + ec.message()};
    if (!campaign.path.empty() && fs::is_regular_file(campaign.path, ec)) {
        // The report reads the layouts, modifiers and contrasts from this copy.
        fs::copy_file(campaign.path, fs::path(campaign.output) / "campaign.yaml",
                      fs::copy_options::overwrite_existing, ec);
        if (ec) return io::Error{"cannot copy the campaign into " + campaign.output};
    }
    detail::TimingLock lock;
    if (campaign.mode == StudyMode::kSerial) {
        auto st = lock.acquire(campaign.lock_path, options.lock_wait, options.quiet);
        if (!st) return io::Error{st.error()};
    }

    struct Running {
        std::size_t job;
        double offset0_s;
        std::chrono::steady_clock::time_point start;
    };
    std::map<pid_t, Running> running;
    std::size_t next = 0;
    std::size_t finished = 0;
    auto report = [&](std::size_t i) {
        ++finished;
        if (options.quiet) return;
        const JobRecord& r = summary.jobs[i];
        std::printf("[%zu/%zu] %-8s %s", finished, jobs.size(), r.status.c_str(), r.id.c_str());
        if (r.status != "skipped") std::printf("  %.1f s", r.wall_s);
        if (r.status == "failed")
            std::printf("  exit %d (see %s/replay.log)", r.exit_code, jobs[i].out_dir.c_str());
        std::printf("\n");
        std::fflush(stdout);
    };
    while (next < jobs.size() || !running.empty()) {
        while (next < jobs.size() && static_cast<int>(running.size()) < workers) {
            const StudyJob& job = jobs[next];
            JobRecord& rec = summary.jobs[next];
            if (fs::exists(job.out_dir + "/manifest.json")) {
                rec = detail::earlier_record(job);
                ++summary.skipped;
                report(next++);
                continue;
            }
            rec.id = job.id;
            fs::create_directories(job.out_dir, ec);
            const double offset0 = suspend_offset_s();
            const auto start = std::chrono::steady_clock::now();
            const pid_t pid =
                ec ? -1 : detail::spawn_job(binary, job.args, job.out_dir + "/replay.log");
            if (pid < 0) {
                rec.status = "failed";
                rec.exit_code = -1;
                ++summary.failed;
                report(next++);
                continue;
            }
            running[pid] = {next++, offset0, start};
        }
        if (running.empty()) continue;
        int wstatus = 0;
        const pid_t pid = ::waitpid(-1, &wstatus, 0);
        if (pid < 0) {
            if (errno == EINTR) continue;
            return io::Error{std::string("waitpid: ") + std::strerror(errno)};
        }
        const auto it = running.find(pid);
        if (it == running.end()) continue;  // not one of ours
        const Running r = it->second;
        running.erase(it);
        JobRecord& rec = summary.jobs[r.job];
        rec.wall_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - r.start).count();
        rec.sleep_growth_s = suspend_offset_s() - r.offset0_s;
        rec.sleep_known = true;
        rec.exit_code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
        const bool ok = rec.exit_code == 0 && fs::exists(jobs[r.job].out_dir + "/manifest.json");
        rec.status = ok ? "ran" : "failed";
        rec.host = detail::host_name();
        if (!ok) {
            rec.first_error =
                detail::failure_text(rec.exit_code, jobs[r.job].out_dir + "/replay.log");
        }
        ++(ok ? summary.ran : summary.failed);
        detail::write_job_json(jobs[r.job], rec, binary);
        report(r.job);
    }

    auto csv = detail::write_jobs_csv(campaign.output, jobs, summary.jobs);
    if (!csv) return io::Error{csv.error()};
    summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return summary;
}

}  // namespace plumb::bench
