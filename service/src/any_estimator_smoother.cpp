// AnyEstimator's smoother: smoother::Smoother behind SmootherPort (built with the smoother).
#include <memory>

#include "plumb/service/any_estimator.hpp"
#include "plumb/smoother/smoother.hpp"

namespace plumb::service {
namespace {

class SmootherAdapter final : public SmootherPort {
  public:
    explicit SmootherAdapter(const io::PlumbConfig& c) : s_(c.estimator, c.smoother, c.health) {}

    core::ImuStatus add_imu(const core::ImuSample& sample) noexcept override {
        return s_.add_imu(sample);
    }
    core::ScanQueueStatus add_scan(const core::Scan& scan) noexcept override {
        return s_.add_scan(scan);
    }
    bool poll(core::UpdateResult* result, core::PhaseObserver* observer) noexcept override {
        return s_.poll(result, observer);
    }
    bool flush(core::UpdateResult* result, core::PhaseObserver* observer) noexcept override {
        return s_.flush(result, observer);
    }
    bool initialized() const noexcept override { return s_.initialized(); }
    const core::InitReport& init_report() const noexcept override { return s_.init_report(); }
    core::LayoutId layout() const noexcept override { return s_.layout(); }
    int state_dim() const noexcept override { return s_.state_dim(); }
    const core::NavState& state() const noexcept override { return s_.state(); }
    const Eigen::Matrix<double, 6, 6>& pose_covariance() const noexcept override {
        return s_.pose_covariance();
    }
    const core::VoxelMap& map() const noexcept override { return s_.map(); }
    const std::vector<Eigen::Vector3f>& last_scan_lidar() const noexcept override {
        return s_.last_scan_lidar();
    }
    const core::Ahrs& ahrs() const noexcept override { return s_.ahrs(); }
    const core::HealthConfig& health_config() const noexcept override { return s_.health_config(); }
    const core::CorrectionStats& corrections() const noexcept override { return s_.corrections(); }
    core::HealthStatus health() const noexcept override { return s_.health(); }
    const core::EventLog<core::ResetEvent, 32>& reset_events() const noexcept override {
        return s_.reset_events();
    }
    const std::array<std::uint64_t, core::kNumDivergenceReasons>& resets_by_reason()
        const noexcept override {
        return s_.resets_by_reason();
    }
    SmootherSummary summary() const override {
        const smoother::SmootherStats& st = s_.stats();
        SmootherSummary out;
        out.keyframes = st.keyframes;
        out.solves = st.solves;
        out.solves_hit_limit = st.solves_hit_limit;
        out.marginalisations = st.marginalisations;
        out.imu_rejected = st.imu_rejected;
        out.scans_rejected = st.scans_rejected;
        out.points_nonfinite = st.points_nonfinite;
        for (int i = 0; i < smoother::kNumSmootherResets; ++i) {
            out.resets.emplace_back(smoother::to_string(static_cast<smoother::SmootherReset>(i)),
                                    st.resets[static_cast<std::size_t>(i)]);
        }
        out.window_keyframes = s_.window_size();
        out.solver_dim = s_.solver_dim();
        return out;
    }

  private:
    smoother::Smoother s_;
};

}  // namespace

std::unique_ptr<SmootherPort> make_smoother_port(const io::PlumbConfig& config) {
    return std::make_unique<SmootherAdapter>(config);
}

bool smoother_built() noexcept { return true; }

}  // namespace plumb::service
