// What the local runner and a Slurm task share to run one job: the child process, the clocks
// that measure it, the timing lock and the job.json record. Private to plumb_bench_study.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "plumb/bench/study/run.hpp"
#include "plumb/io/expected.hpp"

namespace plumb::bench::detail {

// CLOCK_BOOTTIME - CLOCK_MONOTONIC: grows exactly by the time the host slept.
double suspend_offset_s();

// The running executable's path (/proc/self/exe).
std::string self_binary();

// Starts `binary args...` with stdout and stderr into log_path (created; truncated when
// `append` is false), stdin from /dev/null. -1 when the log or the fork fails.
pid_t spawn_job(const std::string& binary, const std::vector<std::string>& args,
                const std::string& log_path, bool append = false);

// RESULTS/<id>/job.json, written atomically (temp file and rename).
bool write_job_json(const StudyJob& job, const JobRecord& rec, const std::string& binary);

// An earlier invocation's record of a job (job.json), as "skipped", for jobs.csv.
JobRecord earlier_record(const StudyJob& job);
// The manifest's "outcome", "" without a manifest, "unreadable" for a torn or foreign one.
std::string manifest_outcome(const std::string& dir);
// The node this runs on: $SLURMD_NODENAME under Slurm, else the host name.
std::string host_name();
// The first line of a log that mentions an error (any case), "" when none does.
std::string first_error_line(const std::string& log_path);
// "exit 3", "killed by signal 9", "could not start".
std::string exit_text(int exit_code);
// Why a job failed: its log's first error line, else how it ended (exit_text).
std::string failure_text(int exit_code, const std::string& log_path);
// RESULTS/jobs.csv (atomically), one row per job in job order.
io::Status write_jobs_csv(const std::string& results_dir, const std::vector<StudyJob>& jobs,
                          const std::vector<JobRecord>& records);

// Holds an exclusive flock on a file while it lives (serial timing runs).
class TimingLock {
  public:
    TimingLock() = default;
    TimingLock(const TimingLock&) = delete;
    TimingLock& operator=(const TimingLock&) = delete;
    ~TimingLock();
    // wait: block until the lock is free; otherwise fail when another holder has it.
    io::Status acquire(const std::string& path, bool wait, bool quiet);

  private:
    int fd_ = -1;
};

}  // namespace plumb::bench::detail
