// `plumb study CAMPAIGN.yaml [--dry-run] [--workers N] [--slurm OUT.sh]`, `plumb study admit`,
// `plumb study audit RESULTS`, and `plumb study report` (an alias of `plumb report`).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/study.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb study CAMPAIGN.yaml [options]      run a campaign (then admission)\n"
    "       plumb study admit CAMPAIGN.yaml [--out RESULTS]   admission only\n"
    "       plumb study audit RESULTS [--a LAYOUT --b LAYOUT]  runtime audit of serial A/B runs\n"
    "       plumb study report RESULTS [options]   alias of `plumb report` (see --help there)\n"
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
    "  --binary PATH      plumb executable for the jobs (default: this one)\n";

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

}  // namespace

int cmd_study(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        std::fputs(kUsage, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const std::string sub = argv[1];
    if (sub == "audit") return cmd_audit(argc - 1, argv + 1);
    if (sub == "report") return cmd_report(argc - 1, argv + 1);  // alias of `plumb report`
    const bool admit_only = sub == "admit";
    std::string path, out, suite, slurm;
    StudyRunOptions opt;
    for (int i = admit_only ? 2 : 1; i < argc; ++i) {
        std::string workers;
        if (take(argc, argv, &i, "--out", &out) || take(argc, argv, &i, "--suite", &suite) ||
            take(argc, argv, &i, "--slurm", &slurm) ||
            take(argc, argv, &i, "--binary", &opt.binary)) {
            continue;
        }
        if (take(argc, argv, &i, "--workers", &workers)) {
            opt.workers = std::atoi(workers.c_str());
            if (opt.workers < 1 || opt.workers > 256) {
                std::fprintf(stderr, "plumb study: --workers needs 1..256, got '%s'\n",
                             workers.c_str());
                return 2;
            }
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
        std::string binary = opt.binary;
        if (binary.empty()) {
            char buf[4096];
            const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
            binary = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "plumb";
        }
        std::ofstream f(slurm);
        f << slurm_script(c, *jobs, binary);
        f.close();
        if (!f) {
            std::fprintf(stderr, "plumb study: cannot write %s\n", slurm.c_str());
            return 1;
        }
        std::printf("written %s (sbatch %s)\n", slurm.c_str(), slurm.c_str());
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
