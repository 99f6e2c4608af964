#include "plumb/service/any_estimator.hpp"

namespace plumb::service {

AnyEstimator::AnyEstimator(const io::PlumbConfig& config) {
    if (config.uses_smoother()) {
        smoother_ = make_smoother_port(config);
    } else {
        iekf_.emplace(config.estimator, config.health);
        if (config.estimator.threads > 1) {
            pool_ = std::make_unique<WorkerPool>(config.estimator.threads);
            iekf_->set_executor(pool_.get());
        }
    }
}

std::string estimator_kind_error(const io::PlumbConfig& config) {
    if (!config.uses_smoother() || smoother_built()) return {};
    return "estimator.kind: smoother: this build has no smoother (configured with "
           "PLUMB_BUILD_SMOOTHER=OFF, without Ceres); use estimator.kind: iekf";
}

Eigen::Matrix<double, 23, 23> AnyEstimator::covariance_full() const noexcept {
    if (!smoother_) return iekf_->covariance_full();
    Eigen::Matrix<double, 23, 23> p = Eigen::Matrix<double, 23, 23>::Zero();
    p.topLeftCorner<6, 6>() = smoother_->pose_covariance();
    return p;
}

}  // namespace plumb::service
