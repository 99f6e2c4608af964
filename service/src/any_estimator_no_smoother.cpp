// AnyEstimator in a build without the smoother (PLUMB_BUILD_SMOOTHER=OFF, no Ceres): the filter
// runs as always, and `estimator.kind: smoother` is refused by name.
#include <stdexcept>

#include "plumb/service/any_estimator.hpp"

namespace plumb::service {

std::unique_ptr<SmootherPort> make_smoother_port(const io::PlumbConfig& config) {
    throw std::invalid_argument(estimator_kind_error(config));
}

bool smoother_built() noexcept { return false; }

}  // namespace plumb::service
