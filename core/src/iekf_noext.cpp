// Explicit instantiation of the layouts with a configured, constant extrinsic (17/15/14/12D),
// and of the IMU-free layout (12D, constant-velocity prior).
#include "iekf_impl.hpp"

namespace plumb::core {

template class Iekf<LayoutOnlineNoExt>;
template class Iekf<LayoutFixGNoExt>;
template class Iekf<LayoutFixBaNoExt>;
template class Iekf<LayoutFixGBaNoExt>;
template class Iekf<LayoutLidarOnly>;

}  // namespace plumb::core
