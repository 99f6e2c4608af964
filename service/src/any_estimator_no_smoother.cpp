// AnyEstimator in a build without the smoother (PLUMB_BUILD_SMOOTHER=OFF, no Ceres): the filter
// runs as always, and `estimator.kind: smoother` is refused by name.
#include <stdexcept>

#include "plumb/service/any_estimator.hpp"

namespace plumb::service {

std::unique_ptr<SmootherPort> make_smoother_port(const io::PlumbConfig& config) {
    static_cast<void>(config);
    throw std::invalid_argument(
        "estimator.kind: smoother: this build has no smoother (configured with "
        "PLUMB_BUILD_SMOOTHER=OFF, without Ceres); use estimator.kind: iekf");
}

bool smoother_built() noexcept { return false; }

}  // namespace plumb::service
