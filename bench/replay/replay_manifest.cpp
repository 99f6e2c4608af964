#include "plumb/bench/replay_manifest.hpp"

#include <filesystem>

#include "plumb/bench/json.hpp"

namespace plumb::bench {

namespace {

std::string self_exe() {
    std::error_code ec;
    const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::string() : p.string();
}

void write_vec(JsonWriter* j, const char* key, const Eigen::Vector3d& v) {
    j->key(key).begin_array();
    for (int i = 0; i < 3; ++i) j->value(v(i));
    j->end_array();
}

void write_identity(JsonWriter* j, const ManifestInputs& in) {
    const ReplayOptions& o = *in.options;
    j->field("tool", "plumb replay");
    j->field("binary_hash", file_hash(self_exe()));
    j->field("config", o.config_path);
    j->field("config_hash", file_hash(o.config_path));
    j->field("input", o.input_path);
    j->field("input_hash", file_hash(o.input_path));
    j->field("source", in.source);
    j->field("estimator_kind", std::string(in.estimator->kind_name()));
    j->field("layout", std::string(core::layout_name(in.estimator->layout())));
    j->field("dim", in.estimator->dim());
    j->field("proxy", in.config->estimator.proxy.enabled);
    j->field("outcome", in.summary->outcome);
}

void write_counts(JsonWriter* j, const ManifestInputs& in) {
    const ReplaySummary& s = *in.summary;
    j->key("counts").begin_object();
    j->field("imu_events", s.imu_events);
    j->field("scan_events", s.scan_events);
    j->field("scans_processed", s.scans_processed);
    j->field("corrected", s.corrected);
    j->key("scan_status").begin_object();
    for (const auto& [k, v] : s.scan_status) j->field(k, v);
    j->end_object();
    j->end_object();
    j->key("rejections").begin_object();
    for (const auto& [k, v] : s.rejections) j->field(k, v);
    j->end_object();
    j->key("rejection_messages").begin_array();
    for (const auto& m : *in.rejection_messages) j->value(m);
    j->end_array();
}

// The study's initial-state perturbation (estimator.init.gravity_error_*), as applied.
void write_perturbation(JsonWriter* j, const core::InitPerturbation& pert) {
    j->key("perturbation").begin_object();
    j->field("applied", pert.applied);
    j->field("gravity_error_deg", pert.gravity_error_deg);
    j->field("angle_deg", pert.angle_deg);
    j->field("coupled_bias_acc", pert.coupled_bias_acc);
    write_vec(j, "axis_world", pert.axis_world);
    write_vec(j, "gravity0_world_mps2", pert.gravity0_world_mps2);
    write_vec(j, "gravity1_world_mps2", pert.gravity1_world_mps2);
    write_vec(j, "bias_acc1_mps2", pert.bias_acc1_mps2);
    j->end_object();
}

void write_init(JsonWriter* j, const ManifestInputs& in) {
    const core::InitReport& init = in.estimator->init_report();
    j->key("init").begin_object();
    j->field("stamp_s", init.stamp_s);
    j->field("g_units", init.g_units);
    j->field("acc_scale", init.acc_scale);
    j->field("moving_windows", init.moving_windows);
    j->field("gave_up", init.state == core::InitState::kReadyGaveUp);
    j->field("ready", init.state != core::InitState::kCollecting);
    j->field("samples", init.samples);
    write_vec(j, "mean_acc_mps2", init.mean_acc_mps2);
    j->field("acc_norm_mps2", init.mean_acc_mps2.norm());
    j->field("tilt_deg", init_tilt_deg(init));
    write_vec(j, "mean_gyr_radps", init.mean_gyr_radps);
    j->field("acc_std_mps2", init.acc_std_mps2);
    j->field("gyr_std_radps", init.gyr_std_radps);
    // Initial gravity direction in the IMU frame, for the paired-run audit (within 0.1 deg).
    const Eigen::Vector3d g0_imu =
        -init.mean_acc_mps2.normalized() * in.config->estimator.init.gravity_magnitude_mps2;
    write_vec(j, "gravity0_imu_mps2", g0_imu);
    write_perturbation(j, init.perturbation);
    j->end_object();
    // The direction factor's AHRS: where its down direction came from.
    const core::Ahrs& ahrs = in.estimator->ahrs();
    j->key("ahrs").begin_object();
    j->field("message_samples", ahrs.message_samples());
    j->field("corrections", ahrs.corrections());
    j->field("gated", ahrs.gated());
    j->end_object();
}

void write_final_state(JsonWriter* j, const ManifestInputs& in) {
    const core::NavState& x = in.estimator->state();
    j->key("final_state").begin_object();
    write_vec(j, "gravity_mps2", x.gravity_world_mps2);
    write_vec(j, "bias_acc_mps2", x.bias_acc_mps2);
    write_vec(j, "bias_gyr_radps", x.bias_gyr_radps);
    j->end_object();
    const ReplaySummary& s = *in.summary;
    j->key("timing").begin_object();
    j->field("wall_s", s.wall_s);
    j->field("sensor_duration_s", s.sensor_duration_s);
    j->field("realtime_factor", s.realtime_factor);
    j->field("core_ms_p50", s.core_ms_p50);
    j->field("core_ms_p99", s.core_ms_p99);
    if (in.estimator->is_smoother()) {
        j->field("keyframe_solves", s.keyframe_solves);
        j->field("solve_ms_p50", s.solve_ms_p50);
        j->field("solve_ms_p99", s.solve_ms_p99);
        j->field("solve_ms_max", s.solve_ms_max);
    }
    j->end_object();
    j->field("longest_gap_s", s.longest_gap_s);
}

void write_resets(JsonWriter* j, const service::AnyEstimator& est) {
    j->key("resets_by_reason").begin_object();
    for (int i = 0; i < core::kNumDivergenceReasons; ++i) {
        const auto reason = static_cast<core::DivergenceReason>(i);
        j->field(core::to_string(reason), est.resets_by_reason()[static_cast<std::size_t>(i)]);
    }
    j->end_object();
    j->key("reset_events").begin_array();
    for (const core::ResetEvent& e : est.reset_events()) {
        j->begin_object();
        j->field("stamp_s", e.stamp_s);
        j->field("reason", std::string(core::to_string(e.reason)));
        j->field("value", e.value);
        j->field("limit", e.limit);
        j->field("map_cleared", e.map_cleared);
        j->field("healthy_stamp_s", e.healthy_stamp_s);
        write_vec(j, "pos_world_m", e.pos_world_m);
        j->field("layout", std::string(core::layout_name(e.layout)));
        j->end_object();
    }
    j->end_array();
}

void write_switches(JsonWriter* j, const service::AnyEstimator& est) {
    j->key("switch_events").begin_array();
    for (const core::SwitchEvent& e : est.switch_events()) {
        j->begin_object();
        j->field("stamp_s", e.stamp_s);
        j->field("since_start_s", e.since_start_s);
        j->field("cause", std::string(core::to_string(e.cause)));
        j->field("accepted", e.accepted);
        j->field("refusal", std::string(e.refusal != nullptr ? e.refusal : ""));
        j->field("conditioning", std::string(core::conditioning_name(e.mode)));
        write_vec(j, "gravity_mps2", e.gravity_mps2);
        j->key("p_gg_rad2").begin_array();
        for (int i = 0; i < 4; ++i) j->value(e.p_gg(i / 2, i % 2));
        j->end_array();
        j->field("cross_norm_f", e.cross_norm_f);
        j->field("min_eigenvalue", e.min_eigenvalue);
        j->field("gap_s", e.gap_s);
        j->field("layout_before", std::string(core::layout_name(e.layout_before)));
        j->field("layout_after", std::string(core::layout_name(e.layout_after)));
        j->end_object();
    }
    j->end_array();
}

void write_corrections(JsonWriter* j, const service::AnyEstimator& est) {
    const core::CorrectionStats& c = est.corrections();
    j->key("corrections").begin_object();
    j->field("accepted", c.corrections);
    j->field("not_converged", c.corrections_not_converged);
    j->field("rejected", c.rejections_total);
    j->key("rejections").begin_object();
    for (int i = 0; i < core::kNumRejectReasons; ++i) {
        j->field(core::to_string(static_cast<core::RejectReason>(i)),
                 c.rejections[static_cast<std::size_t>(i)]);
    }
    j->end_object();
    j->field("current_gap_s", est.health().current_gap_s);
    j->field("longest_gap_s", c.longest_gap_s);
    j->key("gap_histogram_edges_s").begin_array();
    for (double e : core::kGapBinEdges) j->value(e);
    j->end_array();
    j->key("gap_histogram").begin_array();
    for (std::uint64_t n : c.gap_histogram) j->value(n);
    j->end_array();
    j->end_object();
}

// The health monitor's accounting and events (docs/design.md, "Health").
void write_health(JsonWriter* j, const service::AnyEstimator& est, const core::HealthConfig& cfg) {
    const core::HealthStatus h = est.health();
    j->key("health").begin_object();
    j->field("switch_trigger", cfg.switch_trigger);
    j->field("conditioning", cfg.switch_conditioning);
    j->field("level", std::string(core::to_string(h.level)));
    j->field("bits", static_cast<std::uint64_t>(h.bits));
    j->field("resets", h.resets);
    write_resets(j, est);
    write_switches(j, est);
    write_corrections(j, est);
    j->end_object();
}

// The smoother's own counts (the filter has no equivalent block).
void write_smoother(JsonWriter* j, const service::SmootherSummary& st) {
    j->key("smoother").begin_object();
    j->field("keyframes", st.keyframes);
    j->field("solves", st.solves);
    j->field("solves_hit_limit", st.solves_hit_limit);
    j->field("marginalisations", st.marginalisations);
    j->field("imu_rejected", st.imu_rejected);
    j->field("scans_rejected", st.scans_rejected);
    j->field("points_nonfinite", st.points_nonfinite);
    j->key("resets").begin_object();
    for (const auto& [reason, count] : st.resets) j->field(reason, count);
    j->end_object();
    j->field("window_keyframes", st.window_keyframes);
    j->field("solver_dim", st.solver_dim);
    j->end_object();
}

void write_modifiers(JsonWriter* j, const io::ModifierChain* chain) {
    j->key("modifiers").begin_array();
    if (chain != nullptr) {
        for (const io::ModifierReport& m : chain->reports()) {
            j->begin_object();
            j->field("name", m.name);
            j->field("params", m.params);
            j->field("scans_seen", m.scans_seen);
            j->field("scans_removed", m.scans_removed);
            j->field("points_seen", m.points_seen);
            j->field("points_removed", m.points_removed);
            if (m.imu_seen > 0) {
                j->field("imu_seen", m.imu_seen);
                j->field("imu_removed", m.imu_removed);
            }
            j->end_object();
        }
    }
    j->end_array();
}

void write_eval(JsonWriter* j, const ManifestInputs& in) {
    const EvalResult& eval = *in.eval;
    j->key("eval").begin_object();
    j->field("gt", in.gt_used);
    j->field("prefix_time_s", in.options->eval.prefix_time_s);
    j->field("prefix_length_m", in.options->eval.prefix_length_m);
    j->field("pairs", eval.pairs);
    j->field("rmse_z_m", eval.rmse_z_m);
    j->field("ate_rmse_m", eval.ate_rmse_m);
    j->field("ate_mean_m", eval.ate_mean_m);
    j->field("ate_max_m", eval.ate_max_m);
    j->field("gt_path_length_m", eval.gt_path_length_m);
    j->field("est_path_length_m", eval.est_path_length_m);
    j->end_object();
}

}  // namespace

std::string manifest_json(const ManifestInputs& in) {
    JsonWriter j(2);
    j.begin_object();
    write_identity(&j, in);
    write_counts(&j, in);
    write_init(&j, in);
    write_final_state(&j, in);
    write_health(&j, *in.estimator, in.config->health);
    if (const auto sm = in.estimator->smoother_summary()) write_smoother(&j, *sm);
    write_modifiers(&j, in.options->modifiers);
    j.field("map_points", in.estimator->map().num_points());
    if (in.summary->has_eval && in.eval != nullptr) write_eval(&j, in);
    j.end_object();
    return j.str();
}

}  // namespace plumb::bench
