// Explicit instantiation of the layouts that carry the extrinsic (23/21/20/18D). Split from
// iekf_noext.cpp so the two halves compile in parallel.
#include "iekf_impl.hpp"

namespace plumb::core {

template class Iekf<LayoutOnline>;
template class Iekf<LayoutFixG>;
template class Iekf<LayoutFixBa>;
template class Iekf<LayoutFixGBa>;

}  // namespace plumb::core
