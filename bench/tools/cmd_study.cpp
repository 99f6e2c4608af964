// `plumb study CAMPAIGN.yaml [--dry-run] [--workers N] [--slurm OUT.sh]`, `plumb study admit`,
// `plumb study audit RESULTS`, `plumb study report` (an alias of `plumb report`), and the Slurm
// path: `plumb study task|gather|resubmit RESULTS`.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/study.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb study CAMPAIGN.yaml [options]      run a campaign (then admission)\n"
    "       plumb study admit CAMPAIGN.yaml [--out RESULTS]   admission only\n"
    "       plumb study audit RESULTS [--a LAYOUT --b LAYOUT]  runtime audit of serial A/B runs\n"
    "       plumb study report RESULTS [options]   alias of `plumb report` (see --help there)\n"
    "       plumb study gather RESULTS             jobs.csv and admission from Slurm tasks\n"
    "       plumb study resubmit RESULTS [options] sbatch only the jobs without a manifest\n"
    "       plumb study task RESULTS INDICES       run jobs of RESULTS/plan.json (the array task)\n"
    "\n"
    "Expands layouts x sequences x modifiers x repeats into jobs, one `plumb replay` process\n"
    "each, writing RESULTS/<job-id>/{manifest.json,scans.csv,trajectory.tum,replay.log,job.json},\n"
    "RESULTS/jobs.csv and RESULTS/admission.json. A job whose manifest exists is skipped.\n"
    "\n"
    "options (run):\n"
    "  --dry-run          list the jobs and their command lines, run nothing\n"
    "  --workers N        parallel jobs (parallel mode; serial mode is always 1)\n"
    "  --out RESULTS      results directory (overrides the campaign's output)\n"
    "  --suite DIR        suite directory (overrides the campaign's suite)\n"
    "  --slurm OUT.sh     write a Slurm job array script instead of running\n"
    "  --no-wait          serial mode: fail instead of waiting when the timing lock is held\n"
    "  --binary PATH      plumb executable for the jobs (default: this one)\n"
    "\n"
    "Slurm (--slurm OUT.sh; resubmit takes the same and keeps earlier ones otherwise):\n"
    "  writes RESULTS/plan.json (absolute paths), RESULTS/campaign.yaml and the log folder\n"
    "  RESULTS/slurm/ first; the script runs `plumb study task` per array task (parallel:\n"
    "  --array over the jobs without a manifest, throttled to --workers) or one exclusive\n"
    "  single-node job in order under the timing lock (serial).\n"
    "  --slurm-partition P  --slurm-account A  --slurm-time T  --slurm-mem M  --slurm-cpus N\n"
    "  resubmit: --script-only (write RESULTS/slurm/resubmit-N.sh, do not sbatch), --force\n"
    "  (submit even while jobs named plumb-<campaign> are still in squeue)\n";

bool take(int argc, char** argv, int* i, const char* name, std::string* out) {
    if (std::string(argv[*i]) != name) return false;
    if (*i + 1 >= argc) {
        std::fprintf(stderr, "plumb study: %s needs a value\n", name);
        std::exit(2);
    }
    *out = argv[++*i];
    return true;
}

int write_admission(const Campaign& c) {
    auto adm = admit_campaign(c, c.output);
    if (!adm) {
        std::fprintf(stderr, "plumb study: admission: %s\n", adm.error().c_str());
        return 1;
    }
    const std::string path = c.output + "/admission.json";
    std::ofstream(path) << admission_json(*adm);
    std::printf("\nadmission: %s\n", adm->admitted ? "admitted" : "NOT admitted");
    for (const auto& ch : adm->checks) {
        std::printf("  %-20s %-12s %s\n", ch.name.c_str(), ch.status.c_str(), ch.detail.c_str());
    }
    std::printf("  %-20s", "outcomes");
    for (const auto& [k, v] : adm->outcomes) std::printf(" %s=%zu", k.c_str(), v);
    std::printf("\n  written %s\n", path.c_str());
    return adm->admitted ? 0 : 1;
}

int cmd_audit(int argc, char** argv) {
    std::string dir, a, b;
    for (int i = 1; i < argc; ++i) {
        if (take(argc, argv, &i, "--a", &a) || take(argc, argv, &i, "--b", &b)) continue;
        if (argv[i][0] == '-' || !dir.empty()) {
            std::fprintf(stderr, "plumb study audit: unexpected '%s'\n\n%s", argv[i], kUsage);
            return 2;
        }
        dir = argv[i];
    }
    if (dir.empty()) {
        std::fprintf(stderr, "plumb study audit: RESULTS is required\n\n%s", kUsage);
        return 2;
    }
    auto rt = runtime_audit(dir, a, b);
    if (!rt) {
        std::fprintf(stderr, "plumb study audit: %s\n", rt.error().c_str());
        return 1;
    }
    std::printf("plumb study audit %s: A = %s, B = %s, first %zu scans excluded\n\n", dir.c_str(),
                rt->layout_a.c_str(), rt->layout_b.c_str(), kRuntimeSkipScans);
    std::printf("%-48s %6s %9s %9s %9s %9s %7s %7s\n", "run", "scans", "core_ms", "match_ms",
                "jac_ms", "alg_ms", "match%", "alg%");
    for (const auto& r : rt->runs) {
        std::printf("%-48s %6zu %9.3f %9.3f %9.3f %9.3f %6.1f%% %6.1f%%\n", r.id.c_str(), r.scans,
                    r.core_ms_median, r.match_ms_median, r.jacobian_ms_median, r.algebra_ms_median,
                    100 * r.match_share, 100 * r.algebra_share);
    }
    for (const auto& s : rt->skipped) std::printf("skipped %s\n", s.c_str());
    std::string nodes;
    for (const auto& h : rt->hosts) nodes += (nodes.empty() ? "" : ", ") + (h.empty() ? "?" : h);
    std::printf("\nnode(s): %s%s\n", nodes.c_str(),
                rt->hosts.size() > 1 ? " (timings from different machines)" : "");
    if (rt->pairs_across_hosts > 0) {
        std::printf("WARNING: %zu A/B pair(s) ran on different nodes: not comparable\n",
                    rt->pairs_across_hosts);
    }
    if (rt->pairs.empty()) {
        std::printf("\nno A/B pairs (same sequence, modifier and repeat under both layouts)\n");
        return rt->runs.empty() ? 1 : 0;
    }
    std::printf(
        "\n%zu pairs, B - A: median core %+.3f ms (%+.2f%%), median algebra %+.3f ms "
        "(%+.2f%%)\n",
        rt->pairs.size(), rt->core_diff_median_ms, rt->core_diff_median_pct,
        rt->algebra_diff_median_ms, rt->algebra_diff_median_pct);
    return 0;
}

// --slurm-* options into *o; true when argv[*i] was one.
bool take_slurm(int argc, char** argv, int* i, SlurmOptions* o) {
    std::string cpus;
    for (const auto& [name, dst] :
         {std::pair<const char*, std::string*>{"--slurm-partition", &o->partition},
          {"--slurm-account", &o->account},
          {"--slurm-time", &o->time},
          {"--slurm-mem", &o->mem}}) {
        if (!take(argc, argv, i, name, dst)) continue;
        // One #SBATCH word: no spaces, quotes or line breaks to smuggle into the script.
        if (dst->empty() || dst->find_first_of(" \t\n\r'\"\\$`;") != std::string::npos) {
            std::fprintf(stderr, "plumb study: %s '%s' is not a plain Slurm value\n", name,
                         dst->c_str());
            std::exit(2);
        }
        return true;
    }
    if (!take(argc, argv, i, "--slurm-cpus", &cpus)) return false;
    o->cpus_per_task = std::atoi(cpus.c_str());
    if (o->cpus_per_task < 1 || o->cpus_per_task > 4096) {
        std::fprintf(stderr, "plumb study: --slurm-cpus needs 1..4096, got '%s'\n", cpus.c_str());
        std::exit(2);
    }
    return true;
}

bool take_workers(int argc, char** argv, int* i, int* workers) {
    std::string w;
    if (!take(argc, argv, i, "--workers", &w)) return false;
    *workers = std::atoi(w.c_str());
    if (*workers < 1 || *workers > 256) {
        std::fprintf(stderr, "plumb study: --workers needs 1..256, got '%s'\n", w.c_str());
        std::exit(2);
    }
    return true;
}

// The results directory a Slurm subcommand works on, and its plan.
io::Expected<StudyPlan> plan_of(const std::string& dir) {
    if (dir.empty()) return io::Error{"RESULTS is required"};
    return read_study_plan(dir);
}

// Runs `command`, echoing its output; its exit status (127 when it cannot start).
int run_shell(const std::string& command) {
    std::FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
    if (pipe == nullptr) return 127;
    char buf[512];
    while (std::fgets(buf, sizeof(buf), pipe) != nullptr) std::fputs(buf, stdout);
    const int rc = ::pclose(pipe);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

// What squeue still holds of this campaign's jobs ("" when nothing or no squeue).
std::string queued_jobs(const StudyPlan& plan) {
    const std::string cmd = "squeue -h -o '%i %T' -n " + shell_quote("plumb-" + plan.campaign);
    std::FILE* pipe = ::popen((cmd + " 2>/dev/null").c_str(), "r");
    if (pipe == nullptr) return "";
    std::string out;
    char buf[256];
    while (std::fgets(buf, sizeof(buf), pipe) != nullptr) out += buf;
    ::pclose(pipe);
    return out;
}

// Writes the script over `indices` to `path`; prints what it holds.
int write_script(const StudyPlan& plan, const std::vector<std::size_t>& indices,
                 const std::string& path) {
    std::ofstream f(path);
    f << slurm_script(plan, indices);
    f.close();
    if (!f) {
        std::fprintf(stderr, "plumb study: cannot write %s\n", path.c_str());
        return 1;
    }
    std::printf("written %s: %zu of %zu jobs (%s), logs in %s/slurm/\n", path.c_str(),
                indices.size(), plan.jobs.size(), index_ranges(indices).c_str(),
                plan.results.c_str());
    return 0;
}

int cmd_task(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "plumb study task: RESULTS and INDICES (0-3,7) are required\n\n%s",
                     kUsage);
        return 2;
    }
    auto plan = plan_of(argv[1]);
    if (!plan) {
        std::fprintf(stderr, "plumb study task: %s\n", plan.error().c_str());
        return 2;
    }
    auto indices = parse_index_ranges(argv[2], plan->jobs.size());
    if (!indices) {
        std::fprintf(stderr, "plumb study task: %s\n", indices.error().c_str());
        return 2;
    }
    auto run = run_study_tasks(*plan, *indices);
    if (!run) {
        std::fprintf(stderr, "plumb study task: %s\n", run.error().c_str());
        return 1;
    }
    return run->failed > 0 ? 1 : 0;
}

int cmd_gather(int argc, char** argv) {
    if (argc != 2 || argv[1][0] == '-') {
        std::fprintf(stderr, "plumb study gather: RESULTS is required\n\n%s", kUsage);
        return 2;
    }
    auto plan = plan_of(argv[1]);
    if (!plan) {
        std::fprintf(stderr, "plumb study gather: %s\n", plan.error().c_str());
        return 2;
    }
    if (const std::string q = queued_jobs(*plan); !q.empty()) {
        std::printf(
            "note: plumb-%s still has jobs in squeue; their jobs count as failed or "
            "missing until they finish (gather again then):\n%s",
            plan->campaign.c_str(), q.c_str());
    }
    auto g = gather_study(*plan);
    if (!g) {
        std::fprintf(stderr, "plumb study gather: %s\n", g.error().c_str());
        return 1;
    }
    std::printf("plumb study gather %s: %zu of %zu jobs done, %zu failed, %zu never started\n",
                plan->results.c_str(), g->done, plan->jobs.size(), g->failed, g->missing);
    for (std::size_t i = 0; i < g->jobs.size(); ++i) {
        const JobRecord& r = g->jobs[i];
        if (r.status != "failed" && r.status != "missing") continue;
        std::printf("  %-7s %3zu %s: %s%s%s\n", r.status.c_str(), i, r.id.c_str(),
                    r.first_error.c_str(), r.log.empty() ? "" : " (log ",
                    r.log.empty() ? "" : (plan->jobs[i].out_dir + "/" + r.log + ")").c_str());
    }
    std::printf("  written %s/jobs.csv\n", plan->results.c_str());
    auto campaign = load_campaign(plan->results + "/campaign.yaml", /*check_config_keys=*/false);
    Campaign c = campaign ? *campaign : Campaign{};
    c.output = plan->results;
    const int adm = write_admission(c);
    return g->failed + g->missing > 0 ? 1 : adm;
}

int cmd_resubmit(int argc, char** argv) {
    std::string dir, binary;
    SlurmOptions over;
    int workers = 0;
    bool script_only = false, force = false;
    for (int i = 1; i < argc; ++i) {
        if (take_slurm(argc, argv, &i, &over) || take_workers(argc, argv, &i, &workers) ||
            take(argc, argv, &i, "--binary", &binary)) {
            continue;
        }
        const std::string a = argv[i];
        if (a == "--script-only") {
            script_only = true;
        } else if (a == "--force") {
            force = true;
        } else if (a[0] == '-' || !dir.empty()) {
            std::fprintf(stderr, "plumb study resubmit: unexpected '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        } else {
            dir = a;
        }
    }
    auto plan = plan_of(dir);
    if (!plan) {
        std::fprintf(stderr, "plumb study resubmit: %s\n", plan.error().c_str());
        return 2;
    }
    if (!over.partition.empty()) plan->slurm.partition = over.partition;
    if (!over.account.empty()) plan->slurm.account = over.account;
    if (!over.time.empty()) plan->slurm.time = over.time;
    if (!over.mem.empty()) plan->slurm.mem = over.mem;
    if (over.cpus_per_task > 0) plan->slurm.cpus_per_task = over.cpus_per_task;
    if (workers > 0) plan->slurm.workers = workers;
    if (!binary.empty()) plan->binary = binary;
    const std::vector<std::size_t> todo = unfinished_jobs(*plan);
    if (todo.empty()) {
        std::printf("plumb study resubmit %s: all %zu jobs have a manifest, nothing to submit\n",
                    plan->results.c_str(), plan->jobs.size());
        return 0;
    }
    if (const std::string q = queued_jobs(*plan); !q.empty() && !force && !script_only) {
        std::fprintf(stderr,
                     "plumb study resubmit: plumb-%s still has jobs in squeue (wait for them, or "
                     "--force):\n%s",
                     plan->campaign.c_str(), q.c_str());
        return 1;
    }
    if (auto st = write_study_plan(*plan); !st) {
        std::fprintf(stderr, "plumb study resubmit: %s\n", st.error().c_str());
        return 1;
    }
    int n = 1;
    std::error_code ec;
    while (std::filesystem::exists(plan->results + "/slurm/resubmit-" + std::to_string(n) + ".sh",
                                   ec)) {
        ++n;
    }
    const std::string script = plan->results + "/slurm/resubmit-" + std::to_string(n) + ".sh";
    if (const int rc = write_script(*plan, todo, script); rc != 0) return rc;
    if (script_only) return 0;
    return run_shell("sbatch " + shell_quote(script));
}

}  // namespace

int cmd_study(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        std::fputs(kUsage, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const std::string sub = argv[1];
    if (sub == "audit") return cmd_audit(argc - 1, argv + 1);
    if (sub == "report") return cmd_report(argc - 1, argv + 1);  // alias of `plumb report`
    if (sub == "task") return cmd_task(argc - 1, argv + 1);
    if (sub == "gather") return cmd_gather(argc - 1, argv + 1);
    if (sub == "resubmit") return cmd_resubmit(argc - 1, argv + 1);
    const bool admit_only = sub == "admit";
    std::string path, out, suite, slurm;
    StudyRunOptions opt;
    SlurmOptions slurm_opt;
    for (int i = admit_only ? 2 : 1; i < argc; ++i) {
        if (take(argc, argv, &i, "--out", &out) || take(argc, argv, &i, "--suite", &suite) ||
            take(argc, argv, &i, "--slurm", &slurm) ||
            take(argc, argv, &i, "--binary", &opt.binary) ||
            take_workers(argc, argv, &i, &opt.workers) || take_slurm(argc, argv, &i, &slurm_opt)) {
            continue;
        }
        const std::string a = argv[i];
        if (a == "--dry-run") {
            opt.dry_run = true;
        } else if (a == "--no-wait") {
            opt.lock_wait = false;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "plumb study: unknown option '%s'\n\n%s", a.c_str(), kUsage);
            return 2;
        } else if (path.empty()) {
            path = a;
        } else {
            std::fprintf(stderr, "plumb study: one campaign file only ('%s')\n", a.c_str());
            return 2;
        }
    }
    if (path.empty()) {
        std::fprintf(stderr, "plumb study: CAMPAIGN.yaml is required\n\n%s", kUsage);
        return 2;
    }
    auto campaign = load_campaign(path);
    if (!campaign) {
        std::fprintf(stderr, "plumb study: %s\n", campaign.error().c_str());
        return 2;
    }
    if (!out.empty()) campaign->output = out;
    if (!suite.empty()) campaign->suite = suite;
    if (admit_only) return write_admission(*campaign);
    auto jobs = expand_campaign(*campaign);
    if (!jobs) {
        std::fprintf(stderr, "plumb study: %s\n", jobs.error().c_str());
        return 1;
    }
    const Campaign& c = *campaign;
    const int workers =
        c.mode == StudyMode::kSerial ? 1 : (opt.workers > 0 ? opt.workers : c.workers);
    std::printf(
        "plumb study %s\n  campaign  %s\n  output    %s\n  jobs      %zu (%zu layouts x "
        "%zu modifiers x %d repeats over the sequences)\n  mode      %s, %d worker(s)%s\n",
        c.name.c_str(), c.path.c_str(), c.output.c_str(), jobs->size(), c.layouts.size(),
        c.modifiers.size(), c.repeats,
        c.mode == StudyMode::kSerial ? "serial (timing lock)" : "parallel", workers,
        c.order == StudyOrder::kAlternating ? ", alternating order" : "");
    std::fflush(stdout);
    if (!slurm.empty()) {
        slurm_opt.workers = opt.workers;
        std::string binary = opt.binary;
        if (binary.empty()) {
            char buf[4096];
            const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
            binary = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "plumb";
        }
        auto plan = make_study_plan(c, *jobs, binary, slurm_opt);
        if (!plan) {
            std::fprintf(stderr, "plumb study: %s\n", plan.error().c_str());
            return 1;
        }
        if (auto st = write_study_plan(*plan); !st) {
            std::fprintf(stderr, "plumb study: %s\n", st.error().c_str());
            return 1;
        }
        // Resume: only the jobs without a manifest go into the array.
        const std::vector<std::size_t> todo = unfinished_jobs(*plan);
        if (todo.empty()) {
            std::printf("all %zu jobs have a manifest: nothing to submit (plumb study gather %s)\n",
                        plan->jobs.size(), plan->results.c_str());
            return 0;
        }
        if (const int rc = write_script(*plan, todo, slurm); rc != 0) return rc;
        std::printf("submit: sbatch %s; then: plumb study gather %s\n", slurm.c_str(),
                    plan->results.c_str());
        return 0;
    }
    auto run = run_campaign(c, *jobs, opt);
    if (!run) {
        std::fprintf(stderr, "plumb study: %s\n", run.error().c_str());
        return 1;
    }
    if (opt.dry_run) return 0;
    std::printf("\n%zu ran, %zu skipped (manifest there), %zu failed in %.1f s\n", run->ran,
                run->skipped, run->failed, run->wall_s);
    const int adm = write_admission(c);
    return run->failed > 0 ? 1 : adm;
}

}  // namespace plumb::bench
