// `plumb eval`: score an estimated trajectory against ground truth (DESIGN.md §6).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "plumb/bench/commands.hpp"
#include "plumb/bench/eval.hpp"
#include "plumb/bench/json.hpp"
#include "plumb/io/trajectory_io.hpp"

namespace plumb::bench {
namespace {

constexpr const char* kUsage =
    "usage: plumb eval --gt GT --est EST [options]\n"
    "\n"
    "Associates EST with GT, aligns it by a rigid SE(3) Umeyama fit without scale and prints\n"
    "the translation error (ATE) and its z component over all associated poses.\n"
    "\n"
    "options:\n"
    "  --gt PATH              ground-truth trajectory\n"
    "  --est PATH             estimated trajectory\n"
    "  --format F             tum | kitti | euroc, for both files (default tum)\n"
    "  --gt-format F          format of GT only\n"
    "  --est-format F         format of EST only\n"
    "  --assoc A              nearest | interpolate | index (default interpolate; index when a\n"
    "                         file is kitti, which has no stamps)\n"
    "  --max-diff-s S         largest stamp difference of a pair (default 0.01); interpolation\n"
    "                         needs both bracketing GT samples within 2*S\n"
    "  --align M              prefix | all | none (default prefix: fit on the poses up to the\n"
    "                         later of 10 s and 30 m of GT path, at least 10; all: fit on\n"
    "                         every pose, as evo and TUM evaluate_ate.py do)\n"
    "  --ape-out FILE.csv     also write the per-pose errors (t_s,ape_m,err_z_m) after the\n"
    "                         same association and alignment, for APE-over-time plots\n"
    "  --json                 print one JSON object instead of the table\n"
    "  --help                 this text\n";

struct Args {
    std::string gt_path;
    std::string est_path;
    std::string ape_out;  // per-pose error CSV, or empty
    io::TrajectoryFormat gt_format = io::TrajectoryFormat::kTum;
    io::TrajectoryFormat est_format = io::TrajectoryFormat::kTum;
    bool assoc_given = false;
    bool json = false;
    bool help = false;
    EvalOptions options;
};

int usage_error(const std::string& message) {
    std::fprintf(stderr, "plumb eval: %s\n\n%s", message.c_str(), kUsage);
    return 2;
}

// Parses argv (after the command name). Returns 0 when usable, else the exit code.
int parse_args(int argc, char** argv, Args* args) {
    for (int i = 1; i < argc; ++i) {
        std::string flag = argv[i];
        std::string value;
        bool has_inline_value = false;
        if (const auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
            value = flag.substr(eq + 1);
            flag = flag.substr(0, eq);
            has_inline_value = true;
        }
        if (flag == "--help" || flag == "-h") {
            args->help = true;
            return 0;
        }
        if (flag == "--json") {
            args->json = true;
            continue;
        }
        const bool takes_value = flag == "--gt" || flag == "--est" || flag == "--format" ||
                                 flag == "--gt-format" || flag == "--est-format" ||
                                 flag == "--assoc" || flag == "--max-diff-s" || flag == "--align" ||
                                 flag == "--ape-out";
        if (!takes_value) return usage_error("unknown option '" + flag + "'");
        if (!has_inline_value) {
            if (i + 1 >= argc) return usage_error(flag + " needs a value");
            value = argv[++i];
        }
        if (flag == "--gt") {
            args->gt_path = value;
        } else if (flag == "--est") {
            args->est_path = value;
        } else if (flag == "--ape-out") {
            if (value.empty()) return usage_error("--ape-out needs a file name");
            args->ape_out = value;
        } else if (flag == "--format" || flag == "--gt-format" || flag == "--est-format") {
            const auto format = io::parse_trajectory_format(value);
            if (!format) return usage_error(format.error());
            if (flag != "--est-format") args->gt_format = *format;
            if (flag != "--gt-format") args->est_format = *format;
        } else if (flag == "--assoc") {
            const auto mode = parse_association_mode(value);
            if (!mode) return usage_error(mode.error());
            args->options.association = *mode;
            args->assoc_given = true;
        } else if (flag == "--align") {
            const auto mode = parse_alignment_mode(value);
            if (!mode) return usage_error(mode.error());
            args->options.alignment = *mode;
        } else {  // --max-diff-s
            char* end = nullptr;
            const double v = std::strtod(value.c_str(), &end);
            if (end == value.c_str() || *end != '\0' || !(v >= 0.0) || v > 1e9) {
                return usage_error("--max-diff-s needs a number >= 0, got '" + value + "'");
            }
            args->options.max_diff_s = v;
        }
    }
    if (args->gt_path.empty() || args->est_path.empty()) {
        return usage_error("--gt and --est are required");
    }
    // KITTI poses carry no stamps (stamp = line index): pair them by index unless told.
    if (!args->assoc_given && (args->gt_format == io::TrajectoryFormat::kKitti ||
                               args->est_format == io::TrajectoryFormat::kKitti)) {
        args->options.association = AssociationMode::kIndex;
    }
    return 0;
}

void print_json(const Args& a, std::size_t gt_poses, std::size_t est_poses, const EvalResult& r) {
    const Eigen::Quaterniond q(r.T_gt_est.R);
    JsonWriter w(2);
    w.begin_object()
        .field("gt", a.gt_path)
        .field("est", a.est_path)
        .field("gt_format", io::to_string(a.gt_format))
        .field("est_format", io::to_string(a.est_format))
        .field("gt_poses", gt_poses)
        .field("est_poses", est_poses)
        .field("assoc", to_string(a.options.association))
        .field("max_diff_s", a.options.max_diff_s)
        .field("alignment", to_string(a.options.alignment))
        .field("align_poses", r.align_poses)
        .field("align_spread_ratio", r.align_spread_ratio)
        .field("pairs", r.pairs)
        .field("unmatched_est", r.unmatched_est)
        .field("ate_rmse_m", r.ate_rmse_m)
        .field("ate_mean_m", r.ate_mean_m)
        .field("ate_median_m", r.ate_median_m)
        .field("ate_max_m", r.ate_max_m)
        .field("rmse_z_m", r.rmse_z_m)
        .field("gt_path_length_m", r.gt_path_length_m)
        .field("est_path_length_m", r.est_path_length_m)
        .field("duration_s", r.duration_s);
    w.key("T_gt_est").begin_object();
    w.key("t_m").begin_array();
    for (int i = 0; i < 3; ++i) w.value(r.T_gt_est.t[i]);
    w.end_array();
    w.key("q_xyzw").begin_array().value(q.x()).value(q.y()).value(q.z()).value(q.w()).end_array();
    w.end_object();
    w.end_object();
    std::fputs(w.str().c_str(), stdout);
}

// Below this spread ratio the alignment is reported as ill-conditioned.
constexpr double kCollinearSpreadRatio = 0.05;

void print_table(const Args& a, std::size_t gt_poses, std::size_t est_poses, const EvalResult& r) {
    std::printf("plumb eval\n");
    std::printf("  gt           %s (%s, %zu poses)\n", a.gt_path.c_str(),
                io::to_string(a.gt_format), gt_poses);
    std::printf("  est          %s (%s, %zu poses)\n", a.est_path.c_str(),
                io::to_string(a.est_format), est_poses);
    std::printf("  association  %s (max diff %g s)\n", to_string(a.options.association),
                a.options.max_diff_s);
    std::printf("  alignment    %s, fitted on %zu poses (spread ratio %.3f)\n",
                to_string(a.options.alignment), r.align_poses, r.align_spread_ratio);
    if (r.align_poses > 0 && r.align_spread_ratio < kCollinearSpreadRatio) {
        std::printf(
            "  warning      the alignment poses are nearly collinear: the rotation about\n"
            "               their line is not determined, so RMSE_z/ATE grow with\n"
            "               distance from the prefix; compare with --align all\n");
    }
    std::printf("\n");
    std::printf("  %-22s %12zu\n", "pairs", r.pairs);
    std::printf("  %-22s %12zu\n", "unmatched estimates", r.unmatched_est);
    std::printf("  %-22s %12.6f\n", "ATE RMSE [m]", r.ate_rmse_m);
    std::printf("  %-22s %12.6f\n", "ATE mean [m]", r.ate_mean_m);
    std::printf("  %-22s %12.6f\n", "ATE median [m]", r.ate_median_m);
    std::printf("  %-22s %12.6f\n", "ATE max [m]", r.ate_max_m);
    std::printf("  %-22s %12.6f\n", "RMSE z [m]", r.rmse_z_m);
    std::printf("  %-22s %12.3f\n", "GT path length [m]", r.gt_path_length_m);
    std::printf("  %-22s %12.3f\n", "est path length [m]", r.est_path_length_m);
    std::printf("  %-22s %12.3f\n", "duration [s]", r.duration_s);
    if (!a.ape_out.empty()) std::printf("  %-22s %s\n", "per-pose errors", a.ape_out.c_str());
}

}  // namespace

int cmd_eval(int argc, char** argv) {
    Args args;
    if (const int rc = parse_args(argc, argv, &args); rc != 0) return rc;
    if (args.help) {
        std::fputs(kUsage, stdout);
        return 0;
    }
    const auto gt = io::read_trajectory(args.gt_path, args.gt_format);
    if (!gt) {
        std::fprintf(stderr, "plumb eval: ground truth: %s\n", gt.error().c_str());
        return 1;
    }
    const auto est = io::read_trajectory(args.est_path, args.est_format);
    if (!est) {
        std::fprintf(stderr, "plumb eval: estimate: %s\n", est.error().c_str());
        return 1;
    }
    const EvalResult result = evaluate(*gt, *est, args.options);
    if (!result.ok()) {
        std::fprintf(stderr, "plumb eval: %s (gt %zu poses, est %zu poses)\n",
                     result.message.c_str(), gt->size(), est->size());
        return 1;
    }
    if (!args.ape_out.empty()) {
        const io::Status written = write_ape_csv(args.ape_out, result);
        if (!written) {
            std::fprintf(stderr, "plumb eval: %s\n", written.error().c_str());
            return 1;
        }
    }
    if (args.json) {
        print_json(args, gt->size(), est->size(), result);
    } else {
        print_table(args, gt->size(), est->size(), result);
    }
    std::fflush(stdout);
    return 0;
}

}  // namespace plumb::bench
